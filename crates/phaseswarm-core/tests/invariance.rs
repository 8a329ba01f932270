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

use phaseswarm_core::cbf::{
    obstacle_barrier, obstacle_half_plane, robot_barrier, robot_half_plane,
};
use phaseswarm_core::forces::{obstacle_force, phase_gradient_force, spacing_force};
use phaseswarm_core::obstacles::Obstacle;
use phaseswarm_core::oscillator;
use phaseswarm_core::record::Role;
use phaseswarm_core::sense::{NeighborObs, Observation, SensorModel, Snapshot};
use phaseswarm_core::{Method, ModelParams, Numerics, ObstacleCbf, OwnState, Vec2};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use std::cell::Cell;
use std::f64::consts::PI;

mod common;
use common::follower_controller;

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

/// Compare the symmetric pair of worlds `a` (original) and `b` (transformed), where `map`
/// transforms a vector of `a`'s frame into `b`'s frame. `rel` is the relative precision.
fn check_symmetry(
    a: &Abs,
    b: &Abs,
    shift: bool,
    map: impl Fn(Vec2) -> Vec2,
    rel: f64,
) -> Result<Seen, TestCaseError> {
    let mut seen = Seen::default();
    let p = ModelParams::default();
    let (oa, ob) = (a.observe(shift, &p), b.observe(shift, &p));
    prop_assert_eq!(
        oa.neighbors.len(),
        ob.neighbors.len(),
        "the neighbour set changed"
    );
    prop_assert_eq!(
        oa.obstacles.len(),
        ob.obstacles.len(),
        "the observed obstacle set changed"
    );
    prop_assert!(
        !oa.neighbors.is_empty()
            || a.positions.len() == 1
            || a.positions[1..]
                .iter()
                .all(|x| x.distance(a.positions[0]) > p.visible_range)
    );
    let (fa, fb) = (forces(&oa, a.phases[0], &p), forces(&ob, b.phases[0], &p));
    let phase_i = a.phases[0];
    seen.neighbors = oa.neighbors.len();
    seen.obstacles = oa.obstacles.len();
    seen.f_o = fa.o != Vec2::ZERO;
    seen.shifted = shift && oa.neighbors.iter().any(|n| n.role == Role::Leader);

    // The forces are the paper's (oracle), to a relative 1e-9 of the terms' size (acos in the
    // oracle's θ is less accurate than atan2 near 0 and π: 1e-7 there for f^P).
    let oracle = oracle_forces(a, shift, &p);
    let tol_f = rel * spacing_scale(&oa.neighbors, &p).max(1e-300);
    prop_assert!(
        close(fa.f, oracle.f, tol_f),
        "f^F = {:?}, Eq. (4) gives {:?}",
        fa.f,
        oracle.f
    );
    if let Some(tol_p) = phase_tol(phase_i, &oa.neighbors, &p, 1e-7) {
        prop_assert!(
            close(fa.p, oracle.p, tol_p),
            "f^P = {:?}, Eq. (9) gives {:?}",
            fa.p,
            oracle.p
        );
    }
    prop_assert!(
        close(fa.o, oracle.o, 1e-9 * p.k_o),
        "f^O = {:?}, Eq. (3) gives {:?}",
        fa.o,
        oracle.o
    );

    // f^F.
    prop_assert!(
        close(map(fa.f), fb.f, tol_f),
        "f^F: {:?} maps to {:?}, got {:?} (tol {:e})",
        fa.f,
        map(fa.f),
        fb.f,
        tol_f
    );
    // f^P.
    if let Some(tol_p) = phase_tol(phase_i, &oa.neighbors, &p, rel) {
        prop_assert!(
            close(map(fa.p), fb.p, tol_p),
            "f^P: {:?} maps to {:?}, got {:?} (tol {:e})",
            fa.p,
            map(fa.p),
            fb.p,
            tol_p
        );
        prop_assert!(
            (fa.p.norm() - p.k_p).abs() <= 1e-12 * p.k_p,
            "|f^P| = {} != k_P",
            fa.p.norm()
        );
    }
    // f^O.
    prop_assert!(
        close(map(fa.o), fb.o, rel * p.k_o),
        "f^O: {:?} maps to {:?}, got {:?}",
        fa.o,
        map(fa.o),
        fb.o
    );

    // CBF rows and barriers, per neighbour (both lists are in canonical order, which a rotation
    // may change: match neighbours by their mapped relative position).
    for na in &oa.neighbors {
        let want = map(na.rel_position);
        let nb = ob
            .neighbors
            .iter()
            .min_by(|x, y| {
                (x.rel_position - want)
                    .norm()
                    .total_cmp(&(y.rel_position - want).norm())
            })
            .expect("non-empty");
        prop_assert!(close(nb.rel_position, want, rel * (1.0 + want.norm())));
        prop_assert!(close(
            nb.rel_velocity,
            map(na.rel_velocity),
            rel * (1.0 + na.rel_velocity.norm())
        ));
        prop_assert!(
            (nb.phase - na.phase).abs() <= rel * (1.0 + na.phase.abs()),
            "observed phase {} vs {}",
            na.phase,
            nb.phase
        );
        let (ra, rb) = (robot_half_plane(na, &p), robot_half_plane(nb, &p));
        let scale = 1.0
            + ra.b.abs()
            + na.rel_velocity.norm() * (1.0 + na.rel_velocity.norm())
            + na.rel_position.norm();
        prop_assert!(
            close(map(ra.a), rb.a, rel * ra.a.norm()),
            "robot row a: {:?} vs {:?}",
            map(ra.a),
            rb.a
        );
        prop_assert!(
            (ra.b - rb.b).abs() <= rel * scale,
            "robot row b: {} vs {}",
            ra.b,
            rb.b
        );
        let (ha, hb) = (
            robot_barrier(na.rel_position, na.rel_velocity, &p),
            robot_barrier(nb.rel_position, nb.rel_velocity, &p),
        );
        prop_assert!((ha - hb).abs() <= rel * scale, "h: {} vs {}", ha, hb);
    }
    let (va, vb) = (a.velocities[0], b.velocities[0]);
    for (sa, sb) in oa.obstacles.iter().zip(&ob.obstacles) {
        prop_assert!((sa.distance - sb.distance).abs() <= rel * (1.0 + sa.distance.abs()));
        prop_assert!(
            close(map(sa.normal), sb.normal, rel * 10.0),
            "normal {:?} vs {:?}",
            map(sa.normal),
            sb.normal
        );
        prop_assert!(close(
            map(sa.rel_point),
            sb.rel_point,
            rel * (1.0 + sa.rel_point.norm())
        ));
        for mode in [ObstacleCbf::Surface, ObstacleCbf::FixedPoint] {
            let (ra, rb) = (
                obstacle_half_plane(sa, va, &p, mode),
                obstacle_half_plane(sb, vb, &p, mode),
            );
            let scale = 1.0 + ra.b.abs() + va.norm_sq() / sa.distance;
            prop_assert!(
                close(map(ra.a), rb.a, rel * ra.a.norm()),
                "obstacle row a: {:?} vs {:?}",
                map(ra.a),
                rb.a
            );
            prop_assert!(
                (ra.b - rb.b).abs() <= 10.0 * rel * scale,
                "obstacle row b ({:?}): {} vs {}",
                mode,
                ra.b,
                rb.b
            );
        }
        let (ha, hb) = (obstacle_barrier(sa, va, &p), obstacle_barrier(sb, vb, &p));
        prop_assert!((ha - hb).abs() <= rel * (1.0 + ha.abs()));
    }

    // Eq. (8): the phase rate.
    let omega = oscillator::natural_frequency(Role::Follower, &p);
    let (pa, pb) = (
        oscillator::phase_rate(phase_i, omega, p.kappa, &oa.neighbors),
        oscillator::phase_rate(phase_i, omega, p.kappa, &ob.neighbors),
    );
    prop_assert!(
        (pa - pb).abs() <= rel * (1.0 + p.kappa * 10.0),
        "phase rate {} vs {}",
        pa,
        pb
    );

    // The follower's whole decision (forces, CBF rows, QP): its input maps with the frame.
    for method in [Method::Forces, Method::Cbf, Method::CbfCos] {
        let ctrl = follower_controller(p, method, ObstacleCbf::Surface);
        let (mut rows_a, mut rows_b) = (Vec::new(), Vec::new());
        let da = ctrl.decide(&own(a), &oa, &mut rows_a);
        let db = ctrl.decide(&own(b), &ob, &mut rows_b);
        let tol_nominal =
            tol_f + phase_tol(phase_i, &oa.neighbors, &p, rel).unwrap_or(2.0 * p.k_p) + rel * p.k_o;
        prop_assert!(
            close(map(da.nominal), db.nominal, tol_nominal),
            "{}: nominal {:?} maps to {:?}, got {:?}",
            method,
            da.nominal,
            map(da.nominal),
            db.nominal
        );
        // The projection onto the CBF half-planes is 1-Lipschitz in û; allow 1e3× for the
        // conditioning of nearly parallel active rows.
        prop_assert!(
            close(
                map(da.input),
                db.input,
                1e3 * (tol_nominal + rel * (1.0 + da.input.norm()))
            ),
            "{}: input {:?} maps to {:?}, got {:?}",
            method,
            da.input,
            map(da.input),
            db.input
        );
        prop_assert_eq!(da.qp, db.qp);
        if method == Method::Cbf {
            seen.binding = da.input != da.nominal;
            seen.relaxed = da.qp == phaseswarm_core::QpTag::Relaxed;
        }
    }
    Ok(seen)
}

/// What a symmetry case exercised, to keep the tests from passing vacuously.
#[derive(Debug, Default, Clone, Copy)]
struct Seen {
    neighbors: usize,
    obstacles: usize,
    f_o: bool,
    shifted: bool,
    binding: bool,
    relaxed: bool,
}

#[derive(Debug, Default)]
struct Coverage {
    cases: Cell<usize>,
    with_neighbors: Cell<usize>,
    with_obstacles: Cell<usize>,
    f_o: Cell<usize>,
    shifted: Cell<usize>,
    binding: Cell<usize>,
    relaxed: Cell<usize>,
}

impl Coverage {
    fn add(&self, s: Seen) {
        let inc = |c: &Cell<usize>, b: bool| c.set(c.get() + usize::from(b));
        inc(&self.cases, true);
        inc(&self.with_neighbors, s.neighbors > 0);
        inc(&self.with_obstacles, s.obstacles > 0);
        inc(&self.f_o, s.f_o);
        inc(&self.shifted, s.shifted);
        inc(&self.binding, s.binding);
        inc(&self.relaxed, s.relaxed);
    }
    /// Every feature must appear in a fair share of the cases.
    fn assert_exercised(&self, name: &str) {
        eprintln!("{name}: {self:?}");
        let n = self.cases.get();
        assert!(n >= CASES as usize, "{name}: only {n} cases ran");
        for (what, c, frac) in [
            ("neighbours", &self.with_neighbors, 0.8),
            ("observed obstacles", &self.with_obstacles, 0.3),
            ("non-zero f^O", &self.f_o, 0.1),
            ("Eq. 16 shift", &self.shifted, 0.1),
            ("binding CBF", &self.binding, 0.2),
        ] {
            assert!(
                c.get() as f64 >= frac * n as f64,
                "{name}: {what} in only {} of {n} cases",
                c.get()
            );
        }
    }
}

fn run_cases<S: Strategy>(
    name: &str,
    seed: u64,
    strategy: S,
    test: impl Fn(S::Value) -> Result<Seen, TestCaseError>,
) where
    S::Value: std::fmt::Debug,
{
    let cov = Coverage::default();
    let mut runner = TestRunner::new(config(seed));
    let result = runner.run(&strategy, |v| {
        cov.add(test(v)?);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
    cov.assert_exercised(name);
}

/// Translating every position and obstacle changes nothing a robot computes.
#[test]
fn translation_invariance() {
    let p = ModelParams::default();
    run_cases(
        "translation",
        0x1a7e_0001,
        (world(), vec2(-50.0, 50.0), any::<bool>()),
        |(w, t, rects)| {
            let a = w.abs(!rects);
            let b = a.translated(t);
            prop_assume!(a.well_posed(&p) && b.well_posed(&p));
            check_symmetry(&a, &b, w.shift, |v| v, 1e-9)
        },
    );
}

/// Rotating the whole world (positions, velocities, obstacles, the leader's heading) about the
/// origin rotates forces, CBF normals and inputs, and leaves scalars unchanged.
#[test]
fn rotation_equivariance() {
    let p = ModelParams::default();
    run_cases("rotation", 0x1a7e_0002, (world(), -PI..PI), |(w, theta)| {
        let a = w.abs(true);
        let b = a.rotated(theta);
        prop_assume!(a.well_posed(&p) && b.well_posed(&p));
        check_symmetry(&a, &b, w.shift, |v| v.rotated(theta), 1e-9)
    });
}

/// Rotations by multiples of 90° also apply to axis-aligned rectangles.
#[test]
fn quarter_turn_equivariance_with_rectangles() {
    let p = ModelParams::default();
    run_cases(
        "quarter turn",
        0x1a7e_0003,
        (world(), 0u8..4),
        |(w, quarter)| {
            let a = w.abs(false);
            let theta = f64::from(quarter) * PI / 2.0;
            // An exact quarter turn maps a rectangle to a rectangle (min/max recomputed).
            let turn = |v: Vec2| match quarter {
                0 => v,
                1 => Vec2::new(-v.y, v.x),
                2 => Vec2::new(-v.x, -v.y),
                _ => Vec2::new(v.y, -v.x),
            };
            let b = Abs {
                positions: a.positions.iter().map(|x| turn(*x)).collect(),
                velocities: a.velocities.iter().map(|v| turn(*v)).collect(),
                heading: turn(a.heading),
                obstacles: a
                    .obstacles
                    .iter()
                    .map(|o| match o {
                        Obstacle::Rect { min, max } => {
                            let (p1, p2) = (turn(*min), turn(*max));
                            Obstacle::Rect {
                                min: Vec2::new(p1.x.min(p2.x), p1.y.min(p2.y)),
                                max: Vec2::new(p1.x.max(p2.x), p1.y.max(p2.y)),
                            }
                        }
                        other => map_obstacle(other, turn),
                    })
                    .collect(),
                ..a.clone()
            };
            prop_assume!(a.well_posed(&p) && b.well_posed(&p));
            check_symmetry(&a, &b, w.shift, |v| v.rotated(theta), 1e-9)
        },
    );
}

// ---------------------------------------------------------------------------------------------
// Permutations of the neighbour list.
// ---------------------------------------------------------------------------------------------

fn shuffled<T: Clone>(v: &[T], mut seed: u64) -> Vec<T> {
    let mut out = v.to_vec();
    for i in (1..out.len()).rev() {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let j = ((seed >> 33) % (i as u64 + 1)) as usize;
        out.swap(i, j);
    }
    out
}

proptest! {
    #![proptest_config(config(0x1a7e_0002))]

    /// Shuffling the neighbour list changes the forces by rounding only (1e-12 relative), and
    /// not at all once the list is canonicalized; the whole decision is then bit-identical.
    #[test]
    fn permutation_invariance(w in world(), seed in any::<u64>()) {
        let p = ModelParams::default();
        let a = w.abs(false);
        prop_assume!(a.well_posed(&p));
        let obs = a.observe(w.shift, &p);
        let phase_i = a.phases[0];
        let mut shuf = Observation { neighbors: shuffled(&obs.neighbors, seed), obstacles: obs.obstacles.clone(), leader_heading: obs.leader_heading, failed: obs.failed.clone() };
        let (f0, f1) = (forces(&obs, phase_i, &p), forces(&shuf, phase_i, &p));
        let tol_f = 1e-12 * spacing_scale(&obs.neighbors, &p);
        prop_assert!(close(f0.f, f1.f, tol_f), "f^F {:?} vs {:?}", f0.f, f1.f);
        if let Some(tol_p) = phase_tol(phase_i, &obs.neighbors, &p, 1e-12) {
            prop_assert!(close(f0.p, f1.p, tol_p), "f^P {:?} vs {:?}", f0.p, f1.p);
        }
        prop_assert_eq!(f0.o, f1.o);
        shuf.canonicalize();
        prop_assert_eq!(&shuf, &obs);
        let f2 = forces(&shuf, phase_i, &p);
        prop_assert_eq!((f2.f.x.to_bits(), f2.f.y.to_bits()), (f0.f.x.to_bits(), f0.f.y.to_bits()));
        prop_assert_eq!((f2.p.x.to_bits(), f2.p.y.to_bits()), (f0.p.x.to_bits(), f0.p.y.to_bits()));
        for method in [Method::Forces, Method::Cbf, Method::CbfCos, Method::CbfRhr, Method::CbfYield, Method::CbfRobust] {
            let ctrl = follower_controller(p, method, ObstacleCbf::Surface);
            let (mut r0, mut r1) = (Vec::new(), Vec::new());
            let d0 = ctrl.decide(&own(&a), &obs, &mut r0);
            let d1 = ctrl.decide(&own(&a), &shuf, &mut r1);
            prop_assert_eq!(format!("{d0:?}"), format!("{d1:?}"));
        }
        // Shuffling the robots in the snapshot (robot i stays first) yields the same
        // observation, bit for bit: sensing canonicalizes.
        let mut order: Vec<usize> = (1..a.positions.len()).collect();
        order = shuffled(&order, seed ^ 0x55);
        let idx: Vec<usize> = std::iter::once(0).chain(order).collect();
        let b = Abs {
            positions: idx.iter().map(|&k| a.positions[k]).collect(),
            velocities: idx.iter().map(|&k| a.velocities[k]).collect(),
            phases: idx.iter().map(|&k| a.phases[k]).collect(),
            leader: idx.iter().position(|&k| k == a.leader).unwrap_or(usize::MAX),
            ..a.clone()
        };
        prop_assert_eq!(format!("{:?}", b.observe(w.shift, &p)), format!("{:?}", obs));
    }
}

// ---------------------------------------------------------------------------------------------
// f^F at r_c, its sign, antisymmetry and sum over a swarm.
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(0x1a7e_0003))]

    /// At ‖x_ij‖ = r_c, in any direction, for any r_c and k_F, f^F vanishes (≤ 1e-12), also
    /// with several neighbours all at r_c, sensed from absolute positions.
    #[test]
    fn spacing_force_vanishes_at_rc(
        xi in vec2(-10.0, 10.0),
        angles in prop::collection::vec(0.0..2.0 * PI, 1..7),
        r_c in 0.3..1.45f64,
        k_f in 0.0..100.0f64,
    ) {
        let p = ModelParams { standard_distance: r_c, k_f, ..ModelParams::default() };
        let mut positions = vec![xi];
        positions.extend(angles.iter().map(|a| xi + polar(r_c, *a)));
        let a = Abs { velocities: vec![Vec2::ZERO; positions.len()], phases: vec![0.0; positions.len()], positions, leader: usize::MAX, heading: Vec2::new(1.0, 0.0), obstacles: vec![] };
        let obs = a.observe(false, &p);
        prop_assert_eq!(obs.neighbors.len(), angles.len());
        let f = spacing_force(&obs.neighbors, &p);
        prop_assert!(f.norm() <= 1e-12, "f^F = {:?} at r_c = {}", f, r_c);
        // And directly on a relative position at r_c.
        for ang in &angles {
            let nb = NeighborObs { rel_position: polar(r_c, *ang), rel_velocity: Vec2::ZERO, phase: 0.0, role: Role::Follower };
            prop_assert!(spacing_force(&[nb], &p).norm() <= 1e-12);
        }
    }

    /// One neighbour: f^F is repulsive (f·x_ij < 0) inside r_c and attractive outside, and its
    /// magnitude is Eq. (4)'s closed form.
    #[test]
    fn spacing_force_sign_and_magnitude(dist in 0.2..3.0f64, ang in 0.0..2.0 * PI, r_c in 0.5..2.0f64) {
        prop_assume!((dist / r_c - 1.0).abs() > 1e-6);
        let p = ModelParams { standard_distance: r_c, ..ModelParams::default() };
        let rel = polar(dist, ang);
        let nb = NeighborObs { rel_position: rel, rel_velocity: Vec2::ZERO, phase: 0.0, role: Role::Follower };
        let f = spacing_force(&[nb], &p);
        let r = dist / r_c;
        let expect = p.k_f * (1.0 / r.powi(2) - 1.0 / r) * (-r).exp(); // ‖f‖, Eq. (4)
        prop_assert!((f.norm() - expect.abs()).abs() <= 1e-12 * (1.0 + expect.abs()), "{} vs {}", f.norm(), expect);
        if dist < r_c { prop_assert!(f.dot(rel) < 0.0) } else { prop_assert!(f.dot(rel) > 0.0) }
        prop_assert!(f.cross(rel).abs() <= 1e-12 * f.norm() * dist, "f^F is not along x_ij");
    }

    /// Two robots: f^F_i = −f^F_j (from each robot's own observation).
    #[test]
    fn spacing_force_is_antisymmetric(xi in vec2(-10.0, 10.0), dist in 0.2..1.5f64, ang in 0.0..2.0 * PI, vel in vec2(-1.0, 1.0)) {
        let p = ModelParams::default();
        let positions = vec![xi, xi + polar(dist, ang)];
        let a = Abs { velocities: vec![Vec2::ZERO, vel], phases: vec![0.0, 1.0], positions: positions.clone(), leader: usize::MAX, heading: Vec2::new(1.0, 0.0), obstacles: vec![] };
        let b = Abs { positions: vec![positions[1], positions[0]], velocities: vec![vel, Vec2::ZERO], phases: vec![1.0, 0.0], ..a.clone() };
        let (fi, fj) = (spacing_force(&a.observe(false, &p).neighbors, &p), spacing_force(&b.observe(false, &p).neighbors, &p));
        prop_assert!(fi.norm() > 0.0 || (dist - p.standard_distance).abs() < 1e-9);
        prop_assert!((fi + fj).norm() <= 1e-12 * (1.0 + fi.norm()), "f_i = {:?}, f_j = {:?}", fi, fj);
    }

    /// A swarm: the spacing forces sum to zero (Newton's third law, pair by pair), to 1e-12 of
    /// the terms' size.
    #[test]
    fn spacing_forces_sum_to_zero_over_a_swarm(points in prop::collection::vec(vec2(0.0, 4.0), 2..25)) {
        let p = ModelParams::default();
        let n = points.len();
        for i in 0..n {
            for j in i + 1..n {
                prop_assume!(points[i].distance(points[j]) > 0.05);
            }
        }
        let a = Abs { velocities: vec![Vec2::ZERO; n], phases: vec![0.0; n], positions: points.clone(), leader: usize::MAX, heading: Vec2::new(1.0, 0.0), obstacles: vec![] };
        let snap = Snapshot { positions: &a.positions, velocities: &a.velocities, phases: &a.phases, leader: usize::MAX, leader_heading: a.heading, obstacles: &[] };
        let sensor = SensorModel { visible_range: p.visible_range, phase_shift: None, numerics: Numerics::Exact };
        let (mut sum, mut scale, mut obs) = (Vec2::ZERO, 0.0, Observation::default());
        for i in 0..n {
            sensor.observe(&snap, i, &mut obs);
            sum += spacing_force(&obs.neighbors, &p);
            scale += spacing_scale(&obs.neighbors, &p);
        }
        prop_assert!(sum.norm() <= 1e-12 * scale.max(1e-300), "Σ f^F = {:?} (terms of size {})", sum, scale);
    }
}
