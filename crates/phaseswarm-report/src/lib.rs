//! phaseswarm-report: the reports phaseswarm writes over many runs, from the results of
//! [`phaseswarm_runs`] and with the figures of [`phaseswarm_viz`]:
//!
//! - [`reproduce`]: the figures, animations and `REPORT.md` of `phaseswarm reproduce`;
//! - [`study`]: the sweeps of a named study run with their plots, and its `STUDY.md`;
//! - [`plots`]: the figures of a sweep (success rate against each swept setting, a heat map
//!   for two-setting grids), and [`finish_sweep`], everything a complete sweep directory gets
//!   from its `runs.csv`.
//!
//! Nothing here prints; errors are [`phaseswarm_runs::Error`]s.

pub mod plots;
pub mod reproduce;
pub mod study;

use phaseswarm_runs::Result;
use phaseswarm_runs::sweep::{plan::Plan, summary::ConfigStats};
use std::path::Path;

/// Write `summary.csv`, the plots and (when asked) the Parquet files of a complete sweep
/// directory, all from its `runs.csv`.
pub fn finish_sweep(plan: &Plan, dir: &Path, parquet: bool) -> Result<Vec<ConfigStats>> {
    let stats = phaseswarm_runs::sweep::finish(plan, dir, parquet)?;
    plots::write_plots(plan, &stats, &dir.join("plots"))?;
    Ok(stats)
}
