//! The one discrete-time violation found: contact while sliding.

use super::*;

/// Two robots exactly at r_s (h = 0, ρ̇ = 0), sliding past each other at relative speed `vt`,
/// each pushed at the other with 40 N.
fn pressed_sliding_pair(vt: f64) -> PairCase {
    let d = ModelParams::default().safety_distance;
    PairCase {
        x: [Vec2::new(-d / 2.0, 0.0), Vec2::new(d / 2.0, 0.0)],
        v: [Vec2::new(0.0, -vt / 2.0), Vec2::new(0.0, vt / 2.0)],
        push: [40.0, 40.0],
        angle: [0.0, 0.0],
    }
}

/// The sampling error of the CBF at a sliding contact, measured and bounded.
///
/// At a contact (`h = 0`, `ρ̇ = 0`), Eq. (13) lets the pair's inputs cancel exactly the
/// centripetal term `Tc ‖q₂⊥‖²/ρ` of `L_f h`: `ḣ(t_k) = 0`. Under the zero-order hold that input
/// is kept for a whole period while the pair turns (and damping slows the sliding), so the
/// balance is lost within the period and `h` ends negative: the continuous-time condition holds
/// at every sampling instant, the set `h ≥ 0` is still not invariant. Measured: the distance
/// falls to `r_s − c v_t² Tc² / r_s` two steps after contact, with `c ≈ 0.39` for Table 1
/// (`0.24 … 0.44` over the m, η, Tc below), i.e. 0.2 mm at `v_t = 1 m/s`, and recovers
/// afterwards. The same happens against a circle (curvature `1/(d + R)`), not against flat
/// walls (no curvature term). In the narrow passage it shows up as ~1e-7 m (see `claims.rs`).
///
/// Asserted: the violation never exceeds `½ v_t² Tc² / ρ` (it is a second-order sampling error
/// that does not accumulate), and the pair ends at or beyond r_s.
#[test]
fn sliding_contact_sampling_error_is_second_order_and_bounded() {
    let base = ModelParams {
        k_f: 0.0,
        k_p: 0.0,
        ..ModelParams::default()
    };
    for (tc, eta, m) in [
        (0.02, 20.0, 1.0),
        (0.01, 20.0, 1.0),
        (0.04, 20.0, 1.0),
        (0.02, 5.0, 1.0),
        (0.02, 20.0, 2.0),
    ] {
        let p = ModelParams {
            control_period: tc,
            damping: eta,
            mass: m,
            ..base
        };
        for vt in [0.1, 1.0, 2.0] {
            let case = pressed_sliding_pair(vt);
            let r = run_pair(&case, &p, Integrator::Zoh, STEPS);
            let scale = vt * vt * tc * tc / p.safety_distance;
            let violation = p.safety_distance - r.min_dist.min(r.min_dist_between);
            eprintln!(
                "[info] sliding contact, Tc = {tc}, η = {eta}, m = {m}, v_t = {vt}: min h = {:e}, distance r_s − {violation:e} (= {:.3} v_t² Tc²/r_s)",
                r.min_h,
                violation / scale
            );
            assert!(
                violation <= 0.5 * scale,
                "{}: violation {violation:e} > ½ v_t² Tc²/r_s",
                case.reproducer(&p, Integrator::Zoh)
            );
            assert!(r.binding_steps > 0 && r.relaxed_steps == 0);
            assert!(
                r.final_dist >= p.safety_distance - 1e-12,
                "the pair does not recover: {r:?}"
            );
        }
    }
    // Against a circle of radius 0.7, pressed at r_so and sliding.
    let p = base;
    for vt in [0.1, 1.0, 2.0] {
        let case = WallCase {
            shape: Shape::Circle,
            x: Vec2::new(0.0, 0.7 + p.obstacle_safety_distance),
            v: Vec2::new(vt, 0.0),
            push: 40.0,
            angle: 0.0,
        };
        let r = run_wall(&case, &p, ObstacleCbf::Surface, Integrator::Zoh, STEPS);
        let scale = vt * vt * p.control_period.powi(2) / (0.7 + p.obstacle_safety_distance);
        let violation = p.obstacle_safety_distance - r.min_clearance.min(r.min_clearance_between);
        eprintln!(
            "[info] sliding contact on a circle, v_t = {vt}: min h_o = {:e}, clearance r_so − {violation:e} (= {:.3} v_t² Tc²/ρ)",
            r.min_h,
            violation / scale
        );
        assert!(
            violation <= 0.5 * scale,
            "{}: violation {violation:e}",
            case.reproducer(&p, ObstacleCbf::Surface, Integrator::Zoh)
        );
    }
    // Flat walls have no curvature term: no violation.
    for (shape, x, v) in [
        (Shape::Segment, Vec2::new(0.0, 0.4), Vec2::new(2.0, 0.0)),
        (Shape::Rect, Vec2::new(1.4, 0.0), Vec2::new(0.0, 2.0)),
    ] {
        let case = WallCase {
            shape,
            x,
            v,
            push: 40.0,
            angle: 0.0,
        };
        let r = run_wall(&case, &p, ObstacleCbf::Surface, Integrator::Zoh, STEPS);
        assert!(
            r.min_h >= -H_TOL && r.min_clearance_between >= p.obstacle_safety_distance - D_TOL,
            "{shape:?}: {r:?}"
        );
    }
}

/// The strict claim at a sliding contact, for the robust methods: their sampled-data rows
/// (`phaseswarm_core::sampled`) keep the true distance at or above r_s (indeed r_s +
/// `safety_margin`, here 0) at every sampling instant and between them (ten sub-instants per period),
/// pressed together with 40 N each while sliding at tangential speeds up to 1 m/s (2 m/s too),
/// pair against pair and robot against a circle. The paper's `cbf` at the same contact loses
/// `0.4 v_t² Tc²/r_s` (the test above).
#[test]
fn sliding_contact_keeps_r_s() {
    // Without the `safety_margin` buffer: the guarantee is the sampled-data rows' alone.
    let p = ModelParams {
        k_f: 0.0,
        k_p: 0.0,
        safety_margin: 0.0,
        ..ModelParams::default()
    };
    for method in [Method::CbfRhr, Method::CbfYield, Method::CbfRobust] {
        for vt in [0.1, 0.25, 0.5, 0.75, 1.0, 2.0] {
            let case = pressed_sliding_pair(vt);
            let r = run_pair_method(&case, &p, Integrator::Zoh, STEPS, method);
            assert!(
                r.binding_steps > 0,
                "{method:?} v_t {vt}: the CBF never binds"
            );
            assert_eq!(r.relaxed_steps, 0, "{method:?} v_t {vt}");
            assert!(
                r.min_dist >= p.safety_distance && r.min_dist_between >= p.safety_distance,
                "{method:?} v_t {vt}: {r:?}"
            );
            let wall = WallCase {
                shape: Shape::Circle,
                x: Vec2::new(0.0, 0.7 + p.obstacle_safety_distance + p.safety_margin),
                v: Vec2::new(vt, 0.0),
                push: 40.0,
                angle: 0.0,
            };
            let w = run_wall_method(
                &wall,
                &p,
                ObstacleCbf::Surface,
                Integrator::Zoh,
                STEPS,
                method,
            );
            assert!(
                w.binding_steps > 0,
                "{method:?} v_t {vt}: the wall row never binds"
            );
            assert!(
                w.min_clearance >= p.obstacle_safety_distance
                    && w.min_clearance_between >= p.obstacle_safety_distance,
                "{method:?} v_t {vt} on a circle: {w:?}"
            );
        }
    }
}
