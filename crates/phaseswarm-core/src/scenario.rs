//! A fully resolved scenario: everything a run needs, already validated and explicit.
//!
//! Scenario *files* (TOML) are the business of the `phaseswarm-scenario` crate; this module holds
//! the in-memory form, its validation (errors name the key path, e.g. `robots.positions[3]`;
//! every obstacle is checked, so no distance query meets a broken shape) and the seeded jitter
//! of start positions. The built-in scenes, which are scenarios, are its child
//! module [`scenes`] (re-exported here and as `crate::scenes`); [`ValidationError`] and
//! [`MAX_ROBOTS`] come from the crate's `validation` module (re-exported here).

pub use crate::config::{Integrator, Numerics, ObstacleCbf};
use crate::faults::Faults;
pub use crate::gate::Gate;
use crate::geometry::Vec2;
pub use crate::methods::Method;
use crate::obstacles::Obstacle;
use crate::params::ModelParams;
pub use crate::validation::{MAX_ROBOTS, ValidationError};
pub use scenes::{
    LatticeKind, NARROW_PASSAGE_ROBOTS, lattice, narrow_passage, narrow_passage_with_gap,
    scaled_passage,
};

pub mod scenes;
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// The longest run accepted, in control periods.
pub(crate) const MAX_STEPS: u64 = 1_000_000_000;

/// A resolved, explicit scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Free-form name.
    pub name: String,
    /// Numeric model parameters (Table 1 defaults with overrides applied).
    pub params: ModelParams,
    /// Controller.
    pub method: Method,
    /// Discretization of Eq. (1).
    pub integrator: Integrator,
    /// Reading of the obstacle CBF.
    pub obstacle_cbf: ObstacleCbf,
    /// How `exp` and `atan2` are computed per robot-step (`exact` by default; `fast` is the
    /// opt-in option of docs/fast-math.md, with different bits).
    #[serde(default, skip_serializing_if = "Numerics::is_default")]
    pub numerics: Numerics,
    /// Field bounds `(min, max)`, for figures (walls themselves are obstacles).
    pub field: (Vec2, Vec2),
    /// Static obstacles (validated shapes).
    pub obstacles: Vec<Obstacle>,
    /// Start positions of the robots (after any jitter); all start at rest with phase 0.
    pub robots: Vec<Vec2>,
    /// Index of the leader in `robots`.
    pub leader: usize,
    /// The leader's path, at least two points.
    pub waypoints: Vec<Vec2>,
    /// The leader's cruise speed `v_cruise` (m/s).
    pub cruise_speed: f64,
    /// Target point of the swarm centre.
    pub target: Vec2,
    /// Success radius around the target (m); the paper uses 2 m.
    pub target_radius: f64,
    /// A segment the run counts robots crossing, for the flow through a bottleneck
    /// ([`crate::gate`]; `[gate]` in a scenario file). A measurement only: no robot senses it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gate: Option<Gate>,
    /// Simulated time (s).
    pub duration: f64,
    /// Seed of every random choice in the run (jitter, perturbations).
    pub seed: u64,
    /// Outputs are recorded every this many control steps.
    pub output_every: usize,
    /// End the run once its outcome is decided: at the arrive-and-stay check
    /// ([`crate::diagnosis`]) when the swarm arrived and stayed, instead of at `duration`
    /// (the run's metrics then cover the simulated span only; [`crate::metrics::Termination`]).
    /// Off by default.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stop_when_decided: bool,
    /// Fault models (`[faults]`: sensing noise, input limits, …), all off by default.
    #[serde(default, skip_serializing_if = "Faults::is_default")]
    pub faults: Faults,
}

fn positive(key: &str, v: f64) -> Result<(), ValidationError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ValidationError::new(
            key,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

impl Scenario {
    /// Number of control steps in the run: `round(duration / Tc)`.
    pub fn steps(&self) -> usize {
        (self.duration / self.params.control_period).round() as usize
    }

    /// Check every rule a run relies on. Key paths follow the scenario file format. The checks
    /// run in this order, and the first error is returned: parameters and field, swarm and path,
    /// duration and numerics, obstacle shapes, start layout, faults.
    pub fn validate(&self) -> Result<(), ValidationError> {
        self.validate_params_and_field()?;
        self.validate_swarm_and_path()?;
        self.validate_duration_and_numerics()?;
        self.validate_obstacles()?;
        self.validate_start_layout()?;
        if let Some(g) = &self.gate {
            g.validate()?;
        }
        self.faults.validate()?;
        self.faults.validate_swarm(self.robots.len(), self.leader)?;
        crate::takeover::validate(self.method, &self.faults.failures)
    }

    /// The model parameters, and a field with min < max.
    fn validate_params_and_field(&self) -> Result<(), ValidationError> {
        self.params.validate().map_err(|e| {
            let key = match &e {
                crate::params::ParamError::OutOfRange { name, .. } => format!("params.{name}"),
                crate::params::ParamError::Inconsistent { name, .. } => format!("params.{name}"),
                _ => "params".to_string(),
            };
            ValidationError::new(key, e.to_string())
        })?;
        let (lo, hi) = self.field;
        if !(lo.is_finite() && hi.is_finite() && lo.x < hi.x && lo.y < hi.y) {
            return Err(ValidationError::new(
                "field",
                "needs min < max in both coordinates",
            ));
        }
        Ok(())
    }

    /// Robots and leader index, the leader's path and speed, the target.
    fn validate_swarm_and_path(&self) -> Result<(), ValidationError> {
        if self.robots.is_empty() {
            return Err(ValidationError::new(
                "robots",
                "at least one robot is needed",
            ));
        }
        if self.leader >= self.robots.len() {
            return Err(ValidationError::new(
                "leader.index",
                format!(
                    "is {} but there are only {} robots (indices 0..{})",
                    self.leader,
                    self.robots.len(),
                    self.robots.len() - 1
                ),
            ));
        }
        if self.waypoints.len() < 2 {
            return Err(ValidationError::new(
                "leader.waypoints",
                format!("needs at least 2 points, got {}", self.waypoints.len()),
            ));
        }
        for (k, w) in self.waypoints.iter().enumerate() {
            if !w.is_finite() {
                return Err(ValidationError::new(
                    format!("leader.waypoints[{k}]"),
                    "coordinates must be finite",
                ));
            }
        }
        if self.waypoints.windows(2).all(|w| w[0] == w[1]) {
            return Err(ValidationError::new(
                "leader.waypoints",
                "the path has zero length",
            ));
        }
        positive("leader.cruise_speed", self.cruise_speed)?;
        positive("target.radius", self.target_radius)?;
        if !self.target.is_finite() {
            return Err(ValidationError::new(
                "target.point",
                "coordinates must be finite",
            ));
        }
        Ok(())
    }

    /// Duration and step count, swarm size, and the step-size limits of the CBF and Euler.
    fn validate_duration_and_numerics(&self) -> Result<(), ValidationError> {
        positive("duration", self.duration)?;
        let steps = self.duration / self.params.control_period;
        if steps > MAX_STEPS as f64 {
            return Err(ValidationError::new(
                "duration",
                format!(
                    "{} s is {steps:.3e} control periods; at most {MAX_STEPS} are allowed",
                    self.duration
                ),
            ));
        }
        if self.robots.len() > MAX_ROBOTS {
            return Err(ValidationError::new(
                "robots",
                format!(
                    "{} robots; at most {MAX_ROBOTS} are supported",
                    self.robots.len()
                ),
            ));
        }
        let gamma_tc = self.params.gamma * self.params.control_period;
        if gamma_tc >= 1.0 {
            return Err(ValidationError::new(
                "params.gamma",
                format!(
                    "gamma · tc = {gamma_tc} must be below 1: the CBF is imposed once per control period, and a larger step overshoots the barrier"
                ),
            ));
        }
        let euler = self.params.damping_rate() * self.params.control_period;
        if self.integrator == Integrator::Euler && euler >= 2.0 {
            return Err(ValidationError::new(
                "integrator",
                format!(
                    "forward Euler is unstable with k_d · tc / m = {euler} ≥ 2; use \"zoh\" or a smaller tc"
                ),
            ));
        }
        if self.steps() == 0 {
            return Err(ValidationError::new(
                "duration",
                format!("{} s is shorter than one control period", self.duration),
            ));
        }
        if self.output_every == 0 {
            return Err(ValidationError::new(
                "output.every",
                "must be at least 1 step",
            ));
        }
        Ok(())
    }

    /// Finite start positions, no pair closer than r_s, no robot closer than r_so to an obstacle.
    fn validate_start_layout(&self) -> Result<(), ValidationError> {
        let p = &self.params;
        for (k, x) in self.robots.iter().enumerate() {
            if !x.is_finite() {
                return Err(ValidationError::new(
                    format!("robots.positions[{k}]"),
                    "coordinates must be finite",
                ));
            }
        }
        if let Some((i, j, d)) =
            crate::neighbors::first_pair_closer_than(&self.robots, p.safety_distance)
        {
            return Err(ValidationError::new(
                format!("robots.positions[{j}]"),
                format!(
                    "is {d:.4} m from robot {i}, closer than the safety distance r_s = {}",
                    p.safety_distance
                ),
            ));
        }
        if let Some(o) = self.robot_obstacle_overlap() {
            let what = if o.distance < 0.0 {
                "inside".to_string()
            } else {
                format!("{:.4} m from", o.distance)
            };
            return Err(ValidationError::new(
                format!("robots.positions[{}]", o.robot),
                format!(
                    "is {what} obstacle {} ({}), closer than r_so = {}",
                    o.obstacle,
                    self.obstacles[o.obstacle].kind(),
                    p.obstacle_safety_distance
                ),
            ));
        }
        Ok(())
    }

    /// Check every obstacle's shape ([`Obstacle::validated`]): finite coordinates, a rectangle
    /// with min < max, a circle with radius > 0, a segment with distinct ends, a convex polygon
    /// with at least three distinct vertices stored counter-clockwise (as `validated` leaves
    /// it). The error names the obstacle by its index in `obstacles`.
    pub fn validate_obstacles(&self) -> Result<(), ValidationError> {
        for (k, o) in self.obstacles.iter().enumerate() {
            let problem = match o.clone().validated() {
                Err(e) => e.to_string(),
                Ok(normalized) if normalized != *o => {
                    "polygon vertices must be counter-clockwise (Obstacle::validated orders them)"
                        .to_string()
                }
                Ok(_) => continue,
            };
            return Err(ValidationError::new(
                format!("obstacles[{k}]"),
                format!("obstacle {k} ({}): {problem}", o.kind()),
            ));
        }
        Ok(())
    }

    /// The first robot (by index) closer than r_so to an obstacle surface (or inside it), and
    /// the first such obstacle: the one robot-versus-obstacle check of a start layout.
    /// Obstacles must be valid ([`Scenario::validate_obstacles`]); robots that are not finite
    /// are skipped.
    pub fn robot_obstacle_overlap(&self) -> Option<ObstacleOverlap> {
        let r_so = self.params.obstacle_safety_distance;
        self.robots
            .iter()
            .enumerate()
            .filter(|(_, x)| x.is_finite())
            .find_map(|(robot, x)| {
                self.obstacles.iter().enumerate().find_map(|(obstacle, o)| {
                    let distance = o.nearest(*x).distance;
                    (distance < r_so).then_some(ObstacleOverlap {
                        robot,
                        obstacle,
                        distance,
                    })
                })
            })
    }

    /// Replace the start positions by a seeded jitter of them: each coordinate moves by a
    /// uniform draw in `[−amplitude, amplitude]`; while any pair is closer than `r_s + 0.02`,
    /// or a robot is closer than `r_so + 0.02` to an obstacle or outside the field, the
    /// offending robots (the later robot of a close pair) are drawn again. A layout valid at the
    /// first draw is kept as drawn; redrawing only offenders keeps large swarms tractable.
    /// Deterministic in `seed`. Fails (as a validation error on `robots.jitter`) at once when
    /// some robot's jitter square lies less than [`MIN_JITTER_INSIDE_SHARE`] inside the field,
    /// and after 10,000 rounds of redrawing otherwise.
    pub fn jittered(&self, amplitude: f64, seed: u64) -> Result<Scenario, ValidationError> {
        if !(amplitude.is_finite() && amplitude >= 0.0) {
            return Err(ValidationError::new(
                "robots.jitter",
                format!("must be a finite number >= 0, got {amplitude}"),
            ));
        }
        self.validate_obstacles()?;
        let mut out = self.clone();
        out.seed = seed;
        if amplitude == 0.0 {
            return Ok(out);
        }
        let p = &self.params;
        let min_pair = p.safety_distance + 0.02;
        let min_obs = p.obstacle_safety_distance + 0.02;
        self.check_jitter_reaches_field(amplitude)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6a69_7474_6572_0001);
        let draw = |rng: &mut ChaCha8Rng, base: Vec2| {
            base + Vec2::new(uniform(rng, amplitude), uniform(rng, amplitude))
        };
        for (x, base) in out.robots.iter_mut().zip(&self.robots) {
            *x = draw(&mut rng, *base);
        }
        let (lo, hi) = self.field;
        let placed_ok = |x: &Vec2| {
            x.x > lo.x
                && x.x < hi.x
                && x.y > lo.y
                && x.y < hi.y
                && self
                    .obstacles
                    .iter()
                    .all(|o| o.nearest(*x).distance >= min_obs)
        };
        let mut grid = crate::neighbors::NeighborGrid::new();
        let mut bad = vec![false; out.robots.len()];
        for _attempt in 0..10_000 {
            // A robot is redrawn when it is misplaced, or is the later robot of a close pair.
            grid.rebuild(&out.robots, min_pair);
            let mut any = false;
            for (i, x) in out.robots.iter().enumerate() {
                bad[i] = !placed_ok(x);
                any |= bad[i];
            }
            for (i, x) in out.robots.iter().enumerate() {
                grid.for_each_candidate(*x, |j| {
                    if j > i && out.robots[j].distance(*x) < min_pair {
                        bad[j] = true;
                        any = true;
                    }
                });
            }
            if !any {
                return Ok(out);
            }
            for (k, base) in self.robots.iter().enumerate() {
                if bad[k] {
                    out.robots[k] = draw(&mut rng, *base);
                }
            }
        }
        Err(ValidationError::new(
            "robots.jitter",
            format!(
                "no jittered layout with amplitude {amplitude} keeps robots {min_pair:.3} m apart, {min_obs:.3} m from obstacles and inside the field (10,000 draws)"
            ),
        ))
    }
}

/// The smallest share of a robot's jitter square that must lie inside the field: below it,
/// [`Scenario::jittered`] fails at once instead of after its 10,000 rounds of redrawing (a robot
/// whose square is 1 % inside the field lands in it about once in 100 draws; such a jitter is
/// far larger than the field and most likely a mistake).
pub const MIN_JITTER_INSIDE_SHARE: f64 = 0.01;

impl Scenario {
    /// Fail fast when some robot's jitter square `base ± amplitude` lies (almost) wholly outside
    /// the field: its redraws could land inside only by rare chance, and 10,000 rounds of them
    /// over a large swarm take seconds before the same error (a fuzz finding).
    fn check_jitter_reaches_field(&self, amplitude: f64) -> Result<(), ValidationError> {
        let (lo, hi) = self.field;
        let side = 2.0 * amplitude;
        let overlap =
            |c: f64, a: f64, b: f64| ((c + amplitude).min(b) - (c - amplitude).max(a)).max(0.0);
        for (k, x) in self.robots.iter().enumerate() {
            let share = (overlap(x.x, lo.x, hi.x) / side) * (overlap(x.y, lo.y, hi.y) / side);
            if share.is_nan() || share < MIN_JITTER_INSIDE_SHARE {
                return Err(ValidationError::new(
                    "robots.jitter",
                    format!(
                        "no jittered layout with amplitude {amplitude}: robot {k}'s jitter square (±{amplitude} m round its start) lies {:.3}% inside the field, less than {}%; use an amplitude well below the field's size",
                        100.0 * share,
                        100.0 * MIN_JITTER_INSIDE_SHARE
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// A robot that starts too close to an obstacle ([`Scenario::robot_obstacle_overlap`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleOverlap {
    /// The robot's index in `robots`.
    pub robot: usize,
    /// The obstacle's index in `obstacles`.
    pub obstacle: usize,
    /// Its centre-to-surface distance (m; negative inside), below r_so.
    pub distance: f64,
}

/// A uniform draw in `[−a, a]` from 53 random bits.
pub(crate) fn uniform(rng: &mut ChaCha8Rng, a: f64) -> f64 {
    let unit = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    a * (2.0 * unit - 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitter_is_seeded_bounded_and_safe() {
        let s = narrow_passage();
        let a = s.jittered(0.1, 7).unwrap();
        let b = s.jittered(0.1, 7).unwrap();
        let c = s.jittered(0.1, 8).unwrap();
        assert_eq!(a.robots, b.robots);
        assert_ne!(a.robots, c.robots);
        for (x, x0) in a.robots.iter().zip(&s.robots) {
            assert!((x.x - x0.x).abs() <= 0.1 && (x.y - x0.y).abs() <= 0.1);
        }
        a.validate().unwrap();
        // Offending robots are redrawn, so even a large jitter finds a layout...
        let wide = s.jittered(3.0, 1).unwrap();
        wide.validate().unwrap();
        // ...but not when a robot can hardly ever land in the field.
        let e = s.jittered(1000.0, 1).unwrap_err();
        assert_eq!(e.key, "robots.jitter");
    }

    #[test]
    fn validation_names_the_key() {
        let mut s = narrow_passage();
        s.robots[3] = s.robots[2] + Vec2::new(0.5, 0.0);
        let e = s.validate().unwrap_err();
        assert!(e.key.starts_with("robots.positions["), "{e}");
        let mut s = narrow_passage();
        s.leader = 20;
        assert_eq!(s.validate().unwrap_err().key, "leader.index");
        let mut s = narrow_passage();
        s.robots[5] = Vec2::new(8.0, 3.0);
        let e = s.validate().unwrap_err();
        assert!(e.reason.contains("inside obstacle 4"), "{e}");
    }
}
