//! The noise and input-limit fault models in whole runs: off is bit-identical, input limits hold in every
//! step for every method, the robust margin's row implication (the proven part), and what the
//! margin does in runs (the observed part) — see `docs/faults.md`.

use phaseswarm_core::cbf::{RobustMargin, obstacle_half_plane, robot_half_plane};
use phaseswarm_core::config::Role;
use phaseswarm_core::faults::{FaultValue, LimitShape, NoiseBounds};
use phaseswarm_core::observation::{NeighborObs, ObstacleObs};
use phaseswarm_core::obstacles::Obstacle;
use phaseswarm_core::qp::HalfPlane;
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, ModelParams, ObstacleCbf, RunMetrics, Scenario, Simulation, Vec2};

mod common;
use common::{Rng, crowd, pressed};

fn metrics_bits(m: &RunMetrics) -> Vec<u64> {
    vec![
        m.min_pair_distance.value.to_bits(),
        m.min_pair_distance.t.to_bits(),
        m.min_obstacle_clearance.value.to_bits(),
        m.final_center_distance.to_bits(),
        m.qp_relaxed_count,
        m.max_relaxation.to_bits(),
        m.success_time.map_or(0, f64::to_bits),
    ]
}

fn short(method: Method, seconds: f64) -> Scenario {
    let mut s = narrow_passage();
    s.method = method;
    s.duration = seconds;
    s
}

fn with(s: &Scenario, settings: &[(&str, FaultValue)]) -> Scenario {
    let mut s = s.clone();
    for (k, v) in settings {
        s.faults.set(k, v.clone()).unwrap();
    }
    s
}

fn num(x: f64) -> FaultValue {
    FaultValue::Number(x)
}

fn text(t: &str) -> FaultValue {
    FaultValue::Text(t.into())
}

/// Faults that are off — no model, zero bounds, an infinite limit — give exactly the run
/// without faults (and draw nothing, so even the perturbed method is unchanged).
#[test]
fn faults_that_are_off_change_no_bit() {
    for method in [
        Method::Cbf,
        Method::CbfPerturb,
        Method::CbfRobust,
        Method::Forces,
    ] {
        let s = short(method, 20.0);
        let base = metrics_bits(&Simulation::new(&s).unwrap().run(&mut ()));
        for off in [
            vec![
                ("noise.position", num(0.05)),
                ("noise.margin", FaultValue::Bool(true)),
            ],
            vec![("noise.model", text("uniform"))],
            vec![
                ("noise.model", text("gaussian")),
                ("noise.margin", FaultValue::Bool(true)),
            ],
            vec![
                ("input_limit.u_max", num(f64::INFINITY)),
                ("input_limit.shape", text("box")),
            ],
        ] {
            let t = with(&s, &off);
            assert!(t.faults.is_off());
            let m = Simulation::new(&t).unwrap().run(&mut ());
            assert_eq!(metrics_bits(&m), base, "{method:?} {off:?}");
            assert_eq!((m.input_limited_count, m.limit_relaxed_count), (0, 0));
        }
        // And noise that is on does change the run.
        let on = with(
            &s,
            &[
                ("noise.model", text("uniform")),
                ("noise.position", num(0.01)),
            ],
        );
        let m = Simulation::new(&on).unwrap().run(&mut ());
        assert_ne!(metrics_bits(&m), base, "{method:?}: noise had no effect");
    }
}

/// The applied input respects the limit at every step, for every robot and method (`forces`
/// projects Eq. (2)'s input onto the limit set), and the counters count what happened.
#[test]
fn input_limits_hold_in_every_step() {
    let methods = [
        Method::Forces,
        Method::Cbf,
        Method::CbfCos,
        Method::CbfPerturb,
        Method::CbfRhr,
        Method::CbfYield,
        Method::CbfRobust,
    ];
    for method in methods {
        // The narrow passage's inputs stay below 10 N: limits of 2 N and 1 N bind.
        for (shape, u_max) in [(LimitShape::Disc, 2.0), (LimitShape::Box, 1.0)] {
            let s = with(
                &short(method, 40.0),
                &[
                    ("input_limit.u_max", num(u_max)),
                    ("input_limit.shape", text(shape.name())),
                ],
            );
            let mut sim = Simulation::new(&s).unwrap();
            let (mut worst, mut at_limit, mut steps) = (0.0f64, 0u64, 0);
            loop {
                let outcome = sim.step(&mut ());
                for d in sim.decisions() {
                    let size = match shape {
                        LimitShape::Disc => d.input.norm(),
                        LimitShape::Box => d.input.x.abs().max(d.input.y.abs()),
                    };
                    worst = worst.max(size);
                    // The last step is decided but not applied, and not counted (as relaxed
                    // QPs are not).
                    if outcome == phaseswarm_core::StepOutcome::Running {
                        at_limit += u64::from(d.at_limit);
                    }
                }
                steps += 1;
                if outcome == phaseswarm_core::StepOutcome::Finished {
                    break;
                }
            }
            let m = sim.metrics();
            assert!(steps > 1000);
            assert!(
                worst <= u_max + 1e-9,
                "{method:?} {shape:?}: max input {worst} > u_max = {u_max}"
            );
            // Not vacuous: the limit binds, and the counter is the number of such decisions.
            assert!(
                m.input_limited_count > 0,
                "{method:?} {shape:?}: never at the limit"
            );
            assert!(worst >= u_max * 0.99, "{method:?} {shape:?}: {worst}");
            assert_eq!(m.input_limited_count, at_limit, "{method:?} {shape:?}");
            assert!(m.limit_relaxed_count <= m.qp_relaxed_count);
        }
    }
}

/// Random true observation, error within the per-component bounds, and input within `U`.
fn sample(rng: &mut Rng, b: &NoiseBounds) -> (NeighborObs, NeighborObs, Vec2) {
    let rho = rng.uniform(0.6, 1.5);
    let q1 = rng.unit_vec() * rho;
    let q2 = rng.unit_vec() * rng.uniform(0.0, 1.5);
    let e = |rng: &mut Rng, d: f64| Vec2::new(rng.uniform(-d, d), rng.uniform(-d, d));
    let truth = NeighborObs {
        rel_position: q1,
        rel_velocity: q2,
        phase: 0.0,
        role: Role::Follower,
    };
    let seen = NeighborObs {
        rel_position: q1 + e(rng, b.position),
        rel_velocity: q2 + e(rng, b.velocity),
        ..truth
    };
    (truth, seen, e(rng, 1.0))
}

/// The proven part (docs/faults.md): for every error within the bounds and every input with
/// `‖u‖ ≤ U`, an input that satisfies the margined row built from the noisy observation
/// satisfies the true row — for pair rows (Eq. 13) and obstacle rows, checked at inputs on the
/// circle of radius U and on the margined row's line, where the true row is nearest to failing.
#[test]
fn margined_rows_imply_the_true_rows() {
    let p = ModelParams {
        mass: 1.7,
        damping: 9.0,
        ..ModelParams::default()
    };
    let mut rng = Rng(0xFA_17);
    let mut tight = f64::INFINITY;
    for case in 0..20_000 {
        let d = [0.005, 0.03, 0.1][case % 3];
        let b = NoiseBounds {
            position: d,
            velocity: d,
            obstacle: d,
        };
        let u_bound = rng.uniform(0.0, 60.0);
        let m = RobustMargin::new(&b, u_bound);
        let (truth, seen, _) = sample(&mut rng, &b);
        let true_row = robot_half_plane(&truth, &p);
        let mut row = robot_half_plane(&seen, &p);
        row.b -= m.pair(&seen, &p, &row, 1.0);
        tight = tight.min(worst_slack(&row, &true_row, u_bound, "pair", case));
        // Obstacle rows: a flat face at y = 0 and a circle, robot above it.
        let x = Vec2::new(rng.uniform(-1.0, 1.0), rng.uniform(0.45, 1.4));
        let v = rng.unit_vec() * rng.uniform(0.0, 1.5);
        for o in [
            Obstacle::Segment {
                a: Vec2::new(-5.0, 0.0),
                b: Vec2::new(5.0, 0.0),
            },
            Obstacle::Circle {
                center: Vec2::new(0.0, -0.5),
                radius: 0.5,
            },
        ] {
            let truth = ObstacleObs::from_surface(o.nearest(x), x);
            let e = Vec2::new(rng.uniform(-d, d), rng.uniform(-d, d));
            let pt = truth.rel_point + e;
            let seen = ObstacleObs {
                rel_point: pt,
                distance: pt.norm(),
                normal: -pt / pt.norm(),
                inv_rho: truth.inv_rho,
            };
            let true_row = obstacle_half_plane(&truth, v, &p, ObstacleCbf::Surface);
            let mut row = obstacle_half_plane(&seen, v, &p, ObstacleCbf::Surface);
            row.b -= m.obstacle(&seen, v, &p, &row, ObstacleCbf::Surface);
            worst_slack(&row, &true_row, u_bound, "obstacle", case);
        }
    }
    // Not vacuous: the bound is nearly attained somewhere.
    assert!(tight < 0.05, "the margin is never nearly tight: {tight}");
}

/// The smallest slack of `true_row` over the worst inputs with `‖u‖ ≤ u_bound` that `row`
/// admits (points of the disc's boundary and their projections onto the row's line), asserting
/// that none violates it.
fn worst_slack(
    row: &HalfPlane,
    true_row: &HalfPlane,
    u_bound: f64,
    what: &str,
    case: usize,
) -> f64 {
    let mut tight = f64::INFINITY;
    for k in 0..32 {
        let angle = k as f64 * std::f64::consts::TAU / 32.0;
        let u = Vec2::new(angle.cos(), angle.sin()) * u_bound;
        for u in [u, project_onto_line(u, row.a, row.b)] {
            if u.norm() <= u_bound * (1.0 + 1e-12) && row.a.dot(u) <= row.b {
                let slack = true_row.b - true_row.a.dot(u);
                tight = tight.min(slack);
                assert!(
                    slack >= -1e-12,
                    "{what} case {case}: true row violated by {slack}"
                );
            }
        }
    }
    tight
}

fn project_onto_line(u: Vec2, a: Vec2, b: f64) -> Vec2 {
    u - a * ((a.dot(u) - b) / a.norm_sq())
}

/// Without the margin the proven implication fails: some noisy row admits an input the true
/// row forbids (so the margin is not vacuous either).
#[test]
fn rows_without_the_margin_can_admit_unsafe_inputs() {
    let p = ModelParams::default();
    let b = NoiseBounds {
        position: 0.03,
        velocity: 0.03,
        obstacle: 0.03,
    };
    let mut rng = Rng(0x5EED);
    let found = (0..2000).any(|_| {
        let (truth, seen, _) = sample(&mut rng, &b);
        let (t, r) = (robot_half_plane(&truth, &p), robot_half_plane(&seen, &p));
        let u = project_onto_line(Vec2::ZERO, r.a, r.b);
        t.b - t.a.dot(u) < -1e-6
    });
    assert!(found);
}

/// Uniform noise of `delta` on every channel, with or without the margin.
fn noisy(s: &Scenario, delta: f64, margin: bool) -> Scenario {
    with(
        s,
        &[
            ("noise.model", text("uniform")),
            ("noise.position", num(delta)),
            ("noise.velocity", num(delta)),
            ("noise.obstacle", num(delta)),
            ("noise.margin", FaultValue::Bool(margin)),
        ],
    )
}

/// Observed (not proven: relaxed QPs void the guarantee, and the narrow passage relaxes many):
/// with bounded noise of 1 and 3 cm and the margin, no pair comes closer than r_s in jittered
/// narrow-passage runs of cbf and cbf-cos; the same noise without the margin does break r_s.
#[test]
fn margin_keeps_r_s_in_jittered_narrow_passages_and_no_margin_breaks_it() {
    let (mut worst_with, mut worst_without) = (f64::INFINITY, f64::INFINITY);
    for method in [Method::Cbf, Method::CbfCos] {
        for seed in 0..3u64 {
            let base = short(method, 120.0).jittered(0.1, 7_000 + seed).unwrap();
            for delta in [0.01, 0.03] {
                let mut sim = Simulation::new(&noisy(&base, delta, true)).unwrap();
                let m = sim.run(&mut ());
                // No robot is flung out of the field (the a-posteriori bound once did that).
                assert!(
                    sim.positions()
                        .iter()
                        .all(|x| x.x.abs() < 20.0 && x.y.abs() < 20.0),
                    "{method:?} seed {seed} δ = {delta}: a robot left the field"
                );
                worst_with = worst_with.min(m.min_pair_distance.value);
                assert!(
                    m.min_pair_distance.value >= 0.8 - 1e-6,
                    "{method:?} seed {seed} δ = {delta}: {}",
                    m.min_pair_distance.value
                );
            }
            let m = Simulation::new(&noisy(&base, 0.03, false))
                .unwrap()
                .run(&mut ());
            worst_without = worst_without.min(m.min_pair_distance.value);
        }
    }
    assert!(worst_with < 0.9, "never crowded: {worst_with}");
    assert!(
        worst_without < 0.8 - 1e-3,
        "3 cm of noise without the margin kept r_s: {worst_without}"
    );
}

/// A dense crowd pressed at its centroid: with bounded noise and the margin, every run keeps
/// r_s; without the margin some run breaks it.
#[test]
fn margin_keeps_r_s_in_a_dense_crowd() {
    let mut rng = Rng(0xC20D);
    let (mut broke_without, mut worst_with) = (false, f64::INFINITY);
    for idx in 0..12 {
        let s = crowd(&mut rng, idx, Method::Cbf);
        let n = s.robots.len();
        for margin in [true, false] {
            let d = pressed(&noisy(&s, 0.03, margin)).min_pair_distance.value;
            if margin {
                worst_with = worst_with.min(d);
                assert!(d >= 0.8 - 1e-6, "crowd #{idx} (n = {n}) with margin: {d}");
            } else {
                broke_without |= d < 0.8 - 1e-6;
            }
        }
    }
    assert!(worst_with < 0.95, "the crowd never got close: {worst_with}");
    assert!(broke_without, "no crowd run broke r_s without the margin");
}

/// The robust methods' noise buffer (`noise_buffer`, at its default): in the same pressed crowds
/// under ±3 cm with the margin, `cbf-robust` leaves far fewer QPs relaxed (steps the proof does
/// not cover) with the buffer than without it, and keeps r_s in every crowd.
#[test]
fn the_noise_buffer_keeps_pressed_crowds_covered() {
    let mut rng = Rng(0xC20D);
    let (mut with, mut without) = (0u64, 0u64);
    for idx in 0..12 {
        let mut s = crowd(&mut rng, idx, Method::CbfRobust);
        s.params.noise_buffer = 0.0;
        let off = pressed(&noisy(&s, 0.03, true));
        s.params.noise_buffer = ModelParams::default().noise_buffer;
        let on = pressed(&noisy(&s, 0.03, true));
        assert!(
            on.min_pair_distance.value >= 0.8 - 1e-6,
            "crowd #{idx} with the buffer: {}",
            on.min_pair_distance.value
        );
        without += off.qp_relaxed_count;
        with += on.qp_relaxed_count;
    }
    assert!(
        without > 1000,
        "the crowds hardly relaxed without the buffer: {without}"
    );
    assert!(
        with * 10 <= without,
        "relaxed QPs: {with} with the buffer, {without} without"
    );
}
