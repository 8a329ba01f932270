//! `phaseswarm`: run, check and reproduce CBF swarm simulations.
//!
//! Exit codes: 0 done, 2 bad input (scenario file, parameter, flag) or an output that cannot be
//! written. A numerical outcome (deadlock, missed target, relaxed QP) is a result, exit 0.

mod animate;
mod bench;
mod numfmt;
mod output;
mod reproduce;
mod rundir;
mod stats;
mod sweep;
mod view;

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use phaseswarm_core::Method;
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
        /// Method: forces, cbf, cbf-cos, cbf-perturb.
        #[arg(long)]
        method: Option<String>,
        /// Seed of the jitter (and of cbf-perturb's perturbations).
        #[arg(long, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Jitter amplitude of the start positions (m, ± per coordinate).
        #[arg(long, allow_negative_numbers = true)]
        jitter: Option<f64>,
        /// Override a parameter: NAME=VALUE (repeatable), e.g. --set gamma=2 --set c=0.5.
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Do not write trajectories.csv (written by default up to 10,000 robots).
        #[arg(long, conflicts_with = "trajectories")]
        no_trajectories: bool,
        /// Write trajectories.csv even above 10,000 robots.
        #[arg(long)]
        trajectories: bool,
        /// Instead of a scenario file: the narrow passage scaled to N robots (square lattice at
        /// spacing r_c, a wall with a gap scaled with the swarm).
        #[arg(long, value_name = "N", conflicts_with = "scenario")]
        robots: Option<usize>,
        /// Worker threads for one run (results are identical for any count); default: all cores.
        #[arg(long, value_name = "T")]
        threads: Option<usize>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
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
        /// Output directory.
        #[arg(long, default_value = "out/reproduce")]
        out: PathBuf,
    },
    /// List the model parameters with their symbols, units, equations and defaults.
    Params,
    /// Run a sweep file: many runs over parameter axes, in parallel, resumable, shardable.
    Sweep(sweep::SweepArgs),
    /// Merge the outputs of sharded sweeps into the files a single-machine sweep writes.
    Merge(sweep::MergeArgs),
    /// Run a named study (e.g. `paper`) and write its STUDY.md with plots.
    Study(sweep::StudyArgs),
    /// Render a run directory as an animation (GIF, or MP4 through ffmpeg).
    Animate(animate::AnimateArgs),
    /// Write a self-contained interactive HTML viewer of a run directory.
    View(view::ViewArgs),
    /// Measure simulation speed and memory at several swarm sizes.
    Bench(bench::BenchArgs),
}

/// Above this many robots `run` writes no trajectories unless asked.
const TRAJECTORY_ROBOTS: usize = 10_000;

/// An error for bad input (exit code 2, like every error of this tool).
fn bad(msg: impl Into<String>) -> anyhow::Error {
    anyhow::anyhow!(msg.into())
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
            robots,
            threads,
            out,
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
            let base = robots
                .map(|n| ScenarioSpec::new(phaseswarm_core::scenario::scaled_passage(n), 0.0));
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
            // By default a pool only pays off for large swarms (results are identical anyway).
            let threads = threads.unwrap_or_else(|| {
                if resolved.robots.len() >= 1_000 {
                    std::thread::available_parallelism().map_or(1, |n| n.get())
                } else {
                    1
                }
            });
            let run = output::run_to_dir(&resolved, spec.jitter, &out, sel, false, threads)?;
            let s = &run.summary;
            println!(
                "{} {} seed {}: min pair distance {:.4} m, min clearance {:.4} m, success {}, stall {}, {} relaxed QPs, {:.3} s wall clock",
                s.scenario,
                s.method,
                s.seed,
                s.min_pair_distance,
                s.min_obstacle_clearance,
                s.success_time
                    .map_or("none".into(), |t| format!("at {t:.2} s")),
                s.stall_time
                    .map_or("none".into(), |t| format!("from {t:.2} s")),
                s.qp_relaxed_count,
                s.wall_clock_s
            );
            println!("wrote {}", out.display());
            Ok(())
        }
        Command::Check { scenario } => {
            let spec = load_spec(&scenario).map_err(|e| bad(e.to_string()))?;
            let s = spec.resolve().map_err(|e| bad(e.to_string()))?;
            println!(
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
        Command::Reproduce { seeds, jitter, out } => {
            if !(jitter.is_finite() && jitter >= 0.0) {
                bail!(bad(format!(
                    "--jitter: must be a finite number >= 0, got {jitter}"
                )));
            }
            reproduce::reproduce(&reproduce::ReproduceSettings {
                seeds: seeds as usize,
                jitter,
                out,
            })
        }
        Command::Sweep(a) => sweep::sweep(a),
        Command::Merge(a) => sweep::merge(a),
        Command::Study(a) => sweep::study(a),
        Command::Animate(a) => animate::animate(a),
        Command::View(a) => view::view(a),
        Command::Bench(a) => bench::bench(a),
        Command::Params => {
            println!(
                "{:<18} {:>10} {:<8} {:<36} meaning",
                "name", "default", "unit", "equation"
            );
            for p in phaseswarm_core::ModelParams::INFO {
                println!(
                    "{:<18} {:>10} {:<8} {:<36} {}",
                    p.name, p.default, p.unit, p.equation, p.meaning
                );
            }
            Ok(())
        }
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
        spec.base.method = Method::from_name(m).ok_or_else(|| {
            bad(format!(
                "--method: unknown method \"{m}\" (expected one of: {})",
                Method::ALL.map(|m| m.name()).join(", ")
            ))
        })?;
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
        let value: f64 = v
            .trim()
            .parse()
            .map_err(|_| bad(format!("--set {kv}: `{v}` is not a number")))?;
        spec.base
            .params
            .set(k.trim(), value)
            .map_err(|e| bad(format!("--set {kv}: {e}")))?;
    }
    Ok(spec)
}
