//! Symmetries of the model, property-tested on random worlds.
//!
//! A world is one robot `i` at an absolute position, up to eight other robots (most within
//! r_v, some beyond), up to three obstacles (circle, segment, rectangle or convex polygon), an
//! optional leader among the others and the leader's heading. Observations are produced by the
//! real sensing code ([`SensorModel::observe`] on a [`Snapshot`] of absolute positions), so the
//! tests cover sensing and the forces together:
//!
//! * **translation** of every position and obstacle: f^F (Eq. 4), f^P (Eq. 9), f^O (Eq. 3), the
//!   CBF rows, the phase rate and the follower's decision are unchanged (1e-9 relative);
//! * **rotation** of every position, velocity, obstacle and the leader's heading by θ: the forces,
//!   the CBF normals `a` and the follower's decided input rotate by θ, the CBF offsets `b`, the
//!   barrier values and the phase rate are unchanged (1e-9 relative);
//! * **permutation** of the neighbour list: the forces agree to 1e-12 relative on the raw
//!   shuffled list and are bit-identical after [`Observation::canonicalize`], as is the whole
//!   decision;
//! * f^F is zero (≤ 1e-12) at `‖x_ij‖ = r_c` in any direction, repulsive inside, attractive
//!   outside; it is antisymmetric between two robots and sums to zero over a swarm.
//!
//! "Relative" is always relative to the size of the summed terms (computed here independently
//! from the equations), not to the possibly cancelling result, and the f^P tolerance carries the
//! conditioning `Σ|Δφ| / ‖F‖` of its normalization.
//!
//! Proptest runs a fixed number of cases from a fixed seed, without failure persistence files.
//!
//! This file holds the random worlds, the independent scales of the tolerances and the forces
//! computed from the equations; the tests are in `invariance/`: translation and rotation
//! (`symmetry.rs`), permutations of the neighbour list (`permutation.rs`) and f^F's own
//! properties (`spacing.rs`).

use phaseswarm_core::forces::{obstacle_force, phase_gradient_force, spacing_force};
use phaseswarm_core::obstacles::Obstacle;
use phaseswarm_core::record::Role;
use phaseswarm_core::sense::{NeighborObs, Observation, SensorModel, Snapshot};
use phaseswarm_core::{ModelParams, Numerics, OwnState, Vec2};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::f64::consts::PI;

mod common;

#[path = "invariance/permutation.rs"]
mod permutation;
#[path = "invariance/spacing.rs"]
mod spacing;
#[path = "invariance/symmetry.rs"]
mod symmetry;

const CASES: u32 = 256;

fn config(seed: u64) -> Config {
    Config {
        cases: CASES,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        max_global_rejects: 10 * CASES,
        ..Config::default()
    }
}

// ---------------------------------------------------------------------------------------------
// Worlds.
// ---------------------------------------------------------------------------------------------

/// An obstacle placed relative to robot `i`: `dist` from `i` along `angle`.
#[derive(Debug, Clone)]
enum ObsSpec {
    /// Surface `gap` from `i`.
    Circle { gap: f64, angle: f64, radius: f64 },
    /// Through the point at `dist` along `angle`, in direction `dir`, extending `l1`/`l2`.
    Segment {
        dist: f64,
        angle: f64,
        dir: f64,
        l1: f64,
        l2: f64,
    },
    /// Axis-aligned box centred at `dist` along `angle`.
    Box {
        dist: f64,
        angle: f64,
        half: (f64, f64),
    },
    /// Convex polygon: points on a circle of `radius` at the sorted angles `corners`.
    Polygon {
        dist: f64,
        angle: f64,
        radius: f64,
        corners: Vec<f64>,
    },
}

fn polar(r: f64, a: f64) -> Vec2 {
    Vec2::new(r * a.cos(), r * a.sin())
}

impl ObsSpec {
    /// The obstacle in the world frame, robot `i` at `xi`. Boxes are `Rect`s, or (when a rotation
    /// will be applied) the equivalent counter-clockwise polygons.
    fn build(&self, xi: Vec2, box_as_polygon: bool) -> Obstacle {
        match self {
            ObsSpec::Circle { gap, angle, radius } => Obstacle::Circle {
                center: xi + polar(gap + radius, *angle),
                radius: *radius,
            },
            ObsSpec::Segment {
                dist,
                angle,
                dir,
                l1,
                l2,
            } => {
                let foot = xi + polar(*dist, *angle);
                Obstacle::Segment {
                    a: foot + polar(*l1, *dir),
                    b: foot - polar(*l2, *dir),
                }
            }
            ObsSpec::Box { dist, angle, half } => {
                let c = xi + polar(*dist, *angle);
                let h = Vec2::new(half.0, half.1);
                if box_as_polygon {
                    Obstacle::Polygon {
                        vertices: vec![
                            c - h,
                            c + Vec2::new(h.x, -h.y),
                            c + h,
                            c + Vec2::new(-h.x, h.y),
                        ],
                    }
                } else {
                    Obstacle::Rect {
                        min: c - h,
                        max: c + h,
                    }
                }
            }
            ObsSpec::Polygon {
                dist,
                angle,
                radius,
                corners,
            } => {
                let c = xi + polar(*dist, *angle);
                Obstacle::Polygon {
                    vertices: corners.iter().map(|a| c + polar(*radius, *a)).collect(),
                }
            }
        }
    }
}

fn obs_spec() -> impl Strategy<Value = ObsSpec> {
    let a = 0.0..2.0 * PI;
    prop_oneof![
        (0.05..2.0f64, a.clone(), 0.1..1.0f64).prop_map(|(gap, angle, radius)| ObsSpec::Circle {
            gap,
            angle,
            radius
        }),
        (0.1..2.0f64, a.clone(), a.clone(), 0.1..2.0f64, 0.1..2.0f64).prop_map(
            |(dist, angle, dir, l1, l2)| ObsSpec::Segment {
                dist,
                angle,
                dir,
                l1,
                l2
            }
        ),
        (0.5..2.5f64, a.clone(), (0.1..1.0f64, 0.1..1.0f64))
            .prop_map(|(dist, angle, half)| ObsSpec::Box { dist, angle, half }),
        (
            0.6..2.5f64,
            a.clone(),
            0.2..1.0f64,
            prop::collection::vec(a, 3..7)
        )
            .prop_map(|(dist, angle, radius, mut corners)| {
                corners.sort_by(f64::total_cmp);
                ObsSpec::Polygon {
                    dist,
                    angle,
                    radius,
                    corners,
                }
            }),
    ]
}

#[derive(Debug, Clone)]
struct Other {
    /// Distance from `i`: mostly within r_v = 1.5, sometimes beyond.
    r: f64,
    angle: f64,
    velocity: Vec2,
    phase: f64,
}

#[derive(Debug, Clone)]
struct World {
    xi: Vec2,
    vi: Vec2,
    phase_i: f64,
    others: Vec<Other>,
    /// Index into `others` of the leader, if one of them is the leader.
    leader: Option<usize>,
    heading: f64,
    obstacles: Vec<ObsSpec>,
    /// Whether followers see the leader's phase shifted (Eq. 16).
    shift: bool,
}

fn vec2(lo: f64, hi: f64) -> impl Strategy<Value = Vec2> {
    (lo..hi, lo..hi).prop_map(|(x, y)| Vec2::new(x, y))
}

fn other() -> impl Strategy<Value = Other> {
    let r = prop_oneof![4 => 0.3..1.4f64, 1 => 1.6..3.0f64];
    (r, 0.0..2.0 * PI, vec2(-1.0, 1.0), -3.0..3.0f64).prop_map(|(r, angle, velocity, phase)| {
        Other {
            r,
            angle,
            velocity,
            phase,
        }
    })
}

fn world() -> impl Strategy<Value = World> {
    (
        vec2(-10.0, 10.0),
        vec2(-1.0, 1.0),
        -3.0..3.0f64,
        prop::collection::vec(other(), 1..9),
        prop::option::weighted(0.8, 0usize..8),
        0.0..2.0 * PI,
        prop::collection::vec(obs_spec(), 0..4),
        any::<bool>(),
    )
        .prop_map(
            |(xi, vi, phase_i, others, leader, heading, obstacles, shift)| {
                let leader = leader.map(|l| l % others.len());
                World {
                    xi,
                    vi,
                    phase_i,
                    others,
                    leader,
                    heading,
                    obstacles,
                    shift,
                }
            },
        )
}

/// A world as absolute data: robot `i` is index 0.
#[derive(Debug, Clone)]
struct Abs {
    positions: Vec<Vec2>,
    velocities: Vec<Vec2>,
    phases: Vec<f64>,
    leader: usize,
    heading: Vec2,
    obstacles: Vec<Obstacle>,
}

impl World {
    fn abs(&self, box_as_polygon: bool) -> Abs {
        let mut positions = vec![self.xi];
        let mut velocities = vec![self.vi];
        let mut phases = vec![self.phase_i];
        for o in &self.others {
            positions.push(self.xi + polar(o.r, o.angle));
            velocities.push(o.velocity);
            phases.push(o.phase);
        }
        Abs {
            positions,
            velocities,
            phases,
            leader: self.leader.map_or(usize::MAX, |l| l + 1),
            heading: polar(1.0, self.heading),
            obstacles: self
                .obstacles
                .iter()
                .map(|o| o.build(self.xi, box_as_polygon))
                .collect(),
        }
    }
}

fn map_obstacle(o: &Obstacle, f: impl Fn(Vec2) -> Vec2) -> Obstacle {
    match o {
        Obstacle::Rect { min, max } => Obstacle::Rect {
            min: f(*min),
            max: f(*max),
        },
        Obstacle::Polygon { vertices } => Obstacle::Polygon {
            vertices: vertices.iter().map(|v| f(*v)).collect(),
        },
        Obstacle::Circle { center, radius } => Obstacle::Circle {
            center: f(*center),
            radius: *radius,
        },
        Obstacle::Segment { a, b } => Obstacle::Segment { a: f(*a), b: f(*b) },
    }
}

impl Abs {
    fn translated(&self, t: Vec2) -> Abs {
        Abs {
            positions: self.positions.iter().map(|x| *x + t).collect(),
            obstacles: self
                .obstacles
                .iter()
                .map(|o| map_obstacle(o, |v| v + t))
                .collect(),
            ..self.clone()
        }
    }
    /// Rotation about the world origin. Rectangles cannot be rotated: build with
    /// `box_as_polygon`.
    fn rotated(&self, theta: f64) -> Abs {
        assert!(
            self.obstacles
                .iter()
                .all(|o| !matches!(o, Obstacle::Rect { .. }))
        );
        Abs {
            positions: self.positions.iter().map(|x| x.rotated(theta)).collect(),
            velocities: self.velocities.iter().map(|v| v.rotated(theta)).collect(),
            heading: self.heading.rotated(theta),
            obstacles: self
                .obstacles
                .iter()
                .map(|o| map_obstacle(o, |v| v.rotated(theta)))
                .collect(),
            ..self.clone()
        }
    }
    fn observe(&self, shift: bool, p: &ModelParams) -> Observation {
        let snap = Snapshot {
            positions: &self.positions,
            velocities: &self.velocities,
            phases: &self.phases,
            leader: self.leader,
            leader_heading: self.heading,
            obstacles: &self.obstacles,
        };
        let sensor = SensorModel {
            visible_range: p.visible_range,
            phase_shift: shift.then_some(p.phase_shift),
            numerics: Numerics::Exact,
        };
        let mut obs = Observation::default();
        sensor.observe(&snap, 0, &mut obs);
        obs
    }
    /// Whether the world is well posed for a symmetry test: robot `i` clearly outside every
    /// obstacle, no obstacle surface near the r_v boundary, and no near-tie for the nearest
    /// obstacle (which picks f^O's direction).
    fn well_posed(&self, p: &ModelParams) -> bool {
        let xi = self.positions[0];
        let mut d: Vec<f64> = self
            .obstacles
            .iter()
            .map(|o| o.nearest(xi).distance)
            .collect();
        if d.iter()
            .any(|&d| d < 0.02 || (d - p.visible_range).abs() < 1e-6)
        {
            return false;
        }
        d.sort_by(f64::total_cmp);
        !(d.len() >= 2 && d[0] < p.avoid_distance && d[1] - d[0] < 1e-6)
    }
}

// ---------------------------------------------------------------------------------------------
// Independent scales for the tolerances.
// ---------------------------------------------------------------------------------------------

/// `k_F Σ_j |(1/r³ − 1/r²) e^{−r}| r`, `r = ‖x_ij‖/r_c`: the size of Eq. (4)'s terms.
fn spacing_scale(nbs: &[NeighborObs], p: &ModelParams) -> f64 {
    nbs.iter()
        .map(|n| {
            let r = n.rel_position.norm() / p.standard_distance;
            p.k_f * ((1.0 / r.powi(3) - 1.0 / r.powi(2)) * (-r).exp()).abs() * r
        })
        .sum()
}

/// `(‖F‖, Σ|Δφ|)` for Eq. (9), computed here from the equation.
fn phase_terms(phase_i: f64, nbs: &[NeighborObs]) -> (f64, f64) {
    let mut f = Vec2::ZERO;
    let mut s = 0.0;
    for n in nbs {
        let r = n.rel_position.norm();
        f += n.rel_position * ((n.phase - phase_i) / r);
        s += (n.phase - phase_i).abs();
    }
    (f.norm(), s)
}

/// Tolerance on f^P for a relative precision `eps` of the inputs: `k_P eps (1 + Σ|Δφ|/‖F‖)`,
/// or `None` when F nearly cancels (then its direction is not defined to any precision).
fn phase_tol(phase_i: f64, nbs: &[NeighborObs], p: &ModelParams, eps: f64) -> Option<f64> {
    let (f, s) = phase_terms(phase_i, nbs);
    (f > 1e-6 * s.max(1e-300)).then(|| p.k_p * eps * (1.0 + s / f))
}

struct Forces {
    f: Vec2,
    p: Vec2,
    o: Vec2,
}

fn forces(obs: &Observation, phase_i: f64, p: &ModelParams) -> Forces {
    Forces {
        f: spacing_force(&obs.neighbors, p),
        p: phase_gradient_force(phase_i, &obs.neighbors, p),
        o: obstacle_force(&obs.obstacles, p),
    }
}

fn close(a: Vec2, b: Vec2, tol: f64) -> bool {
    (a - b).norm() <= tol
}

fn own(a: &Abs) -> OwnState {
    OwnState::new(a.positions[0], a.velocities[0], a.phases[0], Role::Follower)
}

/// Eq. (3), (4), (9) and (16) evaluated here, straight from the paper, on the absolute world
/// (robot `i` is index 0): an oracle independent of the sensing and force code (only the
/// obstacle distance queries are shared).
fn oracle_forces(a: &Abs, shift: bool, p: &ModelParams) -> Forces {
    let (xi, phase_i) = (a.positions[0], a.phases[0]);
    let (mut f_f, mut big_f) = (Vec2::ZERO, Vec2::ZERO);
    for j in 1..a.positions.len() {
        let x_ij = a.positions[j] - xi;
        let dist = (x_ij.x * x_ij.x + x_ij.y * x_ij.y).sqrt();
        if dist > p.visible_range {
            continue;
        }
        let d = x_ij / p.standard_distance;
        let r = dist / p.standard_distance;
        f_f -= d * (p.k_f * (1.0 / r.powi(3) - 1.0 / r.powi(2)) * (-r).exp());
        let mut phase_j = a.phases[j];
        if shift && j == a.leader {
            // θ_li: angle between the leader's heading and x_i − x_l.
            let w = xi - a.positions[j];
            let cos = (a.heading.x * w.x + a.heading.y * w.y) / (a.heading.norm() * dist);
            phase_j += p.phase_shift * cos.clamp(-1.0, 1.0).acos();
        }
        big_f += x_ij * ((phase_j - phase_i) / dist);
    }
    let f_p = if big_f.norm() > 1e-12 {
        big_f * (p.k_p / big_f.norm())
    } else {
        Vec2::ZERO
    };
    let nearest = a
        .obstacles
        .iter()
        .map(|o| o.nearest(xi))
        .filter(|s| s.distance <= p.visible_range)
        .min_by(|s, t| s.distance.total_cmp(&t.distance));
    let f_o = match nearest {
        Some(s) if s.distance < p.avoid_distance => {
            let d = s.distance.max(0.0);
            // −k_O (d_o² − d²)/d_o² · x_io/‖x_io‖, with x_io = nearest point − x_i.
            let x_io = s.point - xi;
            x_io * (-p.k_o * (p.avoid_distance.powi(2) - d * d)
                / p.avoid_distance.powi(2)
                / x_io.norm())
        }
        _ => Vec2::ZERO,
    };
    Forces {
        f: f_f,
        p: f_p,
        o: f_o,
    }
}
