//! The robust methods' rules for real conditions: obstacle rows are never relaxed (the two-level
//! QP), inputs stay within `input_bound`, lost followers follow the mission path, late phases are
//! predicted by default, and under bounded sensing noise with the margin the true distances stay
//! at or beyond r_s and r_so in whole narrow-passage runs.

use phaseswarm_core::config::Role;
use phaseswarm_core::faults::{FaultValue, MessageFaults};
use phaseswarm_core::observation::{NeighborObs, Observation, ObstacleObs};
use phaseswarm_core::path::{Path, PathFollower};
use phaseswarm_core::qp::{self, HalfPlane, QpStatus};
use phaseswarm_core::robust;
use phaseswarm_core::scenario::narrow_passage_with_gap;
use phaseswarm_core::{
    Controller, Method, ModelParams, Numerics, ObstacleCbf, OwnState, QpTag, Simulation, Vec2,
};

const ROBUST: [Method; 3] = [Method::CbfRhr, Method::CbfYield, Method::CbfRobust];

fn controller(method: Method, p: ModelParams) -> Controller {
    Controller {
        params: p,
        method,
        obstacle_cbf: ObstacleCbf::Surface,
        leader_path: PathFollower {
            path: Path::new(&[Vec2::ZERO, Vec2::new(10.0, 0.0)]),
            cruise_speed: 0.1,
            lookahead: p.lookahead,
            slowdown_radius: p.slowdown_radius,
        },
        margin: None,
        limits: None,
        numerics: Numerics::Exact,
        actuation: None,
        seed: 0,
    }
}

fn own(position: Vec2, velocity: Vec2, phase: f64) -> OwnState {
    OwnState::new(position, velocity, phase, Role::Follower)
}

fn neighbor(rel: Vec2, vel: Vec2, phase: f64, role: Role) -> NeighborObs {
    NeighborObs {
        rel_position: rel,
        rel_velocity: vel,
        phase,
        role,
    }
}

/// A robot pressed against a wall below it (clearance r_so), with two neighbours closing in on
/// it from above-left and above-right: their pair rows push it down, into the wall, and cannot
/// all hold. The paper's uniform relaxation gives way on the wall row too; the robust methods
/// keep the wall row and give way on the pair rows only.
#[test]
fn obstacle_rows_are_never_relaxed_by_the_robust_methods() {
    let p = ModelParams::default();
    let velocity = Vec2::new(0.0, -0.05);
    let me = own(Vec2::new(5.0, 0.0), velocity, 0.0);
    let mut obs = Observation::default();
    for side in [-1.0, 1.0] {
        let rel = Vec2::new(side * 0.3, 0.74);
        obs.neighbors
            .push(neighbor(rel, -rel * 0.4, 0.0, Role::Follower));
    }
    // The wall: its nearest point straight below, at the safety distance.
    obs.obstacles.push(ObstacleObs::from_surface(
        phaseswarm_core::obstacles::SurfacePoint {
            point: Vec2::new(5.0, -p.obstacle_safety_distance),
            normal: Vec2::new(0.0, 1.0),
            distance: p.obstacle_safety_distance,
            inv_rho: 0.0,
        },
        me.position,
    ));
    let mut rows = Vec::new();
    let paper = controller(Method::Cbf, p).decide(&me, &obs, &mut rows);
    assert_eq!(paper.qp, QpTag::Relaxed, "the case must be infeasible");
    let wall_row = *rows.last().unwrap();
    assert!(
        wall_row.violation(paper.input) > 1e-6,
        "the uniform relaxation should give way on the wall row too: {paper:?}"
    );
    for method in ROBUST {
        let ctrl = controller(method, p);
        let d = ctrl.filter(&me, &obs, Vec2::new(0.0, -2.0), &mut rows);
        assert_eq!(d.qp, QpTag::Relaxed, "{method:?}");
        let wall = *rows.last().unwrap();
        assert!(
            wall.violation(d.input) <= 1e-9 * (1.0 + wall.b.abs()),
            "{method:?}: the wall row is violated by {}",
            wall.violation(d.input)
        );
        assert!(
            d.input.norm() <= p.input_bound * (1.0 + 1e-12),
            "{method:?}"
        );
    }
}

/// Two neighbours on nearly opposite sides whose rows both push the robot away meet only at a
/// far vertex; the robust methods keep the input within `input_bound`.
#[test]
fn nearly_opposite_rows_do_not_fling_a_robot() {
    let p = ModelParams::default();
    let rows = [
        HalfPlane::new(Vec2::new(-0.0108, 0.0169), -0.0517),
        HalfPlane::new(Vec2::new(0.0108, -0.01684), -0.2020),
    ];
    // The plain QP finds their vertex thousands of newtons out and calls it solved.
    let plain = qp::solve(Vec2::new(5.0, -1.0), &rows);
    assert_eq!(plain.status, QpStatus::Solved);
    assert!(plain.u.norm() > 1000.0, "{plain:?}");
    // The robust controller on an observation with such a pair.
    let me = own(Vec2::new(3.0, 3.0), Vec2::ZERO, 0.0);
    let mut obs = Observation::default();
    let n = Vec2::new(-0.5385, 0.8426);
    let n = n / n.norm();
    let m = Vec2::new(0.5393, -0.8421);
    let m = m / m.norm();
    obs.neighbors
        .push(neighbor(n * 0.80, n * -0.05, 0.0, Role::Follower));
    obs.neighbors
        .push(neighbor(m * 0.80, m * -0.05, 0.0, Role::Follower));
    let mut rows = Vec::new();
    let unbounded = ModelParams {
        input_bound: 1e12,
        ..p
    };
    for method in ROBUST {
        let far = controller(method, unbounded).filter(&me, &obs, Vec2::new(5.0, -1.0), &mut rows);
        assert!(
            far.input.norm() > 2.0 * p.input_bound,
            "{method:?}: {far:?}"
        );
        let d = controller(method, p).filter(&me, &obs, Vec2::new(5.0, -1.0), &mut rows);
        assert!(
            d.input.norm() <= p.input_bound * (1.0 + 1e-12),
            "{method:?}: {d:?}"
        );
    }
}

/// A follower that senses neither the leader nor a phase ahead of its own follows the path with
/// the pull k_P; one that senses either gets nothing from the rule.
#[test]
fn lost_followers_follow_the_mission_path() {
    let p = ModelParams::default();
    let ctrl = controller(Method::CbfRobust, p);
    let me = own(Vec2::new(2.0, 3.0), Vec2::ZERO, 1.0);
    let behind = neighbor(Vec2::new(-1.0, 0.0), Vec2::ZERO, 0.9, Role::Follower);
    let mut obs = Observation::default();
    obs.neighbors.push(behind);
    let g = robust::lost_guidance(me.phase, me.position, &obs, &ctrl.leader_path, &p);
    // Towards the path point lookahead beyond the nearest one, (2.5, 0), with magnitude k_P.
    let want = (Vec2::new(2.0 + p.lookahead, 0.0) - me.position)
        .try_unit(1e-12)
        .unwrap()
        * p.k_p;
    assert!((g - want).norm() < 1e-12, "{g:?} vs {want:?}");
    // A neighbour ahead in phase, or the leader in sight: not lost.
    let mut ahead = obs.clone();
    ahead.neighbors.push(neighbor(
        Vec2::new(1.0, 0.0),
        Vec2::ZERO,
        1.1,
        Role::Follower,
    ));
    assert_eq!(
        robust::lost_guidance(me.phase, me.position, &ahead, &ctrl.leader_path, &p),
        Vec2::ZERO
    );
    let mut leader = obs.clone();
    leader
        .neighbors
        .push(neighbor(Vec2::new(1.0, 0.0), Vec2::ZERO, 0.5, Role::Leader));
    assert_eq!(
        robust::lost_guidance(me.phase, me.position, &leader, &ctrl.leader_path, &p),
        Vec2::ZERO
    );
    // Off at lost_guidance = 0.
    let off = ModelParams {
        lost_guidance: 0.0,
        ..p
    };
    assert_eq!(
        robust::lost_guidance(me.phase, me.position, &obs, &ctrl.leader_path, &off),
        Vec2::ZERO
    );
    // And it is in the robust nominal input, not in the paper's.
    let mut rows = Vec::new();
    let robust_d = ctrl.decide(&me, &obs, &mut rows);
    let no_lost = controller(Method::CbfRobust, off).decide(&me, &obs, &mut rows);
    assert!((robust_d.nominal - no_lost.nominal - want).norm() < 1e-9);
    let cos = controller(Method::CbfCos, p).decide(&me, &obs, &mut rows);
    let cos_off = controller(Method::CbfCos, off).decide(&me, &obs, &mut rows);
    assert_eq!(cos.nominal, cos_off.nominal);
}

/// Late phases are predicted by default under the robust methods, not under the paper's; an
/// explicit key decides for any method.
#[test]
fn phase_prediction_defaults_by_method() {
    let mut m = MessageFaults::default();
    for method in ROBUST {
        assert!(m.predicts(method), "{method:?}");
    }
    for method in [
        Method::Forces,
        Method::Cbf,
        Method::CbfCos,
        Method::CbfPerturb,
    ] {
        assert!(!m.predicts(method), "{method:?}");
    }
    m.predict = Some(false);
    assert!(!m.predicts(Method::CbfRobust));
    m.predict = Some(true);
    assert!(m.predicts(Method::CbfCos));
}

/// Whole narrow-passage runs under uniform sensing noise with the margin: no true distance below
/// r_s − 1e-6 or r_so − 1e-6 (two layouts per level and gap; the full measurement is
/// `phaseswarm study faults`).
#[test]
fn robust_runs_under_bounded_noise_keep_the_true_distances() {
    for (gap, noise, seed) in [(2.5, 0.01, 3u64), (2.5, 0.03, 4), (3.0, 0.05, 5)] {
        let mut s = narrow_passage_with_gap(gap);
        s.method = Method::CbfRobust;
        s.duration = 80.0;
        s.faults
            .set("noise.model", FaultValue::parse("\"uniform\""))
            .unwrap();
        for c in ["position", "velocity", "obstacle"] {
            s.faults
                .set(&format!("noise.{c}"), FaultValue::Number(noise))
                .unwrap();
        }
        s.faults
            .set("noise.margin", FaultValue::Bool(true))
            .unwrap();
        let s = s.jittered(0.1, seed).unwrap();
        let m = Simulation::new(&s).unwrap().run(&mut ());
        let p = &s.params;
        assert!(
            m.qp_relaxed_count > 0,
            "noise should make some QPs infeasible"
        );
        assert!(
            m.min_pair_distance.value >= p.safety_distance - 1e-6
                && m.min_obstacle_clearance.value >= p.obstacle_safety_distance - 1e-6,
            "gap {gap} noise {noise} seed {seed}: {m:?}"
        );
    }
}
