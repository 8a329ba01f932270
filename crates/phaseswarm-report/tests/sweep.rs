//! Sweeps, merges and studies through the library, as `phaseswarm sweep`, `merge` and `study`
//! run them: in temporary directories, on the 5-robot small-gap scene (milliseconds per run);
//! one test runs the built-in narrow passage for 20 s; the studies run with one replicate. The
//! full study is `#[ignore]`d (run it with `cargo test --release -p phaseswarm-report --test
//! sweep -- --ignored`).
//!
//! This file holds the helpers (fixtures, CSV rows, the sweep, merge and study calls); the tests
//! are in `sweep/`: sweeps and merges (`sweeps.rs`), studies (`studies.rs`) and the Parquet
//! outputs (`parquet_files.rs`, with the feature `parquet`).

use phaseswarm_runs::sweep::exec::{self, Outcome, Shard};
use phaseswarm_runs::sweep::{file, plan::Plan, summary::ConfigStats};
use phaseswarm_runs::{NoProgress, Progress, Result, bad};
use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};

#[cfg(feature = "parquet")]
#[path = "sweep/parquet_files.rs"]
mod parquet_files;
#[path = "sweep/studies.rs"]
mod studies;
#[path = "sweep/sweeps.rs"]
mod sweeps;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn read(p: &Path) -> String {
    fs::read_to_string(p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()))
}

/// Rows of a CSV (quoted cells as the sweep writes them), as maps from header to cell.
fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let t = read(path);
    let mut lines = t.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            let cells = phaseswarm_runs::sweep::records::split(l).expect("a CSV row");
            assert_eq!(cells.len(), header.len(), "{l}");
            header.iter().cloned().zip(cells).collect()
        })
        .collect()
}

/// The flags of `phaseswarm sweep`.
#[derive(Default)]
struct Flags<'a> {
    shard: Option<&'a str>,
    replicates: Option<u64>,
    force: bool,
    parquet: bool,
    progress: Option<&'a dyn Progress>,
}

/// What a sweep did: its plan, its outcome, and (a whole sweep) its statistics.
struct Swept {
    plan: Plan,
    outcome: Outcome,
    stats: Vec<ConfigStats>,
}

/// The sweep file `path` into `out`, as `phaseswarm sweep` runs it (2 jobs).
fn sweep(path: &Path, out: &Path, f: Flags<'_>) -> Result<Swept> {
    let shard = match f.shard {
        Some(s) => Shard::parse(s).map_err(bad)?,
        None => Shard::ALL,
    };
    let mut file = file::load(path).map_err(|e| bad(e.to_string()))?;
    if let Some(r) = f.replicates {
        file.replicates = r;
    }
    let plan = Plan::new(file).map_err(|e| bad(e.to_string()))?;
    if f.force {
        phaseswarm_runs::outdir::force_clear(out)?;
    }
    let outcome = exec::execute(&plan, out, shard, 2, f.progress.unwrap_or(&NoProgress))?;
    let stats = if shard.count > 1 {
        Vec::new()
    } else {
        phaseswarm_report::finish_sweep(&plan, out, f.parquet)?
    };
    Ok(Swept {
        plan,
        outcome,
        stats,
    })
}

fn ok_sweep(path: &Path, out: &Path, f: Flags<'_>) -> Swept {
    sweep(path, out, f).unwrap_or_else(|e| panic!("sweep {}: {e}", path.display()))
}

/// The error of `r`, naming every needle.
fn bad_with<T>(r: Result<T>, needles: &[&str]) -> String {
    let e = match r {
        Ok(_) => panic!("expected an error with {needles:?}"),
        Err(e) => e.to_string(),
    };
    for n in needles {
        assert!(e.contains(n), "the error lacks {n:?}: {e}");
    }
    e
}

fn merge(dirs: &[&Path], out: &Path) -> Result<(Plan, usize)> {
    let dirs: Vec<PathBuf> = dirs.iter().map(|d| d.to_path_buf()).collect();
    let (plan, n) = phaseswarm_runs::sweep::merge::merge(&dirs, out)?;
    phaseswarm_report::finish_sweep(&plan, out, false)?;
    Ok((plan, n))
}

/// The study `name` with one replicate into `out`, as `phaseswarm study` runs it.
fn study(name: &str, out: &Path) -> Result<()> {
    use phaseswarm_report::study as report;
    let files = phaseswarm_runs::study::files(name)?;
    let names: Vec<&str> = files.iter().map(|(n, _)| *n).collect();
    report::check_dir(out, &names)?;
    let plans = phaseswarm_runs::study::plans(name, out, Some(1))?;
    let done = report::run(name, out, plans, 2, |_: &str| NoProgress, |_, _| {})?;
    report::write_report(name, &done, out, 2, Some(1), 1.0)
}

/// `runs.csv` without its last column (`wall_clock_s`, the only one that differs between runs).
fn runs_without_wall_clock(dir: &Path) -> String {
    let t = read(&dir.join("runs.csv"));
    assert!(t.ends_with('\n'));
    let mut lines = t.lines();
    let header = lines.next().expect("header");
    assert!(header.ends_with(",wall_clock_s"), "{header}");
    t.lines()
        .map(|l| l.rsplit_once(',').expect("cells").0.to_string() + "\n")
        .collect()
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

fn data_rows(path: &Path) -> usize {
    fs::read_to_string(path)
        .map(|t| t.matches('\n').count().saturating_sub(1))
        .unwrap_or(0)
}
