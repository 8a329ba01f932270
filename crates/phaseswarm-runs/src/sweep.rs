//! Seeded Monte Carlo sweeps: a sweep file ([`file`](mod@file), read by `phaseswarm-scenario`) becomes a
//! [`plan::Plan`] — one scenario per configuration, or the reason the model rejects it — whose
//! runs [`exec::execute`] runs in parallel, appending every finished run to `runs.csv`; an
//! interrupted sweep run again skips what is done. [`exec::Shard`] `K/N` runs the runs whose
//! index is K modulo N; [`merge`] joins shard directories into what a single-machine sweep writes.
//!
//! Output directory:
//!
//! | file | content |
//! |---|---|
//! | `sweep.resolved.toml` | the sweep with every default explicit (marks the directory as this sweep's) |
//! | `scenario.base.toml` | the base scenario, resolved (scenario files only) |
//! | `shard.json` | which shard the directory holds (`0` of `1` for a whole sweep) |
//! | `configs/config-NNNN.toml` | the scenario of each configuration (jitter included, seed from the run) |
//! | `runs.csv` | one row per run, sorted by run index |
//! | `summary.csv` | one row per configuration: rates with 95% Wilson intervals, success-time quartiles, … |
//! | `runs.parquet`, `summary.parquet` | with the `parquet` feature |

pub mod exec;
pub use phaseswarm_scenario::sweep as file;
pub mod merge;
#[cfg(feature = "parquet")]
pub mod parquet;
pub mod plan;
pub mod records;
pub mod request;
pub mod scene;
pub mod summary;

use crate::Result;
use std::path::Path;

/// `--parquet` on a build without the `parquet` feature: an error saying how to get one.
pub fn check_parquet(asked: bool) -> Result<()> {
    if asked && !cfg!(feature = "parquet") {
        return Err(crate::bad(
            "--parquet: this build has no Parquet support; rebuild with `cargo build --release --features parquet` (the CSV files are always written)",
        ));
    }
    Ok(())
}

/// File name of the per-configuration summary of a sweep directory.
pub const SUMMARY: &str = "summary.csv";

/// Summarize a complete sweep directory from its `runs.csv`: write `summary.csv` (and, with the
/// `parquet` feature and `parquet` set, `runs.parquet` and `summary.parquet`) and return the
/// statistics of every configuration.
pub fn finish(plan: &plan::Plan, dir: &Path, parquet: bool) -> Result<Vec<summary::ConfigStats>> {
    let existing = exec::read_runs(&dir.join(exec::RUNS), plan, exec::Shard::ALL)?;
    let stats = summary::summarize(plan, existing.rows.values().map(|(_, r)| r));
    crate::atomic::write_atomic(
        &dir.join(SUMMARY),
        summary::summary_csv(plan, &stats).as_bytes(),
    )?;
    #[cfg(feature = "parquet")]
    if parquet {
        let recs: Vec<&records::RunRecord> = existing.rows.values().map(|(_, r)| r).collect();
        self::parquet::write_runs(&dir.join("runs.parquet"), plan, &recs)?;
        self::parquet::write_summary(&dir.join("summary.parquet"), plan, &stats)?;
    }
    #[cfg(not(feature = "parquet"))]
    let _ = parquet;
    Ok(stats)
}
