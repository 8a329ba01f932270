//! The controller's one route ([`Controller::decide`], [`Controller::filter`]) against the route
//! of one equation per loop it replaced (`controller_oracle/reference.rs`, kept as it was): the
//! same decision within 1e-12 relative (bit for bit until each neighbour's terms were computed
//! as the simulator's pair table shares them, `pair::PairTerms`), and the same rows up to their
//! normalization, on random observations for every method —
//! followers and the leader, failed neighbours, unknown phases, coincident robots, the leader's
//! heading (the robust methods' queue point and yield), a deadlock memory (their right-hand
//! rule and detour), the noise and actuation margins, an input limit and both numerics.

use phaseswarm_core::controller::{Controller, OwnState};
use phaseswarm_core::faults::{ActuationBounds, NoiseBounds};
use phaseswarm_core::methods::perturbation_noise;
use phaseswarm_core::observation::{NeighborObs, Observation, ObstacleObs};
use phaseswarm_core::path::{Path, PathFollower};
use phaseswarm_core::qp::{self, HalfPlane, InputLimit, LimitSet};
use phaseswarm_core::robust::Memory;
use phaseswarm_core::{Method, ModelParams, Numerics, ObstacleCbf, Role, Vec2};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError};

mod common;
use common::decisions_close;
#[path = "controller_oracle/reference.rs"]
mod reference;
use reference::Reference;

const CASES: u32 = 600;

/// The methods the reference knows: the first seven, `forces` to `cbf-robust` (a new method
/// comes after them; `methods.rs` tests the order).
const KNOWN: usize = 7;

fn config(seed: u64) -> Config {
    Config {
        cases: CASES,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    }
}

fn controller(
    method: Method,
    limits: Option<LimitSet>,
    numerics: Numerics,
    seed: u64,
) -> Controller {
    // A failed neighbour weighs in Eq. (4)'s sum as any other (`failed_spacing` = 1), as it
    // did when the reference was frozen; `failed_spacing_leaves_a_stopped_robot_out` tests 0.
    // The reference has no noise buffer (`noise_buffer` = 0); tests/faults.rs tests it.
    let p = ModelParams {
        failed_spacing: 1.0,
        noise_buffer: 0.0,
        ..ModelParams::default()
    };
    Controller {
        params: p,
        method,
        obstacle_cbf: ObstacleCbf::default(),
        leader_path: PathFollower {
            path: Path::new(&[Vec2::new(0.0, 0.0), Vec2::new(10.0, 2.0)]),
            cruise_speed: 0.5,
            lookahead: p.lookahead,
            slowdown_radius: p.slowdown_radius,
        },
        margin: None,
        actuation: None,
        limits,
        numerics,
        seed,
    }
}

/// How close the route's decisions and rows stay to the reference's (relative).
const TOL: f64 = 1e-12;

/// Two rows describe the same half-plane within [`TOL`] relative: compared as the QP
/// normalizes them (the paper's methods hand it rows normalized already).
fn rows_close(a: &HalfPlane, b: &HalfPlane) -> bool {
    let (a, b) = (qp::unit_row(a), qp::unit_row(b));
    let close = |x: f64, y: f64| {
        x == y || (x.is_nan() && y.is_nan()) || (x - y).abs() <= TOL * (1.0 + x.abs().max(y.abs()))
    };
    close(a.a.x, b.a.x) && close(a.a.y, b.a.y) && close(a.b, b.b)
}

fn row_bits(rows: &[HalfPlane]) -> Vec<[u64; 3]> {
    rows.iter()
        .map(|r| [r.a.x.to_bits(), r.a.y.to_bits(), r.b.to_bits()])
        .collect()
}

/// A neighbour: position in a 3 m square (sometimes exactly on top of the robot, or on an
/// axis), velocity, phase (sometimes unknown), role.
fn neighbor() -> impl Strategy<Value = NeighborObs> {
    (
        prop_oneof![
            8 => (-3.0..3.0f64, -3.0..3.0f64),
            1 => Just((0.0, 0.0)),
            1 => (-3.0..3.0f64).prop_map(|x| (x, 0.0)),
        ],
        (-2.0..2.0f64, -2.0..2.0f64),
        prop_oneof![9 => -10.0..10.0f64, 1 => Just(f64::NAN)],
        any::<bool>(),
    )
        .prop_map(|((x, y), (vx, vy), phase, leader)| NeighborObs {
            rel_position: Vec2::new(x, y),
            rel_velocity: Vec2::new(vx, vy),
            phase,
            role: if leader { Role::Leader } else { Role::Follower },
        })
}

fn obstacle() -> impl Strategy<Value = ObstacleObs> {
    (0.0..2.0f64, 0.0..std::f64::consts::TAU, 0.0..3.0f64).prop_map(|(d, a, k)| {
        let normal = Vec2::new(a.cos(), a.sin());
        ObstacleObs {
            rel_point: normal * -d,
            distance: d,
            normal,
            inv_rho: if k < 1.0 { 0.0 } else { 1.0 / (d + k) },
        }
    })
}

/// The margins of the faults: none, sensing noise, actuation error, or both.
fn margins() -> impl Strategy<Value = (Option<NoiseBounds>, Option<ActuationBounds>)> {
    let noise =
        (0.0..0.05f64, 0.0..0.05f64, 0.0..0.05f64).prop_map(|(position, velocity, obstacle)| {
            NoiseBounds {
                position,
                velocity,
                obstacle,
            }
        });
    let actuation =
        (0.0..0.5f64, 0.0..0.1f64, 0.0..0.1f64).prop_map(|(disturbance, m, e)| ActuationBounds {
            disturbance,
            mass: [1.0 - m, 1.0 + m],
            damping: [1.0 - e, 1.0 + e],
        });
    prop_oneof![
        3 => Just((None, None)),
        1 => noise.clone().prop_map(|n| (Some(n), None)),
        1 => actuation.clone().prop_map(|a| (None, Some(a))),
        1 => (noise, actuation).prop_map(|(n, a)| (Some(n), Some(a))),
    ]
}

proptest! {
    #![proptest_config(config(0xc0_7201))]
    #[test]
    fn one_route_matches_the_reference(
        neighbors in proptest::collection::vec(neighbor(), 0..25),
        obstacles in proptest::collection::vec(obstacle(), 0..4),
        failed_mask in any::<u32>(),
        with_failed in any::<bool>(),
        leader in any::<bool>(),
        method in proptest::sample::select(Method::ALL[..KNOWN].to_vec()),
        limit in prop_oneof![Just(None), Just(Some(2.0)), Just(Some(20.0))],
        (margin, actuation) in margins(),
        fast in any::<bool>(),
        (px, py, vx, vy, phase) in (-1.0..11.0f64, -1.0..3.0f64, -1.0..1.0f64, -1.0..1.0f64, -5.0..5.0f64),
        (ux, uy) in (-3.0..3.0f64, -3.0..3.0f64),
        heading in prop_oneof![
            Just(None),
            (0.0..std::f64::consts::TAU).prop_map(|a| Some(Vec2::new(a.cos(), a.sin()))),
        ],
        (stuck, hold, rng) in (prop_oneof![Just(0.0), 0.0..2.0f64], prop_oneof![Just(0.0), 0.0..2.0f64], any::<u64>()),
        (robot, step, seed) in (0..500usize, 0..100_000usize, any::<u64>()),
    ) {
        let failed = if with_failed {
            (0..neighbors.len()).map(|k| failed_mask >> (k % 32) & 1 == 1).collect()
        } else {
            Vec::new()
        };
        let obs = Observation { neighbors, obstacles, leader_heading: heading, failed };
        let limits = limit.map(|u_max| {
            LimitSet::new(InputLimit::Disc { u_max, sides: qp::DISC_SIDES }).unwrap()
        });
        let numerics = if fast { Numerics::Fast } else { Numerics::Exact };
        let c = Controller {
            margin,
            actuation,
            ..controller(method, limits, numerics, seed)
        };
        let role = if leader { Role::Leader } else { Role::Follower };
        let memory = Memory { stuck, hold, rng, ..Memory::default() };
        let own = OwnState::new(Vec2::new(px, py), Vec2::new(vx, vy), phase, role)
            .with_progress(0.5)
            .with_memory(memory)
            .at(robot, step);
        // What the simulation handed the old route: the draw of `cbf-perturb` for a follower.
        let perturbation = if method == Method::CbfPerturb && !leader {
            perturbation_noise(seed, step, robot, c.params.perturbation)
        } else {
            Vec2::ZERO
        };
        let reference = Reference(&c);
        let u_hat = Vec2::new(ux, uy);
        let (mut rows, mut rows_ref) = (Vec::new(), Vec::new());
        for (new, old) in [
            (c.decide(&own, &obs, &mut rows), reference.decide(&own, &obs, perturbation, &mut rows_ref)),
            (c.filter(&own, &obs, u_hat, &mut rows), reference.filter(&own, &obs, u_hat, &mut rows_ref)),
        ] {
            // Within 1e-12 relative, no longer bit for bit: the route now computes each
            // neighbour's terms with one square root and one division (`pair::PairTerms`,
            // what the simulator's pair table shares between the two robots of a pair), and
            // the paper's methods hand the QP rows it normalized itself.
            if let Err(e) = decisions_close(&new, &old, TOL) {
                return Err(TestCaseError::fail(e));
            }
            prop_assert_eq!(rows.len(), rows_ref.len());
            for (r, o) in rows.iter().zip(&rows_ref) {
                prop_assert!(rows_close(r, o), "{:?} vs {:?}", r, o);
            }
        }
        if margin.is_none() {
            // The public rows are the QP's.
            let mut public = Vec::new();
            c.safety_rows(&own, &obs, &mut public);
            prop_assert_eq!(row_bits(&public), row_bits(&rows));
        }
    }
}

/// `failed_spacing` = 0 (an option of the robust methods) leaves a failed neighbour out of a
/// follower's Eq. (4) sum: its nominal input is the one it has without that neighbour (whose
/// phase, as a failed robot's, is unknown), while the neighbour's CBF row stays. At 1, and
/// always under the paper's methods, the stopped robot pulls as any neighbour.
#[test]
fn failed_spacing_leaves_a_stopped_robot_out() {
    let stopped = NeighborObs {
        rel_position: Vec2::new(1.3, 0.4),
        rel_velocity: Vec2::new(-0.1, 0.0),
        phase: f64::NAN,
        role: Role::Follower,
    };
    let with = Observation {
        neighbors: vec![stopped],
        obstacles: vec![],
        leader_heading: None,
        failed: vec![true],
    };
    let without = Observation {
        neighbors: vec![],
        obstacles: vec![],
        leader_heading: None,
        failed: vec![],
    };
    let own = OwnState::new(
        Vec2::new(2.0, 0.5),
        Vec2::new(0.05, 0.0),
        1.0,
        Role::Follower,
    );
    let nominal = |method: Method, weight: f64, obs: &Observation| {
        let mut c = controller(method, None, Numerics::Exact, 7);
        c.params.failed_spacing = weight;
        let mut rows = Vec::new();
        let d = c.decide(&own, obs, &mut rows);
        (d.nominal, rows.len())
    };
    let alone = nominal(Method::CbfRobust, 0.0, &without).0;
    let (left_out, rows) = nominal(Method::CbfRobust, 0.0, &with);
    assert_eq!(left_out, alone);
    assert_eq!(rows, 1, "the stopped robot's CBF row stays");
    assert_ne!(nominal(Method::CbfRobust, 1.0, &with).0, alone);
    // The paper's methods do not read the parameter.
    let paper = nominal(Method::CbfCos, 0.0, &with).0;
    assert_eq!(paper, nominal(Method::CbfCos, 1.0, &with).0);
    assert_ne!(paper, nominal(Method::CbfCos, 0.0, &without).0);
}
