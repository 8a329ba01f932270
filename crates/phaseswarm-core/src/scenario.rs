//! A fully resolved scenario: everything a run needs, already validated and explicit.
//!
//! Scenario *files* (TOML) are the business of the `phaseswarm-scenario` crate; this module holds
//! the in-memory form, its validation (errors name the key path, e.g. `robots.positions[3]`), the
//! seeded jitter of start positions and the lattice generators.

pub use crate::config::{Integrator, Method, ObstacleCbf};
use crate::geometry::Vec2;
use crate::obstacles::Obstacle;
use crate::params::ModelParams;
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// The longest run accepted, in control periods.
pub const MAX_STEPS: u64 = 1_000_000_000;
/// The largest swarm accepted.
pub const MAX_ROBOTS: usize = 100_000_000;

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
    /// Simulated time (s).
    pub duration: f64,
    /// Seed of every random choice in the run (jitter, perturbations).
    pub seed: u64,
    /// Outputs are recorded every this many control steps.
    pub output_every: usize,
}

/// A scenario value that breaks a rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct ValidationError {
    /// Key path in the scenario file's terms, e.g. `robots.positions[3]`.
    pub key: String,
    /// What is wrong, and what is expected.
    pub reason: String,
}

impl ValidationError {
    /// An error at `key`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        ValidationError {
            key: key.into(),
            reason: reason.into(),
        }
    }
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

    /// Check every rule a run relies on. Key paths follow the scenario file format.
    pub fn validate(&self) -> Result<(), ValidationError> {
        self.params.validate().map_err(|e| {
            let key = match &e {
                crate::params::ParamError::OutOfRange { name, .. } => format!("params.{name}"),
                crate::params::ParamError::Inconsistent { name, .. } => format!("params.{name}"),
                _ => "params".to_string(),
            };
            ValidationError::new(key, e.to_string())
        })?;
        let p = &self.params;
        let (lo, hi) = self.field;
        if !(lo.is_finite() && hi.is_finite() && lo.x < hi.x && lo.y < hi.y) {
            return Err(ValidationError::new(
                "field",
                "needs min < max in both coordinates",
            ));
        }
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
        self.validate_obstacles()?;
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
    /// Deterministic in `seed`. Fails (as a validation error on `robots.jitter`) after 10,000
    /// rounds of redrawing.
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
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6a69_7474_6572_0001);
        for (x, base) in out.robots.iter_mut().zip(&self.robots) {
            *x = *base + Vec2::new(uniform(&mut rng, amplitude), uniform(&mut rng, amplitude));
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
                    out.robots[k] = *base
                        + Vec2::new(uniform(&mut rng, amplitude), uniform(&mut rng, amplitude));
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

/// Lattice shapes for generated swarms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LatticeKind {
    /// Square grid.
    Square,
    /// Hexagonal (triangular) packing: rows `spacing·√3/2` apart, every other row shifted by
    /// half a spacing.
    Hexagonal,
}

/// `count` points of a lattice with `columns` points per row, rows stacked in +y, the first
/// point at `origin`.
pub fn lattice(
    kind: LatticeKind,
    origin: Vec2,
    count: usize,
    columns: usize,
    spacing: f64,
) -> Vec<Vec2> {
    let columns = columns.max(1);
    (0..count)
        .map(|k| {
            let (row, col) = (k / columns, k % columns);
            match kind {
                LatticeKind::Square => origin + Vec2::new(col as f64, row as f64) * spacing,
                LatticeKind::Hexagonal => {
                    let shift = if row % 2 == 1 { 0.5 } else { 0.0 };
                    origin
                        + Vec2::new(
                            (col as f64 + shift) * spacing,
                            row as f64 * spacing * 3f64.sqrt() / 2.0,
                        )
                }
            }
        })
        .collect()
}

/// The paper's Fig. 5 scene in our reading (Section 3 of the foundation issue): field
/// `[0,16]²` closed by boundary walls (segments), one wall `x ∈ [7.5, 8.5]` with a 2.5 m gap at
/// `y ∈ [6.75, 9.25]`, 20 robots in a hexagonal block with the leader (index 0) at (5, 8), path
/// (5,8) → (6.5,8) → (9.5,8) → (12,8) at 0.10 m/s, target (12, 8) with radius 2 m, 200 s,
/// method `cbf-cos`. The shipped `scenarios/narrow-passage.toml` describes the same scene.
pub fn narrow_passage() -> Scenario {
    narrow_passage_with_gap(2.5)
}

/// [`narrow_passage`] with another gap width (m), centred on y = 8.
pub fn narrow_passage_with_gap(gap: f64) -> Scenario {
    let v = Vec2::new;
    let (lo, hi) = (v(0.0, 0.0), v(16.0, 16.0));
    let (g0, g1) = (8.0 - gap / 2.0, 8.0 + gap / 2.0);
    let obstacles = vec![
        Obstacle::Segment {
            a: v(0.0, 0.0),
            b: v(16.0, 0.0),
        },
        Obstacle::Segment {
            a: v(16.0, 0.0),
            b: v(16.0, 16.0),
        },
        Obstacle::Segment {
            a: v(16.0, 16.0),
            b: v(0.0, 16.0),
        },
        Obstacle::Segment {
            a: v(0.0, 16.0),
            b: v(0.0, 0.0),
        },
        Obstacle::Rect {
            min: v(7.5, 0.0),
            max: v(8.5, g0),
        },
        Obstacle::Rect {
            min: v(7.5, g1),
            max: v(8.5, 16.0),
        },
    ];
    let robots = NARROW_PASSAGE_ROBOTS
        .iter()
        .map(|&[x, y]| v(x, y))
        .collect();
    Scenario {
        name: "narrow-passage".into(),
        params: ModelParams::default(),
        method: Method::CbfCos,
        integrator: Integrator::Zoh,
        obstacle_cbf: ObstacleCbf::Surface,
        field: (lo, hi),
        obstacles,
        robots,
        leader: 0,
        waypoints: vec![v(5.0, 8.0), v(6.5, 8.0), v(9.5, 8.0), v(12.0, 8.0)],
        cruise_speed: 0.10,
        target: v(12.0, 8.0),
        target_radius: 2.0,
        duration: 200.0,
        seed: 0,
        output_every: 10,
    }
}

/// A narrow passage scaled to `n` robots, for large-swarm runs and benchmarks.
///
/// `n` robots on a square lattice at spacing r_c (so a robot sees about 8 neighbours within
/// r_v = 1.5 m), `columns = ⌈√n⌉` wide; the leader (index 0) is the middle robot of the front
/// column; a wall 1 m thick stands 2 m ahead of the front with a gap of `2.5·√(n/20)` m (the
/// paper's 2.5 m at n = 20) centred on the leader; the path runs straight through the gap to a
/// target as far beyond the wall as the swarm is deep; target radius `2·√(n/20)` m (at least
/// 2 m); the field is closed by boundary walls. Default duration 200 s.
pub fn scaled_passage(n: usize) -> Scenario {
    let n = n.max(1);
    let v = Vec2::new;
    let p = ModelParams::default();
    let spacing = p.standard_distance;
    let side = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(side);
    let depth = (side - 1) as f64 * spacing;
    let height = (rows - 1) as f64 * spacing;
    // Lattice: columns along x (depth), rows along y; robot k at column k / rows, row k % rows,
    // so the last column (the front) holds the last robots.
    let origin = v(2.0, 2.0);
    let mut robots: Vec<Vec2> = (0..n)
        .map(|k| origin + v((k / rows) as f64 * spacing, (k % rows) as f64 * spacing))
        .collect();
    let front_x = robots.iter().map(|r| r.x).fold(f64::NEG_INFINITY, f64::max);
    let mid_y = origin.y + height / 2.0;
    // The leader: the front robot nearest the middle row, moved to index 0.
    let leader = (0..n)
        .filter(|&k| robots[k].x == front_x)
        .min_by(|&a, &b| {
            (robots[a].y - mid_y)
                .abs()
                .total_cmp(&(robots[b].y - mid_y).abs())
                .then(a.cmp(&b))
        })
        .expect("at least one robot");
    robots.swap(0, leader);
    let x_l = robots[0];
    let scale = (n as f64 / 20.0).sqrt().max(1.0);
    let gap = 2.5 * scale;
    let wall_x = front_x + 2.0;
    let target = v(wall_x + 1.0 + depth.max(4.0), x_l.y);
    let field_lo = v(0.0, 0.0);
    let field_hi = v(target.x + 2.0 * scale + 2.0, origin.y + height + 2.0);
    let (g0, g1) = (x_l.y - gap / 2.0, x_l.y + gap / 2.0);
    let mut obstacles = vec![
        Obstacle::Segment {
            a: v(field_lo.x, field_lo.y),
            b: v(field_hi.x, field_lo.y),
        },
        Obstacle::Segment {
            a: v(field_hi.x, field_lo.y),
            b: v(field_hi.x, field_hi.y),
        },
        Obstacle::Segment {
            a: v(field_hi.x, field_hi.y),
            b: v(field_lo.x, field_hi.y),
        },
        Obstacle::Segment {
            a: v(field_lo.x, field_hi.y),
            b: v(field_lo.x, field_lo.y),
        },
    ];
    if g0 > field_lo.y {
        obstacles.push(Obstacle::Rect {
            min: v(wall_x, field_lo.y),
            max: v(wall_x + 1.0, g0),
        });
    }
    if g1 < field_hi.y {
        obstacles.push(Obstacle::Rect {
            min: v(wall_x, g1),
            max: v(wall_x + 1.0, field_hi.y),
        });
    }
    Scenario {
        name: format!("scaled-passage-{n}"),
        params: p,
        method: Method::CbfCos,
        integrator: Integrator::Zoh,
        obstacle_cbf: ObstacleCbf::Surface,
        field: (field_lo, field_hi),
        obstacles,
        robots,
        leader: 0,
        waypoints: vec![x_l, v(wall_x + 0.5, x_l.y), target],
        cruise_speed: 0.10,
        target,
        target_radius: 2.0 * scale,
        duration: 200.0,
        seed: 0,
        output_every: 10,
    }
}

/// Start positions of the narrow passage, leader first.
pub const NARROW_PASSAGE_ROBOTS: [[f64; 2]; 20] = [
    [5.0, 8.0],
    [4.0, 8.0],
    [4.0, 7.0],
    [3.133975, 7.5],
    [3.133975, 8.5],
    [4.0, 9.0],
    [3.133975, 6.5],
    [2.267949, 8.0],
    [3.133975, 9.5],
    [4.0, 6.0],
    [2.267949, 7.0],
    [2.267949, 9.0],
    [4.0, 10.0],
    [2.267949, 6.0],
    [1.401924, 7.5],
    [1.401924, 8.5],
    [2.267949, 10.0],
    [1.401924, 6.5],
    [1.401924, 9.5],
    [0.535898, 8.0],
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn narrow_passage_is_valid() {
        let s = narrow_passage();
        s.validate().unwrap();
        assert_eq!(s.steps(), 10_000);
        assert_eq!(s.robots.len(), 20);
    }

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

    #[test]
    fn scaled_passage_is_valid_at_every_size() {
        for n in [1, 2, 20, 37, 1000, 10_000] {
            let s = scaled_passage(n);
            s.validate().unwrap_or_else(|e| panic!("n = {n}: {e}"));
            assert_eq!(s.robots.len(), n);
            let x_l = s.robots[0];
            assert!(
                s.robots.iter().all(|r| r.x <= x_l.x),
                "n = {n}: the leader is at the front"
            );
        }
    }

    #[test]
    fn lattices() {
        let sq = lattice(LatticeKind::Square, Vec2::ZERO, 5, 2, 1.0);
        assert_eq!(sq[4], Vec2::new(0.0, 2.0));
        let hx = lattice(LatticeKind::Hexagonal, Vec2::ZERO, 4, 2, 1.0);
        assert!((hx[2].x - 0.5).abs() < 1e-15 && (hx[2].y - 3f64.sqrt() / 2.0).abs() < 1e-15);
        assert!((hx[0].distance(hx[2]) - 1.0).abs() < 1e-12);
    }
}
