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

mod animate;
mod bench;
mod export;
mod outdir;
mod progress;
mod reproduce;
mod sweep;
mod tune;
mod view;

use phaseswarm_runs::{atomic, output, rundir, stats};

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use phaseswarm_scenario::{ScenarioSpec, builtin_narrow_passage_spec, load_spec};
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
        /// Instead of a scenario file: the built-in narrow passage for N robots, the same scene
        /// as a sweep's `robots` axis (the paper's 16 m field up to 78 robots, a field grown
        /// with N beyond, duration max(200, 4·N) s).
        #[arg(long, value_name = "N", conflicts_with = "scenario")]
        robots: Option<usize>,
        /// The built-in narrow passage's gap width (m) [default: 2.5], as a sweep's `gap` axis.
        #[arg(
            long,
            value_name = "W",
            conflicts_with = "scenario",
            allow_negative_numbers = true
        )]
        gap: Option<f64>,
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
    Animate(animate::AnimateArgs),
    /// Write a self-contained interactive HTML viewer of a run directory.
    View(view::ViewArgs),
    /// Export a run directory for other tools: MCAP for Foxglove or ROS 2 (`ros2 bag play`, RViz).
    Export(export::ExportArgs),
    /// Measure simulation speed and memory at several swarm sizes.
    Bench(bench::BenchArgs),
}

/// Above this many robots `run` writes no trajectories unless asked.
const TRAJECTORY_ROBOTS: usize = 10_000;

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
            threads,
            out,
            force,
        } => {
            if let Some(n) = robots.filter(|&n| n == 0 || n > phaseswarm_core::scenario::MAX_ROBOTS)
            {
                bail!(bad(format!(
                    "--robots {n}: must be between 1 and {}",
                    phaseswarm_core::scenario::MAX_ROBOTS
                )));
            }
            if threads == Some(0) {
                bail!(bad("--threads: must be at least 1"));
            }
            let base = if robots.is_some() || gap.is_some() {
                let gap = gap.unwrap_or(phaseswarm_runs::sweep::scene::DEFAULT_GAP);
                let spec = phaseswarm_runs::sweep::scene::builtin_passage(robots, gap)
                    .map_err(|e| bad(format!("--{e}")))?;
                Some(spec)
            } else {
                None
            };
            let spec = spec_with_overrides(
                base,
                scenario.as_deref(),
                method.as_deref(),
                seed,
                jitter,
                &set,
            )?;
            let resolved = spec.resolve().map_err(|e| blame_flag(e, jitter, &set))?;
            // Trajectories of huge swarms run to terabytes: off by default above this size.
            let big = resolved.robots.len() > TRAJECTORY_ROBOTS;
            if big && !no_trajectories && !trajectories {
                eprintln!(
                    "note: {} robots: trajectories.csv is not written above {TRAJECTORY_ROBOTS} robots unless --trajectories is given",
                    resolved.robots.len()
                );
            }
            let sel = output::OutputSelection {
                trajectories: !no_trajectories && (!big || trajectories),
            };
            // Trajectories are estimated before the run; above the budget they are thinned
            // (every k-th recorded frame) unless --trajectories asks for all of them.
            let budget = trajectory_budget.saturating_mul(1_000_000);
            let full = output::trajectory_bytes(&resolved, 1);
            let stride = if sel.trajectories && !trajectories {
                output::trajectory_stride(&resolved, budget)
            } else {
                1
            };
            let tc = resolved.params.control_period;
            let interval = |k: usize| (k * resolved.output_every) as f64 * tc;
            if stride > 1 {
                eprintln!(
                    "note: trajectories.csv at every {} s would be about {}, above --trajectory-budget {trajectory_budget} MB; recording every {} s instead (about {}); --trajectories records every frame",
                    fmt_secs(interval(1)),
                    output::human_bytes(full),
                    fmt_secs(interval(stride)),
                    output::human_bytes(output::trajectory_bytes(&resolved, stride))
                );
            } else if sel.trajectories && full > budget {
                eprintln!(
                    "note: trajectories.csv will be about {} (--trajectories)",
                    output::human_bytes(full)
                );
            }
            // By default a pool only pays off for large swarms (results are identical anyway).
            let threads = threads.unwrap_or_else(|| {
                if resolved.robots.len() >= 1_000 {
                    std::thread::available_parallelism().map_or(1, |n| n.get())
                } else {
                    1
                }
            });
            let out = out.unwrap_or_else(|| default_run_dir(&resolved));
            outdir::claim(&out, "run", &phaseswarm_scenario::to_toml(&resolved), force)?;
            let opts = output::RunOptions {
                trajectory_stride: stride,
            };
            let run = output::run_to_dir_with(
                &resolved,
                spec.jitter,
                &out,
                sel,
                false,
                threads,
                &opts,
                &progress::StepsProgress::default(),
            )?;
            let s = &run.summary;
            say!(
                "{} {} seed {}: {}; {}; min pair distance {:.4} m, min clearance {:.4} m, {} relaxed QPs, {:.3} s wall clock",
                s.scenario,
                s.method,
                s.seed,
                outcome_words(s.success_time, s.stall_time),
                if s.arrived_and_stayed == Some(true) {
                    "arrived and stayed".to_string()
                } else {
                    let cause = s.faults.as_ref().and_then(|f| f.failure_cause.as_deref());
                    format!(
                        "failure mode {}{} (docs/failure-modes.md)",
                        s.failure_mode.map_or("", |m| m.name()),
                        cause.map_or(String::new(), |c| format!(", {c}"))
                    )
                },
                s.min_pair_distance,
                s.min_obstacle_clearance,
                s.qp_relaxed_count,
                s.wall_clock_s
            );
            let traj = out.join("trajectories.csv");
            match std::fs::metadata(&traj) {
                Ok(m) if stride > 1 => say!(
                    "wrote {} (trajectories.csv {}, every {} s)",
                    out.display(),
                    output::human_bytes(m.len()),
                    fmt_secs(interval(stride))
                ),
                Ok(m) => say!(
                    "wrote {} (trajectories.csv {})",
                    out.display(),
                    output::human_bytes(m.len())
                ),
                Err(_) => say!("wrote {} (no trajectories.csv)", out.display()),
            }
            Ok(())
        }
        Command::Check { scenario } => {
            let spec = load_spec(&scenario).map_err(|e| bad(e.to_string()))?;
            let s = spec.resolve().map_err(|e| bad(e.to_string()))?;
            for w in spec.warnings(&s) {
                eprintln!("warning: {w}");
            }
            say!(
                "{}: ok — {} robots (leader {}), {} obstacles, method {}, {} steps of {} s, jitter {}, seed {}",
                scenario.display(),
                s.robots.len(),
                s.leader,
                s.obstacles.len(),
                s.method,
                s.steps(),
                s.params.control_period,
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
        } => {
            if !(jitter.is_finite() && jitter >= 0.0) {
                bail!(bad(format!(
                    "--jitter: must be a finite number >= 0, got {jitter}"
                )));
            }
            reproduce::reproduce(&reproduce::ReproduceSettings {
                seeds: seeds as usize,
                jitter,
                out,
                force,
            })
        }
        Command::Sweep(a) => sweep::sweep(a),
        Command::Merge(a) => sweep::merge(a),
        Command::Study(a) => sweep::study(a),
        Command::Tune(a) => tune::tune(a),
        Command::Animate(a) => animate::animate(a),
        Command::View(a) => view::view(a),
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

/// `run`'s default output directory: `out/run/NAME-METHOD-SEED`, the scenario name reduced to
/// characters that are safe in a path.
fn default_run_dir(s: &phaseswarm_core::Scenario) -> PathBuf {
    let name: String = s
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let name = name.trim_start_matches('.');
    let name = if name.is_empty() { "scenario" } else { name };
    PathBuf::from("out/run").join(format!("{name}-{}-{}", s.method.name(), s.seed))
}

/// Seconds without trailing zeros: `0.1`, `2`, `0.02`.
fn fmt_secs(s: f64) -> String {
    let t = format!("{s:.3}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A run's outcome in words, with the vocabulary of `docs/terms.md`: reached the target (at a
/// time), deadlocked (stalled and never reached it), or neither.
pub(crate) fn outcome_words(success: Option<f64>, stall: Option<f64>) -> String {
    match (success, stall) {
        (Some(t), None) => format!("reached the target at {t:.2} s"),
        (Some(t), Some(st)) => {
            format!("stalled at {st:.2} s, then reached the target at {t:.2} s")
        }
        (None, Some(st)) => format!("deadlocked: stalled from {st:.2} s, never reached the target"),
        (None, None) => "did not reach the target (kept moving, never stalled)".into(),
    }
}

/// An error of the resolved scenario, attributed to the command-line flag that set the value
/// when there is one (the file did not say it).
fn blame_flag(
    e: phaseswarm_scenario::ScenarioError,
    jitter: Option<f64>,
    set: &[String],
) -> anyhow::Error {
    let key = e.key.as_deref().unwrap_or("");
    if let Some(j) = jitter.filter(|_| key == "robots.jitter") {
        return bad(format!("--jitter {j}: {}", e.reason));
    }
    for kv in set {
        let name = kv.split_once('=').map_or(kv.as_str(), |(k, _)| k.trim());
        // The key names the parameter, or (for two inconsistent ones) the reason does.
        let named = key == format!("params.{name}")
            || (key.starts_with("params") && e.reason.contains(&format!("{name} =")));
        if named {
            return bad(format!("--set {kv}: {}", e.reason));
        }
    }
    bad(e.to_string())
}

/// The given spec, or the scenario file, or the built-in one, with command-line overrides.
fn spec_with_overrides(
    base: Option<ScenarioSpec>,
    path: Option<&Path>,
    method: Option<&str>,
    seed: Option<u64>,
    jitter: Option<f64>,
    set: &[String],
) -> Result<ScenarioSpec> {
    let mut spec = match (base, path) {
        (Some(spec), _) => spec,
        (None, Some(p)) => load_spec(p).map_err(|e| bad(e.to_string()))?,
        (None, None) => builtin_narrow_passage_spec(),
    };
    if let Some(m) = method {
        spec.set("method", m)
            .map_err(|e| bad(format!("--method: {e}")))?;
    }
    if let Some(s) = seed {
        spec.base.seed = s;
    }
    if let Some(j) = jitter {
        if !(j.is_finite() && j >= 0.0) {
            return Err(bad(format!(
                "--jitter: must be a finite number >= 0, got {j}"
            )));
        }
        spec.jitter = j;
    }
    for kv in set {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| bad(format!("--set {kv}: expected NAME=VALUE")))?;
        spec.set(k.trim(), v)
            .map_err(|e| bad(format!("--set {kv}: {e}")))?;
    }
    Ok(spec)
}
