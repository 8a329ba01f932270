//! phaseswarm-runs: batch execution of phaseswarm simulations as a library — what the
//! `phaseswarm` command line does between reading its inputs and printing its report, callable
//! from any Rust program and from the Python binding.
//!
//! - [`single`] runs one scenario to its end and builds its summary: the one run of
//!   `phaseswarm run`, of every sweep run and of Python's `run`.
//! - [`output`] writes a run directory (`summary.json`, `series.csv`, `trajectories.csv`,
//!   `scenario.resolved.toml`); [`rundir`] reads one back; both through [`atomic`], the one
//!   atomic-write helper.
//! - [`sweep`] runs sweep files: a [`sweep::plan::Plan`] (one scenario per configuration),
//!   executed in parallel into a resumable, shardable directory ([`sweep::exec::execute`]),
//!   summarized per configuration with Wilson intervals ([`sweep::summary`]), merged from shards
//!   ([`sweep::merge`]).
//! - [`study`]: the named studies (`paper`, `robust`) as lists of sweep files.
//! - [`reproduce`]: the runs of the paper's Section 4, run in parallel by the sweep executor.
//! - [`stats`] (Wilson intervals, medians, quantiles) and [`numfmt`] (the one CSV number format).
//! - [`bench`](mod@bench): the speed and memory of the simulation on scaled narrow passages.
//! - [`outdir`]: the one output-directory policy (fresh, the command's own, refused, `--force`)
//!   and the one check of whether an output directory can be used as it is.
//! - [`policy`]: the run policy of `phaseswarm run` — command-line overrides of a scenario,
//!   the trajectory default and stride, the default thread count, the default directory.
//!
//! Errors are [`Error`] values (never a panic on bad input); progress is reported through the
//! [`Progress`] trait, which the caller implements (the CLI draws a bar; [`NoProgress`] draws
//! nothing). Nothing here prints.
//!
//! ```no_run
//! use phaseswarm_runs::{NoProgress, sweep};
//! let file = sweep::file::load("sweeps/methods.toml".as_ref())?;
//! let plan = sweep::plan::Plan::new(file)?;
//! let out = std::path::Path::new("out/methods");
//! sweep::exec::execute(&plan, out, sweep::exec::Shard::ALL, 2, &NoProgress)?;
//! # Ok::<(), phaseswarm_runs::Error>(())
//! ```

pub mod atomic;
pub mod bench;
mod error;
pub mod format;
pub mod numfmt;
pub mod outdir;
pub mod output;
pub mod policy;
pub mod reproduce;
pub mod rundir;
pub mod single;
pub mod stats;
pub mod study;
pub mod sweep;

pub use error::{Context, Error, Result, bad, failed};

/// How a batch reports its progress: called from the worker threads, so it must be `Sync`.
pub trait Progress: Sync {
    /// The batch starts: `total` runs, of which `done` were found done already in `resumed`
    /// (the directory being resumed, if any).
    fn start(&self, total: u64, done: u64, resumed: Option<&std::path::Path>) {
        let _ = (total, done, resumed);
    }
    /// One more run is done.
    fn inc(&self) {}
    /// `done` of the total are done (a single run reports its steps this way).
    fn set_position(&self, done: u64) {
        let _ = done;
    }
    /// The batch is over (successfully or not).
    fn finish(&self) {}
    /// Whether the caller wants the batch stopped (e.g. Ctrl-C from Python): no further run is
    /// started, the runs under way finish and are recorded, and the batch returns an error; run
    /// again, it resumes. A single run ([`single::SingleRun::run`]) asks between chunks of
    /// steps and stops there with an error (a sweep's runs are not asked: they finish).
    fn cancelled(&self) -> bool {
        false
    }
}

/// A [`Progress`] that reports nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}
