//! One robot and obstacles under the obstacle CBF: driven into every shape of [`super::SHAPES`],
//! and pushed into a flat wall while sliding along it.

use super::*;

#[test]
fn one_robot_driven_into_obstacles_stays_clear() {
    let p = ModelParams {
        k_f: 0.0,
        k_p: 0.0,
        ..ModelParams::default()
    };
    let mut all = Vec::new();
    for (k, shape) in SHAPES.into_iter().enumerate() {
        let st = wall_family(
            0x0B57_0000 + k as u64,
            shape,
            250,
            &p,
            ObstacleCbf::Surface,
            Integrator::Zoh,
        );
        eprintln!(
            "{shape:?}: {} cases, CBF binding in {}, worst h_o = {:e}, min clearance {:.6} sampled / {:.6} between (r_so = {})",
            st.cases,
            st.binding_cases,
            st.worst_h,
            st.worst_clearance,
            st.worst_clearance_between,
            p.obstacle_safety_distance
        );
        let binding = (st.binding_cases, st.cases, 7);
        let approach = (st.worst_clearance, p.obstacle_safety_distance, "r_so");
        assert_not_vacuous(&format!("{shape:?}"), binding, approach);
        all.extend(st.failures.into_iter().map(|f| format!("{shape:?} {f}")));
    }
    assert!(
        all.is_empty(),
        "{} obstacle cases violate h_o >= -{H_TOL:e} or clearance >= r_so - {D_TOL:e}:\n{}",
        all.len(),
        all.iter().take(8).cloned().collect::<Vec<_>>().join("\n")
    );
}

/// A robot under a constant nominal input `u_hat` near `obstacles`; returns the smallest
/// clearance (sampled and between instants) and the smallest obstacle barrier.
fn constant_push(
    obstacles: &[Obstacle],
    x0: Vec2,
    v0: Vec2,
    u_hat: Vec2,
    p: &ModelParams,
    mode: ObstacleCbf,
) -> (f64, f64, f64) {
    let ctrl = follower_controller(*p, Method::Cbf, mode);
    let (sensor, disc, sub) = sensing(p, Integrator::Zoh);
    let (mut x, mut v) = (x0, v0);
    let (mut obs, mut rows) = (Observation::default(), Vec::new());
    let (mut min_c, mut min_c_between, mut min_h) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for _ in 0..STEPS {
        min_c = min_c.min(clearance(obstacles, x));
        min_h = min_h.min(obstacle_barrier(&nearest_obs(obstacles, x), v, p));
        let (xs, vs) = ([x], [v]);
        let snap = leaderless(&xs, &vs, &[0.0], obstacles);
        sensor.observe(&snap, 0, &mut obs);
        let d = ctrl.filter(&follower(x, v), &obs, u_hat, &mut rows);
        let (mut xb, mut vb) = (x, v);
        for _ in 0..SUB {
            (xb, vb) = sub.step(xb, vb, d.input);
            min_c_between = min_c_between.min(clearance(obstacles, xb));
        }
        (x, v) = disc.step(x, v, d.input);
    }
    (min_c, min_c_between, min_h)
}

/// Minimal reproducer of the one violation family found: sliding along a flat wall while
/// pushed into it. The `surface` reading (default) holds the robot at r_so; the `fixed-point`
/// reading adds `Tc ‖v_t‖²/d` to the row's offset although a flat wall has no curvature, and
/// lets the robot settle about 5 cm inside r_so (printed, not asserted: it is the documented
/// "cruder reading", not the default).
#[test]
fn sliding_along_a_flat_wall() {
    let p = ModelParams {
        k_f: 0.0,
        k_p: 0.0,
        ..ModelParams::default()
    };
    let wall = [Obstacle::Segment {
        a: Vec2::new(-100.0, 0.0),
        b: Vec2::new(100.0, 0.0),
    }];
    let (x0, v0, u_hat) = (
        Vec2::new(0.0, 1.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(38.0, -11.0),
    );
    let (c, cb, h) = constant_push(&wall, x0, v0, u_hat, &p, ObstacleCbf::Surface);
    eprintln!("flat wall, surface: min clearance {c:.9} / {cb:.9} between, min h_o {h:e}");
    assert!(
        h >= -H_TOL
            && c >= p.obstacle_safety_distance - D_TOL
            && cb >= p.obstacle_safety_distance - D_TOL
    );
    assert!(
        c < p.obstacle_safety_distance + 1e-3,
        "the push must press the robot onto r_so: {c}"
    );
    let (c, cb, h) = constant_push(&wall, x0, v0, u_hat, &p, ObstacleCbf::FixedPoint);
    eprintln!(
        "[info] flat wall, fixed-point: min clearance {c:.9} / {cb:.9} between, min h_o {h:e} (r_so = {})",
        p.obstacle_safety_distance
    );
}
