//! `phaseswarm merge`: shard directories of one sweep → the directory a single-machine sweep
//! writes. Everything is checked before anything is written: the shards must be of the same
//! sweep (same `sweep.resolved.toml`), each shard present once, each complete.

use super::exec::{self, RESOLVED, RUNS, SHARD, Shard};
use super::file;
use super::plan::{BASE_COPY, Plan};
use crate::error::{Result, bad, bail};
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

fn read(path: &Path) -> Result<String> {
    fs::read_to_string(path).map_err(|e| bad(format!("cannot read {}: {e}", path.display())))
}

/// Merge `dirs` into `out`; returns the sweep's plan and the number of directories merged.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(Plan, usize)> {
    let first = &dirs[0];
    let mut shards: Vec<(PathBuf, Shard)> = Vec::new();
    let mut resolved: Option<String> = None;
    for d in dirs {
        let rp = d.join(RESOLVED);
        if !rp.exists() {
            bail!(bad(format!(
                "{}: not a sweep output directory (no {RESOLVED})",
                d.display()
            )));
        }
        let text = read(&rp)?;
        match &resolved {
            None => resolved = Some(text),
            Some(r) if *r != text => bail!(bad(format!(
                "{} and {} hold different sweeps ({RESOLVED} differs); merge the shards of one sweep",
                first.display(),
                d.display()
            ))),
            Some(_) => {}
        }
        let manifest = read(&d.join(SHARD))?;
        let s = Shard::from_manifest(&manifest)
            .ok_or_else(|| bad(format!("{}: {SHARD} is damaged", d.join(SHARD).display())))?;
        shards.push((d.clone(), s));
    }
    let resolved = resolved.expect("at least one directory");
    let origin = first.join(RESOLVED).display().to_string();
    let sweep = file::parse(&resolved, &origin, first).map_err(|e| bad(e.to_string()))?;
    let plan = Plan::new(sweep).map_err(|e| bad(e.to_string()))?;
    if plan.resolved != resolved {
        bail!(bad(format!(
            "{origin} was written by another phaseswarm version; merge with the version that ran the sweep"
        )));
    }
    if let Some(copy) = &plan.base_copy {
        for (d, _) in &shards {
            if read(&d.join(BASE_COPY))? != *copy {
                bail!(bad(format!(
                    "{}: {BASE_COPY} differs from the other shards'",
                    d.display()
                )));
            }
        }
    }
    let n = shards[0].1.count;
    if let Some((d, s)) = shards.iter().find(|(_, s)| s.count != n) {
        bail!(bad(format!(
            "{} holds shard {s} but {} holds shard {} of {n}: the shards were cut differently",
            d.display(),
            first.display(),
            shards[0].1.index
        )));
    }
    let mut seen: BTreeMap<u64, &PathBuf> = BTreeMap::new();
    for (d, s) in &shards {
        if let Some(other) = seen.insert(s.index, d) {
            bail!(bad(format!(
                "shard {s} is given twice: {} and {}",
                other.display(),
                d.display()
            )));
        }
    }
    let missing: Vec<String> = (0..n)
        .filter(|k| !seen.contains_key(k))
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        bail!(bad(format!(
            "shard{} {} {} missing: every shard of the sweep is needed",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
            if missing.len() == 1 { "is" } else { "are" }
        )));
    }
    let mut rows: BTreeMap<u64, String> = BTreeMap::new();
    for (d, s) in &shards {
        let path = d.join(RUNS);
        if !path.exists() {
            bail!(bad(format!(
                "{}: no {RUNS}; shard {s} has not run yet",
                d.display()
            )));
        }
        let e = exec::read_runs(&path, &plan, *s)?;
        let want = s.len(plan.total);
        if e.partial_tail || (e.rows.len() as u64) < want {
            bail!(bad(format!(
                "{} holds {} of the {want} runs of shard {s}: it has not finished; run it again with the same arguments to complete it",
                d.display(),
                e.rows.len()
            )));
        }
        rows.extend(e.rows.into_iter().map(|(r, (line, _))| (r, line)));
    }
    // The output: new, empty, or an earlier merge (or whole sweep) of the same sweep.
    if out.exists() {
        let is_input = dirs
            .iter()
            .any(|d| d.canonicalize().ok() == out.canonicalize().ok());
        let same = fs::read_to_string(out.join(RESOLVED)).ok().as_deref() == Some(&resolved)
            && fs::read_to_string(out.join(SHARD))
                .ok()
                .and_then(|m| Shard::from_manifest(&m))
                == Some(Shard::ALL);
        let empty = crate::outdir::is_free(out)?;
        if (is_input && n > 1) || !(same || empty) {
            bail!(bad(format!(
                "--out {}: exists and is not an earlier merge of this sweep; choose a new directory",
                out.display()
            )));
        }
    }
    exec::write_description(out, &plan, Shard::ALL)?;
    exec::write_sorted(&out.join(RUNS), &plan, rows.values().map(String::as_str))?;
    Ok((plan, dirs.len()))
}
