//! The run policy of `phaseswarm run`: how command-line overrides change a scenario (and which
//! flag an error of the result is blamed on), what a valid scenario probably did not mean,
//! whether and how densely trajectories are written, how many threads a run gets by default,
//! and where its directory goes by default.

use crate::error::{Error, Result, bad};
use crate::outdir::Claimed;
use crate::output::{self, OutputSelection};
use crate::rundir::RunSummary;
use crate::single::SingleRun;
use phaseswarm_core::Scenario;
use phaseswarm_core::faults::FaultValue;
use phaseswarm_scenario::{ScenarioError, ScenarioSpec, builtin_narrow_passage_spec, load_spec};
use std::path::{Path, PathBuf};

/// Above this many robots `run` writes no trajectories unless asked.
pub const TRAJECTORY_ROBOTS: usize = 10_000;

/// From this many robots a run uses every core by default (a pool only pays off for large
/// swarms; results are identical for any thread count).
pub const POOL_ROBOTS: usize = 1_000;

/// The cores of this machine (1 when unknown): the default of `--jobs`.
pub fn available_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The default thread count of one run of `robots` robots.
pub fn default_threads(robots: usize) -> usize {
    if robots >= POOL_ROBOTS {
        available_threads()
    } else {
        1
    }
}

/// What the trajectory flags of `run` ask for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrajectoryRequest {
    /// `--no-trajectories`.
    pub none: bool,
    /// `--trajectories`: even above [`TRAJECTORY_ROBOTS`], and every recorded frame.
    pub all: bool,
    /// `--trajectory-budget` (MB).
    pub budget_mb: u64,
}

/// How a run's trajectories are written, decided before the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrajectoryPlan {
    /// Which files are written.
    pub selection: OutputSelection,
    /// Every `stride`-th recorded frame is written.
    pub stride: usize,
    /// The swarm is above [`TRAJECTORY_ROBOTS`] and no flag asked for trajectories: none are
    /// written (the caller says so).
    pub skipped_big: bool,
    /// Estimated size of trajectories.csv at every recorded frame (bytes).
    pub full_bytes: u64,
    /// The budget (bytes).
    pub budget: u64,
}

impl TrajectoryPlan {
    /// Trajectories of huge swarms run to terabytes: off by default above
    /// [`TRAJECTORY_ROBOTS`]. They are estimated before the run; above the budget they are
    /// thinned (every k-th recorded frame) unless every frame is asked for.
    pub fn new(s: &Scenario, req: TrajectoryRequest) -> TrajectoryPlan {
        let big = s.robots.len() > TRAJECTORY_ROBOTS;
        let selection = OutputSelection {
            trajectories: !req.none && (!big || req.all),
        };
        let budget = req.budget_mb.saturating_mul(1_000_000);
        let stride = if selection.trajectories && !req.all {
            output::trajectory_stride(s, budget)
        } else {
            1
        };
        TrajectoryPlan {
            selection,
            stride,
            skipped_big: big && !req.none && !req.all,
            full_bytes: output::trajectory_bytes(s, 1),
            budget,
        }
    }

    /// Seconds between written frames at `stride`.
    pub fn interval(s: &Scenario, stride: usize) -> f64 {
        (stride * s.output_every) as f64 * s.params.control_period
    }

    /// The notes of `run` on the trajectories of `s` (`budget_mb` as given by
    /// `--trajectory-budget`): none written above [`TRAJECTORY_ROBOTS`], thinned above the
    /// budget, or written whole above it.
    pub fn notes(&self, s: &Scenario, budget_mb: u64) -> Vec<String> {
        let mut notes = Vec::new();
        if self.skipped_big {
            notes.push(format!(
                "note: {} robots: trajectories.csv is not written above {TRAJECTORY_ROBOTS} robots unless --trajectories is given",
                s.robots.len()
            ));
        }
        if self.stride > 1 {
            notes.push(format!(
                "note: trajectories.csv at every {} s would be about {}, above --trajectory-budget {budget_mb} MB; recording every {} s instead (about {}); --trajectories records every frame",
                fmt_secs(TrajectoryPlan::interval(s, 1)),
                output::human_bytes(self.full_bytes),
                fmt_secs(TrajectoryPlan::interval(s, self.stride)),
                output::human_bytes(output::trajectory_bytes(s, self.stride))
            ));
        } else if self.selection.trajectories && self.full_bytes > self.budget {
            notes.push(format!(
                "note: trajectories.csv will be about {} (--trajectories)",
                output::human_bytes(self.full_bytes)
            ));
        }
        notes
    }
}

/// Seconds without trailing zeros: `0.1`, `2`, `0.02`.
pub fn fmt_secs(s: f64) -> String {
    let t = format!("{s:.3}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// `run`'s default output directory: `out/run/NAME-METHOD-SEED`, the scenario name reduced to
/// characters that are safe in a path.
pub fn default_run_dir(s: &Scenario) -> PathBuf {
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

/// A run's outcome in words, with the vocabulary of `docs/terms.md`: reached the target (at a
/// time), deadlocked (stalled and never reached it), or neither.
pub fn outcome_words(success: Option<f64>, stall: Option<f64>) -> String {
    match (success, stall) {
        (Some(t), None) => format!("reached the target at {t:.2} s"),
        (Some(t), Some(st)) => {
            format!("stalled at {st:.2} s, then reached the target at {t:.2} s")
        }
        (None, Some(st)) => format!("deadlocked: stalled from {st:.2} s, never reached the target"),
        (None, None) => "did not reach the target (kept moving, never stalled)".into(),
    }
}

/// The line `phaseswarm run` prints of a finished run: its outcome in words, whether it
/// arrived and stayed (or its failure mode), the robots through the gate and their steady flow
/// (a scene with a gate), the distances, the relaxed QPs and the wall clock.
pub fn summary_line(s: &RunSummary) -> String {
    let verdict = if s.arrived_and_stayed == Some(true) && s.ended == "decided" {
        format!(
            "arrived and stayed, run ended there ({} s simulated)",
            s.simulated_s
        )
    } else if s.arrived_and_stayed == Some(true) {
        "arrived and stayed".to_string()
    } else {
        let cause = s.faults.as_ref().and_then(|f| f.failure_cause.as_deref());
        format!(
            "failure mode {}{} (docs/failure-modes.md)",
            s.failure_mode.map_or("", |m| m.name()),
            cause.map_or(String::new(), |c| format!(", {c}"))
        )
    };
    let gate = s.gate.as_ref().map_or(String::new(), |g| {
        let flow = g
            .flow
            .map_or(String::new(), |f| format!(", {f:.2} robots/s"));
        format!(
            "; {} of {} robots through the gate{flow}",
            g.crossed, s.robots
        )
    });
    format!(
        "{} {} seed {}: {}; {verdict}{gate}; min pair distance {:.4} m, min clearance {:.4} m, {} relaxed QPs, {:.3} s wall clock",
        s.scenario,
        s.method,
        s.seed,
        outcome_words(s.success_time, s.stall_time),
        s.min_pair_distance,
        s.min_obstacle_clearance,
        s.qp_relaxed_count,
        s.wall_clock_s
    )
}

/// The command-line overrides of a scenario (`run`'s flags).
#[derive(Debug, Clone, Default)]
pub struct Overrides<'a> {
    /// `--method`.
    pub method: Option<&'a str>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--jitter`.
    pub jitter: Option<f64>,
    /// `--set NAME=VALUE`, in order.
    pub set: &'a [String],
}

impl Overrides<'_> {
    /// The given spec, or the scenario file, or the built-in one, with the overrides.
    pub fn apply(&self, base: Option<ScenarioSpec>, path: Option<&Path>) -> Result<ScenarioSpec> {
        let mut spec = match (base, path) {
            (Some(spec), _) => spec,
            (None, Some(p)) => load_spec(p).map_err(|e| bad(e.to_string()))?,
            (None, None) => builtin_narrow_passage_spec(),
        };
        if let Some(m) = self.method {
            spec.set("method", m)
                .map_err(|e| bad(format!("--method: {e}")))?;
        }
        if let Some(s) = self.seed {
            spec.base.seed = s;
        }
        if let Some(j) = self.jitter {
            spec.set_value("jitter", FaultValue::Number(j))
                .map_err(|e| bad(format!("--jitter: {e}")))?;
        }
        for kv in self.set {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| bad(format!("--set {kv}: expected NAME=VALUE")))?;
            spec.set(k.trim(), v)
                .map_err(|e| bad(format!("--set {kv}: {e}")))?;
        }
        Ok(spec)
    }

    /// An error of the resolved scenario, attributed to the command-line flag that set the
    /// value when there is one (the file did not say it).
    pub fn blame(&self, e: ScenarioError) -> Error {
        let key = e.key.as_deref().unwrap_or("");
        if let Some(j) = self.jitter.filter(|_| key == "robots.jitter") {
            return bad(format!("--jitter {j}: {}", e.reason));
        }
        for kv in self.set {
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
}

/// What `phaseswarm run` is asked: a scenario (a file, the built-in narrow passage for `robots`
/// robots and a `gap`, or the built-in one), its overrides, the trajectory flags, threads and
/// the directory.
#[derive(Debug, Clone)]
pub struct RunRequest<'a> {
    /// Scenario file; the built-in narrow passage when `None` (and no `robots`).
    pub scenario: Option<&'a Path>,
    /// The built-in narrow passage for this many robots instead of a file
    /// ([`phaseswarm_core::scenes::passage`], as a sweep's `robots` axis builds it).
    pub robots: Option<usize>,
    /// The built-in narrow passage's gap width (m; default 2.5), as a sweep's `gap` axis.
    pub gap: Option<f64>,
    /// The command-line overrides.
    pub overrides: Overrides<'a>,
    /// The trajectory flags.
    pub trajectories: TrajectoryRequest,
    /// Worker threads (default: [`default_threads`]).
    pub threads: Option<usize>,
    /// Output directory (default: [`default_run_dir`]).
    pub out: Option<PathBuf>,
    /// Replace the output directory whole, whatever it holds.
    pub force: bool,
}

/// A run checked and decided, not started: what [`RunRequest::prepare`] resolved.
#[derive(Debug, Clone)]
pub struct PreparedRun {
    /// The scenario as given, with the overrides.
    pub spec: ScenarioSpec,
    /// The scenario resolved (jitter applied).
    pub resolved: Scenario,
    /// How trajectories are written.
    pub trajectories: TrajectoryPlan,
    /// Worker threads.
    pub threads: usize,
    /// Output directory.
    pub out: PathBuf,
    /// Replace the output directory whole.
    pub force: bool,
}

impl RunRequest<'_> {
    /// Check the flags, build and resolve the scenario, decide trajectories, threads and the
    /// directory; nothing is written.
    pub fn prepare(&self) -> Result<PreparedRun> {
        let max = phaseswarm_core::scenario::MAX_ROBOTS;
        if let Some(n) = self.robots.filter(|&n| n == 0 || n > max) {
            return Err(bad(format!("--robots {n}: must be between 1 and {max}")));
        }
        if self.threads == Some(0) {
            return Err(bad("--threads: must be at least 1"));
        }
        let base = if self.robots.is_some() || self.gap.is_some() {
            let gap = self.gap.unwrap_or(crate::sweep::scene::DEFAULT_GAP);
            let spec = crate::sweep::scene::builtin_passage(self.robots, gap)
                .map_err(|e| bad(format!("--{e}")))?;
            Some(spec)
        } else {
            None
        };
        let spec = self.overrides.apply(base, self.scenario)?;
        let resolved = spec.resolve().map_err(|e| self.overrides.blame(e))?;
        let trajectories = TrajectoryPlan::new(&resolved, self.trajectories);
        Ok(PreparedRun {
            threads: self
                .threads
                .unwrap_or_else(|| default_threads(resolved.robots.len())),
            out: self
                .out
                .clone()
                .unwrap_or_else(|| default_run_dir(&resolved)),
            force: self.force,
            spec,
            resolved,
            trajectories,
        })
    }
}

/// Take `dir` for a run of `resolved` ([`crate::outdir::claim`] for the command `run`, the
/// resolved scenario as its inputs): new or empty, or an earlier run of the same resolved
/// scenario (replaced whole); anything else is refused unless `force` replaces it whole. The
/// policy of `phaseswarm run --out` and of Python's `run(out=...)`, which take each other's
/// directories of the same scenario.
pub fn claim_run_dir(dir: &Path, resolved: &Scenario, force: bool) -> Result<Claimed> {
    let inputs = phaseswarm_scenario::to_toml(resolved);
    crate::outdir::claim(dir, "run", &inputs, force)
}

impl PreparedRun {
    /// Take the output directory ([`claim_run_dir`]).
    pub fn claim(&self) -> Result<Claimed> {
        claim_run_dir(&self.out, &self.resolved, self.force)
    }

    /// The line `phaseswarm run` prints once the run has written its directory: where, and how
    /// large its trajectories.csv is (and how densely written), or that there is none.
    pub fn written_line(&self) -> String {
        let out = &self.out;
        match std::fs::metadata(out.join("trajectories.csv")) {
            Ok(m) if self.trajectories.stride > 1 => format!(
                "wrote {} (trajectories.csv {}, every {} s)",
                out.display(),
                output::human_bytes(m.len()),
                fmt_secs(TrajectoryPlan::interval(
                    &self.resolved,
                    self.trajectories.stride
                ))
            ),
            Ok(m) => format!(
                "wrote {} (trajectories.csv {})",
                out.display(),
                output::human_bytes(m.len())
            ),
            Err(_) => format!("wrote {} (no trajectories.csv)", out.display()),
        }
    }

    /// Run into the claimed directory ([`output::write_run`]), reporting the steps to
    /// `progress`.
    pub fn execute(&self, progress: &dyn crate::Progress) -> Result<output::RunOutput> {
        let run = SingleRun::new(&self.resolved, self.spec.jitter, self.threads)?;
        output::write_run(
            run,
            &self.out,
            self.trajectories.selection,
            false,
            &output::RunOptions {
                trajectory_stride: self.trajectories.stride,
            },
            progress,
        )
    }
}
