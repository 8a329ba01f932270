//! `phaseswarm sweep`, `phaseswarm merge` and `phaseswarm study`: the arguments and the printed
//! summaries of seeded Monte Carlo sweeps. Sweeps, shards and merges are
//! [`phaseswarm_runs::sweep`] (format in `docs/sweeps.md`); the plots, the studies and their
//! `STUDY.md` are [`phaseswarm_report`].

use phaseswarm_runs::policy::available_threads as default_jobs;
use phaseswarm_runs::sweep::{exec, file, merge, plan, summary};

use crate::{bad, parse_jobs};
use anyhow::{Result, bail};
use exec::Shard;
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

fn check_parquet(flag: bool) -> Result<()> {
    if flag && !cfg!(feature = "parquet") {
        bail!(bad(
            "--parquet: this build has no Parquet support; rebuild with `cargo build --release --features parquet` (the CSV files are always written)"
        ));
    }
    Ok(())
}

/// Print one line per configuration that cannot be built.
fn warn_rejected(plan: &plan::Plan, label: &str) {
    let rejected: Vec<&plan::Config> = plan.configs.iter().filter(|c| c.spec.is_err()).collect();
    for c in rejected.iter().take(10) {
        eprintln!(
            "{label}: warning: configuration {} ({}) is rejected: {}; its {} runs are recorded as errors",
            c.combo.index,
            plan.describe(c),
            c.spec.as_ref().err().map_or("", String::as_str),
            c.combo.replicates
        );
    }
    if rejected.len() > 10 {
        eprintln!(
            "{label}: warning: {} more configurations are rejected (see runs.csv)",
            rejected.len() - 10
        );
    }
}

/// Print the per-configuration success rates.
fn print_summary(plan: &plan::Plan, stats: &[summary::ConfigStats]) {
    print_summary_with(plan, stats, false)
}

/// [`print_summary`], with the arrive-and-stay rate first when `arrive_first` (the headline of
/// the `robust` and `faults` studies: reaching the target alone can be a passing visit).
fn print_summary_with(plan: &plan::Plan, stats: &[summary::ConfigStats], arrive_first: bool) {
    for s in stats {
        let c = &plan.configs[s.config];
        let mut line = if s.success.n == 0 {
            format!("  [{}] {}: no run could start", s.config, plan.describe(c))
        } else if arrive_first {
            format!(
                "  [{}] {}: arrived and stayed {}, reached the target {}",
                s.config,
                plan.describe(c),
                s.arrived,
                s.success
            )
        } else {
            format!(
                "  [{}] {}: reached the target {}",
                s.config,
                plan.describe(c),
                s.success
            )
        };
        if s.deadlock.n > 0 {
            line.push_str(&format!(", deadlocked {}", s.deadlock));
        }
        if s.below_rs.k > 0 {
            line.push_str(&format!(", below r_s {}", s.below_rs));
        }
        if s.errors > 0 {
            line.push_str(&format!(", {} runs could not start", s.errors));
        }
        say!("{line}");
    }
}

/// Run `phaseswarm sweep`.
pub fn sweep(args: SweepArgs) -> Result<()> {
    check_parquet(args.parquet)?;
    let shard = match &args.shard {
        Some(s) => Shard::parse(s).map_err(bad)?,
        None => Shard::ALL,
    };
    let mut sweep = file::load(&args.sweep).map_err(|e| bad(e.to_string()))?;
    if let Some(r) = args.replicates {
        if sweep.axes.iter().any(|a| a.name == "replicates") {
            bail!(bad(format!(
                "--replicates {r}: {} sweeps `replicates` as an axis; change the axis in the file instead",
                args.sweep.display()
            )));
        }
        sweep.replicates = r;
    }
    if let Some(stop) = stop_flag(args.stop_when_decided, args.full_duration) {
        sweep.stop_when_decided = stop;
    }
    let plan = plan::Plan::new(sweep).map_err(|e| bad(e.to_string()))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| exec::default_out(&plan.sweep.name));
    let jobs = args.jobs.unwrap_or_else(default_jobs);
    let label = if shard.count > 1 {
        format!("sweep {} shard {shard}", plan.sweep.name)
    } else {
        format!("sweep {}", plan.sweep.name)
    };
    warn_rejected(&plan, &label);
    if args.force {
        crate::force_clear(&out, "sweep")?;
    }
    let o = exec::execute(
        &plan,
        &out,
        shard,
        jobs,
        &crate::progress::RunsProgress::new(&label),
    )?;
    say!(
        "{label}: {} runs ({} now in {:.2} s on {jobs} thread{}, {} already done{})",
        o.shard_runs,
        o.ran,
        o.seconds,
        if jobs == 1 { "" } else { "s" },
        o.skipped,
        if o.errors > 0 {
            format!(", {} could not start", o.errors)
        } else {
            String::new()
        }
    );
    if shard.count > 1 {
        say!(
            "wrote {} (shard {shard}); combine the shards with `phaseswarm merge DIR... --out DIR`",
            out.display()
        );
        return Ok(());
    }
    let stats = phaseswarm_report::finish_sweep(&plan, &out, args.parquet)?;
    print_summary(&plan, &stats);
    say!("wrote {}", out.display());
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
    print_summary(&plan, &stats);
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
        print_summary_with(&d.plan, &d.stats, name != "paper");
    }
    say!("wrote {}", out.join("STUDY.md").display());
    Ok(())
}
