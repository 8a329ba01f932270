//! phaseswarm-tune: find a method's best parameters by black-box optimization (CMA-ES, with
//! uniform random search at the same budget as the baseline), and compare the choice with the
//! base parameters on held-out layouts — what `phaseswarm tune` does, as a library.
//!
//! - [`file`](mod@file): the tune file (TOML), read with the sweep files' error style;
//! - [`objective`]: what an evaluation's runs score;
//! - [`search`]: the optimizers (CMA-ES, random search) over the scaled search box;
//! - [`engine`]: the loop over evaluations, each a one-configuration sweep run by a
//!   [`engine::Runner`] into its own directory, so a tune resumes run by run;
//! - [`report`]: `tune.csv`, `best.toml`, the convergence figure and `TUNE.md`.
//!
//! Nothing here prints; errors are [`phaseswarm_runs::Error`]s. Format and method:
//! `docs/tune.md`.
//!
//! ```no_run
//! use phaseswarm_runs::NoProgress;
//! use phaseswarm_tune::{engine, file, report};
//! let t = engine::Tune::new(file::load("tune.toml".as_ref())?)?;
//! let out = std::path::Path::new("out/tune");
//! let runner = engine::SweepRunner { jobs: 2, progress: |_: &str| NoProgress };
//! let r = engine::run_tune(&t, out, t.file.budget, &runner)?;
//! report::write_all(&t, &r, out)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod engine;
pub mod file;
pub mod objective;
pub mod report;
pub mod search;
