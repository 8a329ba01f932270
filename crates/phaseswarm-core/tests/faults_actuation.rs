//! Actuation error (`[faults.actuation]`): the robust margin's algebra (the margined row
//! implies the row's CBF condition under the true plant), its converse, and the model in runs
//! (off changes no bit, draws independent of the thread count).

use phaseswarm_core::cbf::{
    RobustMargin, neighbor_half_plane, obstacle_barrier, obstacle_half_plane, robot_barrier,
};
use phaseswarm_core::config::Role;
use phaseswarm_core::faults::{ActuationBounds, FaultValue, NoiseBounds};
use phaseswarm_core::observation::{NeighborObs, ObstacleObs};
use phaseswarm_core::obstacles::Obstacle;
use phaseswarm_core::qp::HalfPlane;
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, ModelParams, ObstacleCbf, RunMetrics, Scenario, Simulation, Vec2};

mod common;
use common::{Rng, crowd, pressed};

/// The true plant's acceleration of a robot with velocity `v`, input `u`, disturbance `d` and
/// scales `s = (s_m, s_η)`: `(u + d − s_η η v)/(s_m m)`.
fn true_accel(p: &ModelParams, u: Vec2, d: Vec2, v: Vec2, s: (f64, f64)) -> Vec2 {
    (u + d - v * (s.1 * p.damping)) / (s.0 * p.mass)
}

/// The input that drives the model (`m ẍ + η ẋ = u`) to the true plant's acceleration.
fn effective(p: &ModelParams, u: Vec2, d: Vec2, v: Vec2, s: (f64, f64)) -> Vec2 {
    true_accel(p, u, d, v, s) * p.mass + v * p.damping
}

/// `lo`, `hi` or a value between.
fn pick(rng: &mut Rng, r: [f64; 2]) -> f64 {
    match rng.below(3) {
        0 => r[0],
        1 => r[1],
        _ => rng.uniform(r[0], r[1]),
    }
}

/// A disturbance within `D` per component, mostly at a corner of the box.
fn disturbance(rng: &mut Rng, d: f64) -> Vec2 {
    if rng.chance(0.7) {
        Vec2::new(d * rng.sign(), d * rng.sign())
    } else {
        Vec2::new(rng.uniform(-d, d), rng.uniform(-d, d))
    }
}

/// Candidate inputs with `‖u‖ ≤ r` the row `row` admits: points of the circle of radius `r` and
/// their projections onto the row's line.
fn admitted(row: &HalfPlane, r: f64) -> Vec<Vec2> {
    let mut out = Vec::new();
    for k in 0..24 {
        let angle = k as f64 * std::f64::consts::TAU / 24.0;
        let u = Vec2::new(angle.cos(), angle.sin()) * r;
        let on_line = u - row.a * ((row.a.dot(u) - row.b) / row.a.norm_sq());
        for u in [u, on_line, Vec2::ZERO] {
            if u.norm() <= r * (1.0 + 1e-12) && row.a.dot(u) <= row.b {
                out.push(u);
            }
        }
    }
    out
}

/// The identity the derivation rests on, checked independently by finite differences of
/// Eq. (11) along the true dynamics of both robots: `ḣ + γh = B + (Tc/m) n·(u_eff,j − u_eff,i)`
/// with `B` the model's pair budget (the offset of Eq. 13's row).
#[test]
fn true_plant_is_the_model_driven_by_the_effective_input() {
    let p = ModelParams {
        mass: 1.7,
        damping: 9.0,
        ..ModelParams::default()
    };
    let mut rng = Rng(0xAC7);
    for case in 0..200 {
        let q1 = rng.unit_vec() * rng.uniform(0.6, 1.5);
        let (vi, vj) = (rng.unit_vec() * rng.uniform(0.0, 1.5), rng.unit_vec() * 0.7);
        let (ui, uj) = (rng.point(20.0), rng.point(20.0));
        let (di, dj) = (rng.point(0.5), rng.point(0.5));
        let (si, sj) = (
            (rng.uniform(0.8, 1.2), rng.uniform(0.8, 1.2)),
            (rng.uniform(0.8, 1.2), rng.uniform(0.8, 1.2)),
        );
        let q2 = vj - vi;
        let q2dot = true_accel(&p, uj, dj, vj, sj) - true_accel(&p, ui, di, vi, si);
        let h = |a: Vec2, b: Vec2| robot_barrier(a, b, &p);
        let dt = 1e-6;
        let hdot =
            (h(q1 + q2 * dt, q2 + q2dot * dt) - h(q1 - q2 * dt, q2 - q2dot * dt)) / (2.0 * dt);
        let nb = NeighborObs {
            rel_position: q1,
            rel_velocity: q2,
            phase: 0.0,
            role: Role::Follower,
        };
        let row = neighbor_half_plane(&nb, &p, None, false);
        let n = q1 / q1.norm();
        let ue = |u, d, v, s| effective(&p, u, d, v, s);
        let predicted =
            row.b + (p.control_period / p.mass) * n.dot(ue(uj, dj, vj, sj) - ue(ui, di, vi, si));
        let lhs = hdot + p.gamma * h(q1, q2);
        assert!(
            (lhs - predicted).abs() < 1e-5 * (1.0 + lhs.abs()),
            "case {case}: {lhs} vs {predicted}"
        );
    }
}

/// The proven part (docs/faults.md): with the actuation margin (alone, or after the noise
/// margin for an input bound `U` on the effective input), every input the margined row admits
/// keeps the row's CBF condition under the true plant — pair rows (Eq. 13, split shares, a
/// stopped neighbour's full share) and obstacle rows — for every disturbance and scales within
/// the bounds (at the corners, where the supremum is attained, and inside) and every noise
/// realisation within its bounds.
#[test]
fn margined_rows_keep_the_true_plants_condition() {
    let p = ModelParams {
        mass: 1.7,
        damping: 9.0,
        ..ModelParams::default()
    };
    let mut rng = Rng(0xAC72);
    let mut tight = f64::INFINITY;
    let mut checked = 0usize;
    for case in 0..20_000 {
        let act = ActuationBounds {
            disturbance: [0.0, 0.2, 0.5, 2.0][case % 4],
            mass: [[1.0, 1.0], [0.9, 1.1], [0.95, 1.3]][case % 3],
            damping: [[0.9, 1.1], [1.0, 1.0], [0.7, 1.0]][(case / 3) % 3],
        };
        let delta = [0.0, 0.01, 0.03][(case / 9) % 3];
        let nb_bounds = NoiseBounds {
            position: delta,
            velocity: delta,
            obstacle: delta,
        };
        let r = rng.uniform(0.0, 40.0);
        let v = rng.unit_vec() * rng.uniform(0.0, 1.5);
        let u_bound = act.effective_input_bound(r, v.norm(), p.damping);
        let noise = (delta > 0.0).then(|| RobustMargin::new(&nb_bounds, u_bound));
        let s = (pick(&mut rng, act.mass), pick(&mut rng, act.damping));
        let d = disturbance(&mut rng, act.disturbance);
        let e = |rng: &mut Rng| Vec2::new(rng.uniform(-delta, delta), rng.uniform(-delta, delta));

        // A pair row.
        let q1 = rng.unit_vec() * rng.uniform(0.6, 1.5);
        let vj = rng.unit_vec() * rng.uniform(0.0, 1.5);
        let truth = NeighborObs {
            rel_position: q1,
            rel_velocity: vj - v,
            phase: 0.0,
            role: Role::Follower,
        };
        let seen = NeighborObs {
            rel_position: q1 + e(&mut rng),
            rel_velocity: truth.rel_velocity + e(&mut rng),
            ..truth
        };
        let kind = case % 3; // Eq. (13), a split share, a stopped neighbour.
        let (share, failed, w) = match kind {
            0 => (None, false, 1.0),
            1 => {
                let w = rng.uniform(0.0, 1.0);
                (Some(w), false, w)
            }
            _ => (None, true, 1.0),
        };
        let true_row = neighbor_half_plane(&truth, &p, share, failed);
        let mut row = neighbor_half_plane(&seen, &p, share, failed);
        if let Some(m) = &noise {
            row.b -= m.pair(&seen, &p, &row, w);
        }
        // The stopped neighbour coasts under its own scales, known only within the bounds.
        let sj = (pick(&mut rng, act.mass), pick(&mut rng, act.damping));
        let u_eff_j = if failed {
            effective(&p, Vec2::ZERO, Vec2::ZERO, vj, sj)
        } else {
            Vec2::ZERO
        };
        if failed {
            let rho = seen.rel_position.norm();
            let n = seen.rel_position / rho;
            let vj_seen = v + seen.rel_velocity;
            let err = noise.map_or(0.0, |m| {
                m.eps_velocity + (2.0 * m.eps_position / rho).min(2.0) * vj_seen.norm()
            });
            let nv = n.dot(vj_seen);
            row.b -= act.stopped_neighbor_margin(row.a.norm(), p.damping, [nv - err, nv + err]);
        }
        row.b -= act.row_margin(&row, v, p.damping);
        for u in admitted(&row, r) {
            let u_eff = effective(&p, u, d, v, s);
            // The noise margin's input bound covers the effective input.
            assert!(
                u_eff.norm() <= u_bound * (1.0 + 1e-12),
                "case {case}: ‖u_eff‖ > U"
            );
            // Robot i's part of the pair condition under the true plant (a stopped j: u_eff,j).
            let slack = true_row.b - true_row.a.dot(u_eff - u_eff_j);
            tight = tight.min(slack);
            checked += 1;
            assert!(
                slack >= -1e-9 * (1.0 + true_row.b.abs()),
                "pair kind {kind} case {case}: true condition violated by {slack}"
            );
        }

        // An obstacle row: a flat face at y = 0 or a circle, robot above it.
        let x = Vec2::new(rng.uniform(-1.0, 1.0), rng.uniform(0.45, 1.4));
        let o = if case % 2 == 0 {
            Obstacle::Segment {
                a: Vec2::new(-5.0, 0.0),
                b: Vec2::new(5.0, 0.0),
            }
        } else {
            Obstacle::Circle {
                center: Vec2::new(0.0, -0.5),
                radius: 0.5,
            }
        };
        let truth = ObstacleObs::from_surface(o.nearest(x), x);
        let pt = truth.rel_point + e(&mut rng);
        let seen = ObstacleObs {
            rel_point: pt,
            distance: pt.norm(),
            normal: -pt / pt.norm(),
            inv_rho: truth.inv_rho,
        };
        let true_row = obstacle_half_plane(&truth, v, &p, ObstacleCbf::Surface);
        let mut row = obstacle_half_plane(&seen, v, &p, ObstacleCbf::Surface);
        if let Some(m) = &noise {
            row.b -= m.obstacle(&seen, v, &p, &row, ObstacleCbf::Surface);
        }
        row.b -= act.row_margin(&row, v, p.damping);
        for u in admitted(&row, r) {
            let u_eff = effective(&p, u, d, v, s);
            let slack = true_row.b - true_row.a.dot(u_eff);
            checked += 1;
            assert!(
                slack >= -1e-9 * (1.0 + true_row.b.abs()),
                "obstacle case {case}: true condition violated by {slack}"
            );
            // And the row is the obstacle CBF condition of the true plant (finite differences).
            if case % 97 == 0 && delta == 0.0 {
                let a = true_accel(&p, u, d, v, s);
                let h = |x: Vec2, v: Vec2| {
                    obstacle_barrier(&ObstacleObs::from_surface(o.nearest(x), x), v, &p)
                };
                let dt = 1e-6;
                let hdot = (h(x + v * dt, v + a * dt) - h(x - v * dt, v - a * dt)) / (2.0 * dt);
                let cond = hdot + p.gamma * h(x, v);
                assert!(
                    (cond - slack).abs() < 1e-5 * (1.0 + cond.abs()),
                    "{cond} vs {slack}"
                );
            }
        }
    }
    assert!(checked > 100_000, "only {checked} inputs checked");
    // Not vacuous: the bound is nearly attained somewhere.
    assert!(tight < 1e-3, "the margin is never nearly tight: {tight}");
}

/// Without the margin the implication fails: a row admits an input whose true-plant condition
/// is violated — by the disturbance alone, and by a mass error alone.
#[test]
fn rows_without_the_actuation_margin_can_admit_unsafe_inputs() {
    let p = ModelParams::default();
    let mut rng = Rng(0x05EE_DAC7);
    let mut found = [false, false];
    for _ in 0..2000 {
        let q1 = rng.unit_vec() * rng.uniform(0.8, 1.5);
        let v = rng.unit_vec() * rng.uniform(0.0, 1.0);
        let nb = NeighborObs {
            rel_position: q1,
            rel_velocity: rng.unit_vec() * rng.uniform(0.0, 1.0) - v,
            phase: 0.0,
            role: Role::Follower,
        };
        let row = neighbor_half_plane(&nb, &p, None, false);
        for u in admitted(&row, 30.0) {
            let n = q1 / q1.norm();
            // A disturbance of 0.5 N per component pushing towards the neighbour.
            let d = Vec2::new(0.5 * n.x.signum(), 0.5 * n.y.signum());
            if row.b - row.a.dot(effective(&p, u, d, v, (1.0, 1.0))) < -1e-6 {
                found[0] = true;
            }
            // A robot 10 % lighter than the model: the same input accelerates it more.
            if row.b - row.a.dot(effective(&p, u, Vec2::ZERO, v, (0.9, 1.0))) < -1e-6 {
                found[1] = true;
            }
        }
    }
    assert_eq!(found, [true, true]);
}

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

fn with(s: &Scenario, settings: &[(&str, FaultValue)]) -> Scenario {
    let mut s = s.clone();
    for (k, v) in settings {
        s.faults.set(k, v.clone()).unwrap();
    }
    s
}

fn short(method: Method, seconds: f64) -> Scenario {
    let mut s = narrow_passage();
    s.method = method;
    s.duration = seconds;
    s
}

/// Actuation that is off (no disturbance, scales 1, with or without the margin) is exactly the
/// run without it; on, it changes the run, and the run does not depend on the thread count.
#[test]
fn actuation_off_changes_no_bit_and_on_is_thread_independent() {
    for method in [Method::Cbf, Method::CbfRobust, Method::Forces] {
        let s = short(method, 15.0);
        let base = metrics_bits(&Simulation::new(&s).unwrap().run(&mut ()));
        let off = with(
            &s,
            &[
                ("actuation.disturbance", FaultValue::Number(0.0)),
                ("actuation.mass_scale", FaultValue::Number(1.0)),
                ("actuation.margin", FaultValue::Bool(true)),
            ],
        );
        assert!(off.faults.is_off());
        let m = Simulation::new(&off).unwrap().run(&mut ());
        assert_eq!(metrics_bits(&m), base, "{method:?}");
        let on = with(
            &s,
            &[
                ("actuation.disturbance", FaultValue::Number(0.5)),
                ("actuation.mass_scale", FaultValue::List(vec![0.9, 1.1])),
                ("actuation.damping_scale", FaultValue::List(vec![0.9, 1.1])),
                ("actuation.margin", FaultValue::Bool(true)),
            ],
        );
        let one = Simulation::new(&on).unwrap().run(&mut ());
        assert_ne!(
            metrics_bits(&one),
            base,
            "{method:?}: actuation had no effect"
        );
        let mut sim = Simulation::new(&on).unwrap();
        sim.set_threads(2).unwrap();
        let two = sim.run(&mut ());
        assert_eq!(metrics_bits(&one), metrics_bits(&two), "{method:?}");
    }
}

/// Crowds of 4–12 robots (no obstacles) pushed together by nominal inputs of 40 N towards the
/// centroid, through the real step: under a 0.5 N disturbance and ±10 % mass and damping, with
/// the margin every run keeps r_s; without it some run breaks it.
#[test]
fn actuation_margin_keeps_r_s_in_a_dense_crowd() {
    let mut rng = Rng(0x0C20_DAC7);
    let (mut broke_without, mut worst_with) = (false, f64::INFINITY);
    for idx in 0..12 {
        let mut s = crowd(&mut rng, idx, Method::Cbf);
        s.seed = idx as u64;
        let n = s.robots.len();
        for margin in [true, false] {
            let t = with(
                &s,
                &[
                    ("actuation.disturbance", FaultValue::Number(0.5)),
                    ("actuation.mass_scale", FaultValue::List(vec![0.9, 1.1])),
                    ("actuation.damping_scale", FaultValue::List(vec![0.9, 1.1])),
                    ("actuation.margin", FaultValue::Bool(margin)),
                ],
            );
            let d = pressed(&t).min_pair_distance.value;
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
