//! # phaseswarm-scenario
//!
//! Scenario files (TOML) → validated [`phaseswarm_core::Scenario`]s, with errors that name the
//! file, the line and the key: `scenarios/x.toml:14: robots.positions[3]: is 0.5000 m from robot
//! 2, closer than the safety distance r_s = 0.8`. Equation and figure numbers are those of
//! *Control Input Design for a Robot Swarm Maintaining Safety Distances in Crowded Environment*,
//! Symmetry 13(3):478 (2021), doi:10.3390/sym13030478.
//!
//! - [`load`] reads and resolves a file in one go;
//! - [`load_spec`] / [`parse_spec`] give a [`ScenarioSpec`] — the file's content before jitter —
//!   that a caller (the CLI) may change (method, seed, jitter, parameters) before
//!   [`ScenarioSpec::resolve`];
//! - [`builtin_narrow_passage_spec`] is the shipped `scenarios/narrow-passage.toml`, the paper's
//!   Fig. 5 scene, equal to [`phaseswarm_core::scenario::narrow_passage`];
//! - [`to_toml`] writes a resolved scenario back as a file that reads back exactly.
//!
//! # File format, version 1
//!
//! Every key not listed here is rejected, anywhere in the file. Wherever a number is expected
//! an integer is accepted too (`min = [0, 0]`, `duration = 200`). Points are `[x, y]` in m.
//!
//! ```toml
//! version = 1                 # required; this build reads version 1 only
//! name = "narrow-passage"     # optional; default: the file name without extension
//! method = "cbf-cos"          # forces | cbf | cbf-cos | cbf-perturb (default cbf-cos), or
//!                             # cbf-rhr | cbf-yield | cbf-robust (docs/robust-methods.md)
//! integrator = "zoh"          # zoh | euler (default zoh)
//! obstacle_cbf = "surface"    # surface | fixed-point (default surface)
//! numerics = "exact"          # exact | fast (default exact): how exp (Eq. 4) and atan2 (Eq. 16)
//!                             # are computed; fast is faster and changes bits (docs/fast-math.md)
//! seed = 0                    # non-negative integer (u64), default 0: seeds jitter and perturbations
//! duration = 200.0            # required: simulated time in s (> 0, at least one control period)
//! stop_when_decided = false   # default false: end the run at the arrive-and-stay check when the
//!                             # swarm arrived and stayed, not at `duration` (its metrics then cover
//!                             # the simulated span; docs/failure-modes.md); a sweep sets it itself
//!
//! [field]                     # required
//! min = [0.0, 0.0]            # required: lower-left corner
//! max = [16.0, 16.0]          # required: upper-right corner (min < max in both coordinates)
//! walls = true                # default true: close the field with four boundary segments,
//!                             # obstacles in the order bottom, right, top, left, placed before
//!                             # the [[obstacles]] below
//!
//! [[obstacles]]               # any number of them, each one of:
//! type = "rect"               #   rect:    min = [x, y], max = [x, y]   (min < max)
//! min = [7.5, 0.0]            #   polygon: vertices = [[x, y], ...]   (>= 3, strictly convex,
//! max = [8.5, 6.75]           #            either orientation)
//!                             #   circle:  center = [x, y], radius = r  (r > 0)
//!                             #   segment: a = [x, y], b = [x, y]       (a != b; a thin wall)
//!
//! [robots]                    # required: exactly one of `positions` and `lattice`
//! positions = [[5.0, 8.0], [4.0, 8.0]]
//! # lattice = { kind = "hexagonal", origin = [1.0, 1.0], count = 20, columns = 5, spacing = 1.0 }
//! #   kind: hexagonal | square; count >= 1; columns >= 1 (robots per row, rows stacked in +y);
//! #   spacing > 0 (see phaseswarm_core::scenario::lattice)
//! jitter = 0.0                # default 0: each coordinate moves by a uniform draw in ±jitter m,
//!                             # seeded by `seed`, redrawn until the layout is safe
//!
//! [leader]                    # required
//! index = 0                   # default 0: which robot leads; or instead
//! # placement = "middle"      #   front | middle | back: the robot farthest ahead along the
//!                             #   first leg (of those within 0.5 m of it, the one nearest the
//!                             #   leg's line), nearest the centroid, or farthest behind
//! waypoints = [[5.0, 8.0], [6.5, 8.0], [9.5, 8.0], [12.0, 8.0]]  # required, >= 2 points
//! cruise_speed = 0.10         # required: m/s (> 0)
//!
//! [target]                    # required
//! point = [12.0, 8.0]         # required
//! radius = 2.0                # default 2.0 (the paper's success criterion), > 0
//!
//! [gate]                      # optional: a segment across a bottleneck; the run counts the
//! from = [8.5, 6.75]          # robots through it and reports the flow (summary.json `gate`,
//! to = [8.5, 9.25]            # runs.csv gate_*; docs/terms.md). A measurement only.
//!
//! [output]                    # optional
//! every = 10                  # default 10: record outputs every this many control steps (>= 1)
//!
//! [params]                    # optional: overrides of the model parameters by symbol
//! gamma = 4.0                 # (tc, m, k_d, r_v, k_f, r_c, k_p, k_o, d_o, r_s, r_so, gamma,
//!                             #  omega_0, omega_l, kappa, c, ...: phaseswarm_core::params)
//!
//! [faults.noise]              # optional, all off by default (docs/faults.md)
//! model = "uniform"           # none (default) | uniform (each component ±bound) | gaussian (σ)
//! position = 0.02             # m, on each component of a neighbour's relative position (>= 0)
//! velocity = 0.02             # m/s, on each component of a neighbour's relative velocity (>= 0)
//! obstacle = 0.02             # m, on each component of an obstacle's surface point (>= 0)
//! margin = false              # robust CBF margin for these bounds (gaussian: for 3σ)
//!
//! [faults.input_limit]        # optional
//! u_max = 20.0                # N (> 0); absent or inf: no limit
//! shape = "disc"              # disc (inscribed polygon of `sides` sides) | box (|u_x|, |u_y| ≤ u_max)
//! sides = 64                  # 3..=4096
//!
//! [faults.messages]           # optional: the neighbours' phases arrive as messages
//! loss = 0.1                  # probability a message j→i is lost, per ordered pair and step, [0, 1]
//! delay = 5                   # control periods from sending to receiving (integer >= 0)
//! timeout = 50                # default 50: a phase older than this many periods is unknown
//! predict = false             # advance a received phase by Ω_j·Tc·age (not in the paper)
//!
//! [faults.failures]           # optional: robots fail (stop or vanish)
//! mode = "stop"               # stop (default: coasts to rest, a still obstacle) | vanish (removed)
//! time = 30.0                 # s: the chosen robots fail at step round(time/Tc); or
//! rate = 0.0                  # per robot per second: exponential failure times (not with time)
//! count = 3                   # this many followers, chosen at random (seeded); or
//! robots = [4, 7]             # these robots (indices, not the leader; not with count)
//! leader = false              # the leader fails too
//! ```
//!
//! Beyond the rules of [`Scenario::validate`] (safety distances between robots and from
//! obstacles, leader index in range, a path of non-zero length, positive speeds, radii and
//! duration, valid parameters), a file must have: robots, waypoints and the target inside the
//! field (boundary included); valid obstacle shapes; parameter names that exist, each value in its
//! range; and a jitter for which a safe layout can be drawn.
//!
//! Errors carry the key path in the terms above (`robots.positions[3]`, `leader.waypoints[1]`,
//! `obstacles[2]` — counting the file's `[[obstacles]]` from 0, walls not included —
//! `params.r_s`, `faults.noise.model`) and the line of that key where the file has it.

use phaseswarm_core::Scenario;
use phaseswarm_core::geometry::Vec2;
use std::path::Path;

mod error;
mod parse;
pub mod reader;
mod set;
pub mod sweep;
mod warnings;
mod write;

use error::Locations;
pub use error::ScenarioError;
pub use parse::FORMAT_VERSION;
pub use write::{to_toml, toml_float, toml_string};

/// A scenario file's content before jitter: the explicit [`Scenario`] with the start positions
/// as written (or generated by the lattice), and the jitter amplitude still to apply.
///
/// Callers may change `base.method`, `base.seed`, `jitter` and `base.params` (with
/// [`phaseswarm_core::ModelParams::set`]) before [`ScenarioSpec::resolve`]; errors still name
/// the file and the line of the offending key.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioSpec {
    /// The scenario as written, before jitter.
    pub base: Scenario,
    /// Jitter amplitude (m) per coordinate, applied by [`ScenarioSpec::resolve`] with seed
    /// `base.seed`.
    pub jitter: f64,
    origin: String,
    locations: Locations,
    /// Whether `base.obstacles` starts with the four field walls.
    walls: bool,
    /// How many obstacles the file lists in `[[obstacles]]`.
    file_obstacles: usize,
}

/// Names of the walls added by `field.walls = true`, in order.
const WALL_NAMES: [&str; 4] = ["bottom", "right", "top", "left"];

impl ScenarioSpec {
    /// A spec that did not come from a file (its errors name the origin `<in-memory>` and have
    /// no lines).
    pub fn new(base: Scenario, jitter: f64) -> Self {
        let file_obstacles = base.obstacles.len();
        ScenarioSpec {
            base,
            jitter,
            origin: "<in-memory>".into(),
            locations: Locations::default(),
            walls: false,
            file_obstacles,
        }
    }

    /// Where the spec came from: the path given to [`load_spec`] or the origin given to
    /// [`parse_spec`].
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// An error about the key path `key` (in the file format's terms), located at the line of
    /// that key — or of the nearest enclosing key — if the file has it.
    pub fn error_at(&self, key: &str, reason: impl Into<String>) -> ScenarioError {
        ScenarioError {
            origin: self.origin.clone(),
            key: Some(key.to_string()),
            line: self.locations.find(key),
            reason: reason.into(),
        }
    }

    /// Validate `base`, apply the jitter (when it is not 0) with seed `base.seed`, and validate
    /// the result again.
    pub fn resolve(&self) -> Result<Scenario, ScenarioError> {
        self.check(&self.base)?;
        if self.jitter == 0.0 {
            return Ok(self.base.clone());
        }
        let s = self
            .base
            .jittered(self.jitter, self.base.seed)
            .map_err(|e| self.error_at(&e.key, e.reason))?;
        // The base layout was valid: whatever breaks now, the jitter broke.
        self.check(&s).map_err(|e| {
            let what = match &e.key {
                Some(key) => format!("{key} {}", e.reason),
                None => e.reason.clone(),
            };
            self.error_at(
                "robots.jitter",
                format!(
                    "a jitter of ±{} m with seed {} breaks the layout: {what}; use a smaller jitter or another seed",
                    self.jitter, self.base.seed
                ),
            )
        })?;
        Ok(s)
    }

    /// How the error messages call obstacle `k` of `base.obstacles`.
    fn obstacle_name(&self, s: &Scenario, k: usize) -> String {
        let walls = if self.walls { WALL_NAMES.len() } else { 0 };
        if s.obstacles.len() != walls + self.file_obstacles {
            // The caller changed the obstacles: only the index is known.
            return format!("obstacle {k} ({})", s.obstacles[k].kind());
        }
        if k < walls {
            return format!("the {} wall (field.walls)", WALL_NAMES[k]);
        }
        let key = format!("obstacles[{}]", k - walls);
        match self.locations.find(&key) {
            Some(line) => format!("{key} ({}, line {line})", s.obstacles[k].kind()),
            None => format!("{key} ({})", s.obstacles[k].kind()),
        }
    }

    /// The file-level rules, then core's [`Scenario::validate`].
    fn check(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let (lo, hi) = s.field;
        let field_ok = lo.is_finite() && hi.is_finite() && lo.x < hi.x && lo.y < hi.y;
        // Core reports bad parameters and a bad field first; our rules need both to be valid.
        // Core reports bad parameters, a bad field and bad obstacles first; our rules need all
        // three to be valid (an obstacle's nearest point is only defined for a valid shape).
        if s.params.validate().is_ok() && field_ok && s.validate_obstacles().is_ok() {
            let inside = |p: Vec2| lo.x <= p.x && p.x <= hi.x && lo.y <= p.y && p.y <= hi.y;
            let field = format!("[{}, {}] × [{}, {}]", lo.x, hi.x, lo.y, hi.y);
            if let Some((i, x)) = s
                .robots
                .iter()
                .enumerate()
                .find(|(_, x)| x.is_finite() && !inside(**x))
            {
                return Err(self.error_at(
                    &format!("robots.positions[{i}]"),
                    format!("is at ({}, {}), outside the field {field}", x.x, x.y),
                ));
            }
            // The robot-versus-obstacle rule is core's (one function), named our way.
            if let Some(o) = s.robot_obstacle_overlap() {
                let what = if o.distance < 0.0 {
                    "inside".to_string()
                } else {
                    format!("{:.4} m from", o.distance)
                };
                return Err(self.error_at(
                    &format!("robots.positions[{}]", o.robot),
                    format!(
                        "is {what} {}, closer than r_so = {}",
                        self.obstacle_name(s, o.obstacle),
                        s.params.obstacle_safety_distance
                    ),
                ));
            }
            for (k, w) in s.waypoints.iter().enumerate() {
                if w.is_finite() && !inside(*w) {
                    return Err(self.error_at(
                        &format!("leader.waypoints[{k}]"),
                        format!("is at ({}, {}), outside the field {field}", w.x, w.y),
                    ));
                }
            }
            if s.target.is_finite() && !inside(s.target) {
                return Err(self.error_at(
                    "target.point",
                    format!(
                        "is at ({}, {}), outside the field {field}",
                        s.target.x, s.target.y
                    ),
                ));
            }
        }
        s.validate().map_err(|e| self.error_at(&e.key, e.reason))
    }
}

/// Parse a scenario file's text; `origin` (usually the path) names it in errors, and its file
/// stem is the default `name`.
pub fn parse_spec(text: &str, origin: &str) -> Result<ScenarioSpec, ScenarioError> {
    parse::parse(text, origin)
}

/// Read and parse the scenario file at `path` (not yet resolved: see [`ScenarioSpec::resolve`]).
pub fn load_spec(path: &Path) -> Result<ScenarioSpec, ScenarioError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| {
        ScenarioError::new(
            origin.clone(),
            format!("cannot read the scenario file: {e}"),
        )
    })?;
    parse_spec(&text, &origin)
}

/// Read, parse and resolve the scenario file at `path`.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    load_spec(path)?.resolve()
}

/// The text of the shipped `scenarios/narrow-passage.toml`.
pub const NARROW_PASSAGE_TOML: &str = include_str!("../../../scenarios/narrow-passage.toml");

/// The shipped `scenarios/narrow-passage.toml` (built into the binary): the paper's Fig. 5 scene
/// in our reading. Resolved, it equals [`phaseswarm_core::scenario::narrow_passage`].
pub fn builtin_narrow_passage_spec() -> ScenarioSpec {
    parse_spec(NARROW_PASSAGE_TOML, "scenarios/narrow-passage.toml")
        .unwrap_or_else(|e| panic!("the built-in scenario does not parse: {e}"))
}
