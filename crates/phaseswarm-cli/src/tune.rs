//! `phaseswarm tune`: the arguments and the printed summary of a tune; the tune itself (the
//! file, the objective, the optimizers, the loop and the outputs) is [`phaseswarm_tune`].
//! Format and method: `docs/tune.md`.

use anyhow::Result;
use phaseswarm_tune::{engine, file, report};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `phaseswarm tune`.
#[derive(clap::Args, Debug)]
pub struct TuneArgs {
    /// Tune file (TOML): base scenario, fixed settings, searched settings with bounds,
    /// objective, layouts, budget (format: docs/tune.md).
    pub tune: PathBuf,
    /// Output directory (default: out/tune/NAME). Running again into the same directory
    /// resumes: completed runs are skipped; a larger --budget extends the search.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Runs in parallel (default: the number of cores); each run is single-threaded.
    #[arg(long, value_parser = crate::parse_jobs)]
    pub jobs: Option<usize>,
    /// Evaluations per optimizer instead of the file's `budget` (at least 1). A tune runs
    /// 2·budget·training + 2·min(best, budget)·reevaluate + 3·held_out runs (without the random
    /// baseline: budget·training + min(best, budget)·reevaluate + 2·held_out); with the defaults
    /// (50 training, best 3 on 100 re-evaluation, 200 held-out layouts) that is
    /// 100·budget + 1,200 runs from budget 3 on, and --budget 1 costs 900 runs (100 training,
    /// 200 re-evaluation, 600 held-out).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=file::MAX_BUDGET))]
    pub budget: Option<u64>,
}

/// Run `phaseswarm tune`.
pub fn tune(args: TuneArgs) -> Result<()> {
    let t = engine::Tune::load(&args.tune)?;
    let budget = args.budget.unwrap_or(t.file.budget);
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| engine::default_out(&t.file.name));
    let jobs = args
        .jobs
        .unwrap_or_else(phaseswarm_runs::policy::available_threads);
    let t0 = Instant::now();
    let runner = engine::SweepRunner {
        jobs,
        progress: crate::progress::RunsProgress::new,
    };
    let r = engine::run_tune(&t, &out, budget, &runner)?;
    report::write_all(&t, &r, &out)?;
    let secs = t0.elapsed().as_secs_f64();
    say!(
        "tune {}: {} evaluation{} per optimizer, {} runs ({} now in {secs:.1} s on {jobs} thread{}, {} already done)",
        t.file.name,
        budget,
        if budget == 1 { "" } else { "s" },
        r.runs.0,
        r.runs.1,
        if jobs == 1 { "" } else { "s" },
        r.runs.0 - r.runs.1
    );
    for line in report::summary_lines(&t, &r) {
        say!("{line}");
    }
    say!("wrote {}", out.display());
    Ok(())
}
