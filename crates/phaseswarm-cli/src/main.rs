//! `phaseswarm`: run, check and reproduce CBF swarm simulations — the method of *Control Input
//! Design for a Robot Swarm Maintaining Safety Distances in Crowded Environment*, Symmetry
//! 13(3):478 (2021), doi:10.3390/sym13030478.
//!
//! Exit codes: 0 done, 2 bad input (scenario file, parameter, flag) or an output that cannot be
//! written. A numerical outcome (deadlock, missed target, relaxed QP) is a result, exit 0.

/// `println!` that treats a closed standard output (`phaseswarm … | head -1`) as the end of the
/// program, like a Unix tool killed by SIGPIPE, instead of panicking.
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::say_line(format_args!($($arg)*))
    };
}

mod bench;
mod export;
mod progress;
mod render;
mod sweep;
mod tune;

use anyhow::Result;
use clap::{Parser, Subcommand};
use phaseswarm_runs::outdir;
use phaseswarm_runs::policy::{self, Overrides, RunRequest, TrajectoryRequest};
use phaseswarm_scenario::load_spec;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "phaseswarm",
    version,
    about = "Safe decentralized robot swarms: CBF + coupled oscillators (reproduces the narrow-passage study)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one scenario and write its run directory.
    Run {
        /// Scenario file (TOML); the built-in narrow passage when omitted.
        scenario: Option<PathBuf>,
        /// Method: forces, cbf, cbf-cos, cbf-perturb (the paper's), or cbf-rhr, cbf-yield,
        /// cbf-robust (not in the paper: docs/robust-methods.md).
        #[arg(long)]
        method: Option<String>,
        /// Seed of the jitter (and of cbf-perturb's perturbations).
        #[arg(long, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Jitter amplitude of the start positions (m, ± per coordinate).
        #[arg(long, allow_negative_numbers = true)]
        jitter: Option<f64>,
        /// Override a parameter: NAME=VALUE (repeatable), e.g. --set gamma=2 --set c=0.5, or a
        /// fault key, e.g. --set faults.noise.model=uniform --set faults.noise.position=0.02, or
        /// --set numerics=fast (faster exp/atan2, different bits: docs/fast-math.md).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Do not write trajectories.csv (written by default up to 10,000 robots).
        #[arg(long, conflicts_with = "trajectories")]
        no_trajectories: bool,
        /// Write trajectories.csv even above 10,000 robots, and at every recorded frame even when
        /// it exceeds --trajectory-budget.
        #[arg(long)]
        trajectories: bool,
        /// Largest trajectories.csv (MB, estimated before the run) written at every recorded
        /// frame; above it frames are thinned to fit, with a note (--trajectories keeps them all).
        #[arg(long, value_name = "MB", default_value_t = 200)]
        trajectory_budget: u64,
        /// Instead of a scenario file: the narrow passage for N robots, as a sweep's robots axis.
        #[arg(long, value_name = "N", conflicts_with = "scenario")]
        robots: Option<usize>,
        /// The built-in narrow passage's gap (m) [default: 2.5], as a sweep's `gap` axis.
        #[arg(long, value_name = "W", conflicts_with = "scenario")]
        gap: Option<f64>,
        /// End the run once its outcome is decided: when the swarm has arrived and stayed (the
        /// check `hold` s after it entered the target, docs/failure-modes.md) instead of at the
        /// duration; the verdict is the same, every metric covers the simulated span
        /// (summary.json: `ended`, `simulated_s`). Off by default, unless the scenario file sets
        /// `stop_when_decided = true`.
        #[arg(long, conflicts_with = "full_duration")]
        stop_when_decided: bool,
        /// Run the whole duration even when the scenario file sets `stop_when_decided = true`.
        #[arg(long)]
        full_duration: bool,
        /// Worker threads for one run (results are identical for any count); default: all cores.
        #[arg(long, value_name = "T")]
        threads: Option<usize>,
        /// Output directory [default: out/run/NAME-METHOD-SEED, e.g.
        /// out/run/narrow-passage-cbf-cos-0]. One holding anything but an earlier run of the same
        /// scenario is refused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace the output directory whole, whatever it holds.
        #[arg(long)]
        force: bool,
    },
    /// Validate a scenario file and print what it resolves to.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
    /// Reproduce the paper's Section 4: three methods on the exact scene plus jittered seeds,
    /// figures and REPORT.md.
    Reproduce {
        /// Jittered seeds per method (at least 1).
        #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..), allow_negative_numbers = true)]
        seeds: u32,
        /// Jitter amplitude (m).
        #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
        jitter: f64,
        /// Output directory. An earlier reproduction with the same --seeds and --jitter is
        /// replaced whole; anything else is refused.
        #[arg(long, default_value = "out/reproduce")]
        out: PathBuf,
        /// Replace the output directory whole, whatever it holds.
        #[arg(long)]
        force: bool,
    },
    /// List the model parameters with their symbols, units, equations and defaults.
    Params,
    /// Run a sweep file: many runs over parameter axes, in parallel, resumable, shardable.
    Sweep(sweep::SweepArgs),
    /// Merge the outputs of sharded sweeps into the files a single-machine sweep writes.
    Merge(sweep::MergeArgs),
    /// Run a named study (e.g. `paper`) and write its STUDY.md with plots.
    Study(sweep::StudyArgs),
    /// Tune a method's parameters (CMA-ES vs random search), with a held-out comparison.
    Tune(tune::TuneArgs),
    /// Render a run directory as an animation (GIF, or MP4 through ffmpeg).
    Animate(render::AnimateArgs),
    /// Write a self-contained interactive HTML viewer of a run directory.
    View(render::ViewArgs),
    /// Export a run directory for other tools: MCAP for Foxglove or ROS 2 (`ros2 bag play`, RViz).
    Export(export::ExportArgs),
    /// Measure simulation speed and memory at several swarm sizes.
    Bench(bench::BenchArgs),
}

/// `--jobs`: a positive integer.
fn parse_jobs(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("`{s}` is not a positive integer")),
    }
}

/// An error for bad input (exit code 2, like every error of this tool).
fn bad(msg: impl Into<String>) -> anyhow::Error {
    anyhow::anyhow!(msg.into())
}

/// Write one line to standard output; a closed pipe ends the program quietly (exit 0), any other
/// write error too, with a message.
pub(crate) fn say_line(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = writeln!(out, "{args}").and_then(|_| out.flush()) {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("error: cannot write to standard output: {e}");
            std::process::exit(2);
        }
        std::process::exit(0);
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run {
            scenario,
            method,
            seed,
            jitter,
            set,
            no_trajectories,
            trajectories,
            trajectory_budget,
            robots,
            gap,
            stop_when_decided,
            full_duration,
            threads,
            out,
            force,
        } => {
            let mut set = set;
            if stop_when_decided || full_duration {
                set.push(format!("stop_when_decided={stop_when_decided}"));
            }
            let req = RunRequest {
                scenario: scenario.as_deref(),
                robots,
                gap,
                overrides: Overrides {
                    method: method.as_deref(),
                    seed,
                    jitter,
                    set: &set,
                },
                trajectories: TrajectoryRequest {
                    none: no_trajectories,
                    all: trajectories,
                    budget_mb: trajectory_budget,
                },
                threads,
                out,
                force,
            };
            let prepared = req.prepare()?;
            for note in prepared
                .trajectories
                .notes(&prepared.resolved, trajectory_budget)
            {
                eprintln!("{note}");
            }
            if let Some(note) = prepared.claim()?.note(&prepared.out, "run") {
                eprintln!("{note}");
            }
            let run = prepared.execute(&progress::StepsProgress::default())?;
            say!("{}", policy::summary_line(&run.summary));
            say!("{}", prepared.written_line());
            Ok(())
        }
        Command::Check { scenario } => {
            let spec = load_spec(&scenario).map_err(|e| bad(e.to_string()))?;
            let s = spec.resolve().map_err(|e| bad(e.to_string()))?;
            for w in spec.warnings(&s) {
                eprintln!("warning: {w}");
            }
            say!(
                "{}: ok — {} robots (leader {}), {} obstacles, method {}, {} steps of {} s{}, jitter {}, seed {}",
                scenario.display(),
                s.robots.len(),
                s.leader,
                s.obstacles.len(),
                s.method,
                s.steps(),
                s.params.control_period,
                if s.stop_when_decided {
                    " (or until arrived and stayed: stop_when_decided)"
                } else {
                    ""
                },
                spec.jitter,
                s.seed
            );
            Ok(())
        }
        Command::Reproduce {
            seeds,
            jitter,
            out,
            force,
        } => reproduce(&phaseswarm_report::reproduce::ReproduceSettings {
            seeds: seeds as usize,
            jitter,
            out,
            force,
        }),
        Command::Sweep(a) => sweep::sweep(a),
        Command::Merge(a) => sweep::merge(a),
        Command::Study(a) => sweep::study(a),
        Command::Tune(a) => tune::tune(a),
        Command::Animate(a) => render::animate(a),
        Command::View(a) => render::view(a),
        Command::Export(a) => export::export(a),
        Command::Bench(a) => bench::bench(a),
        Command::Params => {
            say!(
                "{:<18} {:>10} {:<8} {:<36} meaning",
                "name",
                "default",
                "unit",
                "equation"
            );
            for p in phaseswarm_core::ModelParams::INFO {
                say!(
                    "{:<18} {:>10} {:<8} {:<36} {}",
                    p.name,
                    p.default,
                    p.unit,
                    p.equation,
                    p.meaning
                );
            }
            Ok(())
        }
    }
}

/// `--force` on a directory: remove it whole, telling so.
fn force_clear(dir: &Path, command: &str) -> Result<()> {
    if outdir::force_clear(dir)? {
        eprintln!("{}", outdir::forced_note(dir, command));
    }
    Ok(())
}

/// Run `phaseswarm reproduce`.
fn reproduce(settings: &phaseswarm_report::reproduce::ReproduceSettings) -> Result<()> {
    let out = &settings.out;
    let prepared = settings.prepare()?;
    if let Some(note) = prepared.claimed.note(out, "reproduce") {
        eprintln!("{note}");
    }
    let progress = progress::RunsProgress::new("reproduce");
    let (runs, total) = prepared.run(policy::available_threads(), &progress)?;
    eprintln!(
        "reproduce: {runs} runs in {total:.1} s; report at {}",
        out.join("REPORT.md").display()
    );
    Ok(())
}
