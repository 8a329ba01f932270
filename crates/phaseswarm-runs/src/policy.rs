//! The run policy of `phaseswarm run`: how command-line overrides change a scenario (and which
//! flag an error of the result is blamed on), what a valid scenario probably did not mean,
//! whether and how densely trajectories are written, how many threads a run gets by default,
//! and where its directory goes by default.

use crate::error::{Error, Result, bad};
use crate::output::{self, OutputSelection};
use phaseswarm_core::{Method, Numerics, Scenario};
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
            spec.base.method = Method::from_name(m).ok_or_else(|| {
                bad(format!(
                    "--method: unknown method \"{m}\" (expected one of: {})",
                    Method::ALL.map(|m| m.name()).join(", ")
                ))
            })?;
        }
        if let Some(s) = self.seed {
            spec.base.seed = s;
        }
        if let Some(j) = self.jitter {
            if !(j.is_finite() && j >= 0.0) {
                return Err(bad(format!(
                    "--jitter: must be a finite number >= 0, got {j}"
                )));
            }
            spec.jitter = j;
        }
        for kv in self.set {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| bad(format!("--set {kv}: expected NAME=VALUE")))?;
            if let Some(key) = k.trim().strip_prefix("faults.") {
                spec.base
                    .faults
                    .set(key, phaseswarm_core::faults::FaultValue::parse(v))
                    .map_err(|e| bad(format!("--set {kv}: {e}")))?;
                continue;
            }
            if k.trim() == "numerics" {
                spec.base.numerics = Numerics::from_name(v.trim()).ok_or_else(|| {
                    bad(format!(
                        "--set {kv}: unknown numerics \"{}\" (expected one of: {})",
                        v.trim(),
                        Numerics::ALL.map(|n| n.name()).join(", ")
                    ))
                })?;
                continue;
            }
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

/// What a valid scenario probably did not mean: a target or a waypoint inside an obstacle, a
/// target outside the field, a target circle as large as the field. Each names the file, the
/// line and the key.
pub fn scenario_warnings(spec: &ScenarioSpec, s: &Scenario) -> Vec<String> {
    let mut out = Vec::new();
    let inside = |p: phaseswarm_core::Vec2| {
        s.obstacles
            .iter()
            .enumerate()
            .find(|(_, o)| o.nearest(p).distance < 0.0)
            .map(|(i, o)| format!("inside obstacle {i} (a {})", o.kind()))
    };
    let t = s.target;
    if let Some(what) = inside(t) {
        out.push(spec.error_at(
            "target.point",
            format!(
                "the target ({}, {}) is {what}: the swarm centre can never settle there",
                t.x, t.y
            ),
        ));
    }
    let (lo, hi) = s.field;
    if t.x < lo.x || t.x > hi.x || t.y < lo.y || t.y > hi.y {
        out.push(spec.error_at(
            "target.point",
            format!(
                "the target ({}, {}) is outside the field [{}, {}] × [{}, {}]",
                t.x, t.y, lo.x, hi.x, lo.y, hi.y
            ),
        ));
    }
    let corners = [
        lo,
        hi,
        phaseswarm_core::Vec2::new(lo.x, hi.y),
        phaseswarm_core::Vec2::new(hi.x, lo.y),
    ];
    let farthest = corners.iter().map(|c| (*c - t).norm()).fold(0.0, f64::max);
    if s.target_radius >= farthest {
        out.push(spec.error_at(
            "target.radius",
            format!("the target radius {} m covers the whole field (its farthest corner is {farthest:.3} m from the target): every run reaches the target at once", s.target_radius),
        ));
    } else if s.target_radius > (hi.x - lo.x).min(hi.y - lo.y) {
        out.push(spec.error_at(
            "target.radius",
            format!(
                "the target radius {} m is larger than the field's width or height ({} × {} m)",
                s.target_radius,
                hi.x - lo.x,
                hi.y - lo.y
            ),
        ));
    }
    for (i, w) in s.waypoints.iter().enumerate() {
        if let Some(what) = inside(*w) {
            out.push(spec.error_at(
                &format!("leader.waypoints[{i}]"),
                format!(
                    "waypoint {i} ({}, {}) is {what}: the leader is led into it",
                    w.x, w.y
                ),
            ));
        }
    }
    out.into_iter().map(|e| e.to_string()).collect()
}

/// What `phaseswarm run` is asked: a scenario (a file, the scaled passage of `robots` robots,
/// or the built-in one), its overrides, the trajectory flags, threads and the directory.
#[derive(Debug, Clone)]
pub struct RunRequest<'a> {
    /// Scenario file; the built-in narrow passage when `None` (and no `robots`).
    pub scenario: Option<&'a Path>,
    /// The narrow passage scaled to this many robots instead of a file.
    pub robots: Option<usize>,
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
        let base = self
            .robots
            .map(|n| ScenarioSpec::new(phaseswarm_core::scenario::scaled_passage(n), 0.0));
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

impl PreparedRun {
    /// Take the output directory ([`crate::outdir::claim`]).
    pub fn claim(&self) -> Result<crate::outdir::Claimed> {
        let inputs = phaseswarm_scenario::to_toml(&self.resolved);
        crate::outdir::claim(&self.out, "run", &inputs, self.force)
    }

    /// Run into the claimed directory, reporting the steps to `progress`.
    pub fn execute(&self, progress: &dyn crate::Progress) -> Result<output::RunOutput> {
        output::run_to_dir_with(
            &self.resolved,
            self.spec.jitter,
            &self.out,
            self.trajectories.selection,
            false,
            self.threads,
            &output::RunOptions {
                trajectory_stride: self.trajectories.stride,
            },
            progress,
        )
    }
}
