//! Seeded Monte Carlo sweeps: a sweep file ([`file`], read by `phaseswarm-scenario`) becomes a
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
pub mod scene;
pub mod summary;
