//! Sweeps, merges and studies through the library, as `phaseswarm sweep`, `merge` and `study`
//! run them: in temporary directories, on the 5-robot small-gap scene (milliseconds per run);
//! one test runs the built-in narrow passage for 20 s; the studies run with one replicate. The
//! full study is `#[ignore]`d (run it with `cargo test --release -p phaseswarm-report --test
//! sweep -- --ignored`).
//!
//! This file holds the sweep, merge and study calls (the fixtures and CSV readers are
//! phaseswarm-testkit's); the tests
//! are in `sweep/`: sweeps and merges (`sweeps.rs`), studies (`studies.rs`) and the Parquet
//! outputs (`parquet_files.rs`, with the feature `parquet`).

use phaseswarm_runs::sweep::exec::Outcome;
use phaseswarm_runs::sweep::request::SweepRequest;
use phaseswarm_runs::sweep::{plan::Plan, summary::ConfigStats};
use phaseswarm_runs::{NoProgress, Progress, Result};
use phaseswarm_testkit::csv::{data_rows, rows};
use phaseswarm_testkit::files::walk_relative as files;
use phaseswarm_testkit::{err_naming as bad_with, fixture, read};
use std::fs;
use std::path::{Path, PathBuf};

#[cfg(feature = "parquet")]
#[path = "sweep/parquet_files.rs"]
mod parquet_files;
#[path = "sweep/studies.rs"]
mod studies;
#[path = "sweep/sweeps.rs"]
mod sweeps;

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
    let prepared = SweepRequest {
        file: path,
        shard: f.shard,
        replicates: f.replicates,
        stop_when_decided: None,
        out: Some(out.to_path_buf()),
        jobs: 2,
    }
    .prepare()?;
    if f.force {
        phaseswarm_runs::outdir::force_clear(out)?;
    }
    let outcome = prepared.execute(f.progress.unwrap_or(&NoProgress))?;
    let stats = if prepared.shard.count > 1 {
        Vec::new()
    } else {
        phaseswarm_report::finish_sweep(&prepared.plan, out, f.parquet)?
    };
    Ok(Swept {
        plan: prepared.plan,
        outcome,
        stats,
    })
}

fn ok_sweep(path: &Path, out: &Path, f: Flags<'_>) -> Swept {
    sweep(path, out, f).unwrap_or_else(|e| panic!("sweep {}: {e}", path.display()))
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
