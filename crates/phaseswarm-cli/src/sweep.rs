//! `phaseswarm sweep`, `phaseswarm merge` and `phaseswarm study`: the arguments and the printed
//! summaries of seeded Monte Carlo sweeps. Sweeps, shards and merges are
//! [`phaseswarm_runs::sweep`] (format in `docs/sweeps.md`); the plots, the studies and their
//! `STUDY.md` are [`phaseswarm_report`].

use phaseswarm_runs::policy::available_threads as default_jobs;
use phaseswarm_runs::sweep::request::SweepRequest;
use phaseswarm_runs::sweep::{check_parquet, merge, plan, summary};

use crate::parse_jobs;
use anyhow::Result;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `phaseswarm sweep`.
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// Sweep file (TOML): base scenario, fixed settings, axes, mode, replicates
    /// (format: docs/sweeps.md).
    pub sweep: PathBuf,
    /// Output directory (default: out/sweeps/NAME). Running the same sweep again into the same
    /// directory resumes: completed runs are skipped. A directory holding anything else is
    /// refused.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace the output directory whole (no resuming), whatever it holds.
    #[arg(long)]
    pub force: bool,
    /// Runs per configuration instead of the sweep file's `replicates` (for a quick trial of a
    /// sweep file); the output directory is then that of a different sweep.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub replicates: Option<u64>,
    /// Runs in parallel (default: the number of cores); each run is single-threaded.
    #[arg(long, value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    /// Run only shard K of N (0 <= K < N): the runs whose index is K modulo N. Combine the
    /// shards' directories with `phaseswarm merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Also write runs.parquet and summary.parquet (needs a build with `--features parquet`).
    #[arg(long)]
    pub parquet: bool,
    /// End each run once its outcome is decided (the swarm has arrived and stayed: the check
    /// `hold` s after it entered the target) instead of at its duration. The default of a sweep,
    /// unless its file sets `stop_when_decided = false`; arrive-and-stay rates are the same
    /// either way, every other measure covers the simulated span (runs.csv: `ended`,
    /// `simulated_s`; docs/sweeps.md).
    #[arg(long, conflicts_with = "full_duration")]
    pub stop_when_decided: bool,
    /// Run every run to its duration (the sweep file's `stop_when_decided = false`).
    #[arg(long)]
    pub full_duration: bool,
}

/// `--stop-when-decided` / `--full-duration`: the choice given, if any.
fn stop_flag(stop_when_decided: bool, full_duration: bool) -> Option<bool> {
    (stop_when_decided || full_duration).then_some(stop_when_decided)
}

/// Arguments of `phaseswarm merge`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Shard output directories of one sweep (every shard once).
    #[arg(required = true, num_args = 1..)]
    pub dirs: Vec<PathBuf>,
    /// Output directory: gets the files a single-machine sweep writes.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write runs.parquet and summary.parquet (needs a build with `--features parquet`).
    #[arg(long)]
    pub parquet: bool,
}

/// Arguments of `phaseswarm study`.
#[derive(clap::Args, Debug)]
pub struct StudyArgs {
    /// The study (sweep files under studies/NAME/; runs and the time on 2 cores, with runs
    /// ending once decided, the default, and with --full-duration): `paper`: the paper's
    /// methods and parameters over jittered layouts (4,600 runs, about 2 min either way);
    /// `robust`: every method over gaps, swarm sizes, leader speeds and the obstacle courses
    /// (18,200 runs, about 1.3 h; 2 h with --full-duration); `faults`: each fault model against
    /// six methods, and the recommended method under real conditions on the passage and both
    /// courses (48,400 runs, about 1.6 h; 2.4 h with --full-duration, estimated from its
    /// parts). An estimate is printed before the runs start; --replicates 2 makes a quick trial.
    pub name: String,
    /// Output directory (default: out/study-NAME). Running again resumes.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Runs in parallel (default: the number of cores).
    #[arg(long, value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    /// Replicates per configuration instead of the study files' (for a quick, smaller study).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub replicates: Option<u64>,
    /// Replace the output directory whole (no resuming), whatever it holds.
    #[arg(long)]
    pub force: bool,
    /// Run every run to its duration. By default a study's runs end once their outcome is
    /// decided (the swarm has arrived and stayed); arrive-and-stay rates are the same either
    /// way, the other measures cover the simulated span. The output directory is then that of
    /// a different study run (resuming one made without the flag is refused).
    #[arg(long)]
    pub full_duration: bool,
}

/// Print the per-configuration success rates, the arrive-and-stay rate first when
/// `arrive_first` ([`summary::config_line`]).
fn print_summary(plan: &plan::Plan, stats: &[summary::ConfigStats], arrive_first: bool) {
    for s in stats {
        say!("{}", summary::config_line(plan, s, arrive_first));
    }
}

/// Run `phaseswarm sweep`.
pub fn sweep(args: SweepArgs) -> Result<()> {
    check_parquet(args.parquet)?;
    let p = SweepRequest {
        file: &args.sweep,
        shard: args.shard.as_deref(),
        replicates: args.replicates,
        stop_when_decided: stop_flag(args.stop_when_decided, args.full_duration),
        out: args.out.clone(),
        jobs: args.jobs.unwrap_or_else(default_jobs),
    }
    .prepare()?;
    for w in p.rejected_warnings() {
        eprintln!("{w}");
    }
    if args.force {
        crate::force_clear(&p.out, "sweep")?;
    }
    let o = p.execute(&crate::progress::RunsProgress::new(&p.label))?;
    say!("{}", p.outcome_line(&o));
    if p.shard.count > 1 {
        say!(
            "wrote {} (shard {}); combine the shards with `phaseswarm merge DIR... --out DIR`",
            p.out.display(),
            p.shard
        );
        return Ok(());
    }
    let stats = phaseswarm_report::finish_sweep(&p.plan, &p.out, args.parquet)?;
    print_summary(&p.plan, &stats, false);
    say!("wrote {}", p.out.display());
    Ok(())
}

/// Run `phaseswarm merge`.
pub fn merge(args: MergeArgs) -> Result<()> {
    check_parquet(args.parquet)?;
    let (plan, n) = merge::merge(&args.dirs, &args.out)?;
    let stats = phaseswarm_report::finish_sweep(&plan, &args.out, args.parquet)?;
    say!(
        "merge {}: {} runs from {n} shard directories",
        plan.sweep.name,
        plan.total
    );
    print_summary(&plan, &stats, false);
    say!("wrote {}", args.out.display());
    Ok(())
}

/// Run `phaseswarm study`: the study's sweeps into their directories (the directory policy
/// first: nothing is written into a directory that is not this study's), then its `STUDY.md`.
pub fn study(args: StudyArgs) -> Result<()> {
    use phaseswarm_report::study as report;
    let name = args.name.as_str();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/study-{name}")));
    let jobs = args.jobs.unwrap_or_else(default_jobs);
    let files = phaseswarm_runs::study::files(name)?;
    if args.force {
        crate::force_clear(&out, "study")?;
    } else {
        let names: Vec<&str> = files.iter().map(|(n, _)| *n).collect();
        report::check_dir(&out, &names)?;
    }
    // Every sweep is checked before anything runs.
    let stop = stop_flag(false, args.full_duration);
    let plans = phaseswarm_runs::study::plans_with(name, &out, args.replicates, stop)?;
    let (runs, secs) = report::estimate_study(name, &plans, jobs);
    eprintln!(
        "study {name}: {} sweeps, {} runs; estimated {} on {jobs} thread{} (runs already in {} are skipped)",
        plans.len(),
        report::thousands(runs),
        report::human_duration(secs),
        if jobs == 1 { "" } else { "s" },
        out.display()
    );
    let t0 = Instant::now();
    let done = report::run(
        name,
        &out,
        plans,
        jobs,
        crate::progress::RunsProgress::new,
        |label, d| {
            eprintln!(
                "{label}: {} runs ({} now) in {:.1} s",
                d.outcome.shard_runs, d.outcome.ran, d.outcome.seconds
            )
        },
    )?;
    let total = t0.elapsed().as_secs_f64();
    report::write_report(name, &done, &out, jobs, args.replicates, total)?;
    for d in &done {
        say!("{}:", d.name);
        print_summary(&d.plan, &d.stats, name != "paper");
    }
    say!("wrote {}", out.join("STUDY.md").display());
    Ok(())
}
