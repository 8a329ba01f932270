//! A run directory as an MCAP file ([`crate::mcap`]): what `phaseswarm export RUN_DIR` writes.
//! The file is written under a temporary name and renamed into place when complete.

use crate::mcap::{McapReport, Profile, Recording, write_mcap};
use phaseswarm_runs::atomic::Partial;
use phaseswarm_runs::rundir::{FrameSelection, RunDir};
use phaseswarm_runs::{Context, Result, bad};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// Write the run directory `run_dir` to the MCAP file `out` (its directory must exist) with
/// `profile`; the summary's fields go into the file's metadata. Returns what was written and
/// the file's size (bytes).
pub fn export_mcap(run_dir: &Path, out: &Path, profile: Profile) -> Result<(McapReport, u64)> {
    let run = RunDir::open(run_dir)?;
    phaseswarm_runs::outdir::check_output_file(out)?;
    let frames = run.read_frames(&FrameSelection::default())?;
    let series = run.read_series()?;
    let mut metadata = BTreeMap::new();
    if let Some(obj) = run.json.as_object() {
        for (k, v) in obj {
            let text = match v {
                serde_json::Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            metadata.insert(k.clone(), text);
        }
    }
    let rec = Recording {
        scenario: &run.scenario,
        frames: &frames,
        series: &series,
        metadata: &metadata,
    };
    let partial = Partial::new(out)?;
    let file = std::fs::File::create(partial.path())
        .with_context(|| format!("cannot create {}", partial.path().display()))?;
    let mut w = std::io::BufWriter::new(file);
    let report = write_mcap(&mut w, &rec, profile)
        .map_err(|e| bad(format!("{}: {e}", run_dir.display())))?;
    w.flush()
        .with_context(|| format!("cannot write {}", partial.path().display()))?;
    drop(w);
    partial.commit()?;
    let bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    Ok((report, bytes))
}
