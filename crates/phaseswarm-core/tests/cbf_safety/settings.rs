//! Cruder readings and other settings: where safety holds and where it breaks (measured values
//! printed with `--nocapture`; what the module docs of [`super`] say about them asserted).

use super::*;

/// The robot CBF stays safe with forward Euler and with γ up to 25 under ZOH, and breaks at
/// γ = 50 (a large γ·Tc overshoots the barrier between samples).
#[test]
fn pair_safety_under_other_integrators_and_gains() {
    let base = ModelParams {
        k_f: 0.0,
        k_p: 0.0,
        ..ModelParams::default()
    };
    for (integrator, gamma, safe) in [
        (Integrator::Euler, 4.0, true),
        (Integrator::Zoh, 12.5, true),
        (Integrator::Zoh, 25.0, true),
        (Integrator::Zoh, 50.0, false),
    ] {
        let p = ModelParams { gamma, ..base };
        let st = pair_family(0x5AFE_0003, 200, &p, integrator);
        eprintln!(
            "[info] pair {integrator:?} gamma={gamma}: worst h = {:e}, min distance {:.6} / {:.6} between, {} violating cases{}",
            st.worst_h,
            st.worst_dist,
            st.worst_dist_between,
            st.failures.len(),
            st.worst_h_case
                .filter(|_| st.worst_h < -H_TOL)
                .map(|c| format!("\n    worst: {}", c.reproducer(&p, integrator)))
                .unwrap_or_default()
        );
        let kept = st.worst_h >= -H_TOL;
        assert_eq!(
            kept, safe,
            "{integrator:?} gamma = {gamma}: worst h = {:e}",
            st.worst_h
        );
    }
}

/// The obstacle CBF: the `fixed-point` reading lets a robot into r_so at every shape (up to
/// about 5 cm at flat walls); the surface reading stays safe under forward Euler, and at γ = 25
/// breaks at flat faces by a few millimetres but not at a circle.
#[test]
fn obstacle_safety_under_other_readings_and_gains() {
    let base = ModelParams {
        k_f: 0.0,
        k_p: 0.0,
        ..ModelParams::default()
    };
    let r_so = base.obstacle_safety_distance;
    for (mode, integrator, gamma) in [
        (ObstacleCbf::FixedPoint, Integrator::Zoh, 4.0),
        (ObstacleCbf::Surface, Integrator::Euler, 4.0),
        (ObstacleCbf::Surface, Integrator::Zoh, 25.0),
    ] {
        let p = ModelParams { gamma, ..base };
        for shape in SHAPES {
            let st = wall_family(0x0B57_1000, shape, 100, &p, mode, integrator);
            eprintln!(
                "[info] {shape:?} {mode:?} {integrator:?} gamma={gamma}: worst h_o = {:e}, clearance {:.6} / {:.6} between, {} violating cases{}",
                st.worst_h,
                st.worst_clearance,
                st.worst_clearance_between,
                st.failures.len(),
                st.worst_h_case
                    .filter(|_| st.worst_h < -H_TOL)
                    .map(|c| format!("\n    worst: {}", c.reproducer(&p, mode, integrator)))
                    .unwrap_or_default()
            );
            let worst = st.worst_clearance.min(st.worst_clearance_between);
            let what = format!("{shape:?} {mode:?} {integrator:?} gamma = {gamma}: {worst}");
            match (mode, integrator) {
                (ObstacleCbf::FixedPoint, _) => {
                    assert!(worst < r_so - 1e-3 && worst > r_so - 0.06, "{what}")
                }
                (_, Integrator::Euler) => assert!(worst >= r_so - D_TOL, "{what}"),
                _ if matches!(shape, Shape::Circle) => assert!(worst >= r_so - D_TOL, "{what}"),
                _ => assert!(worst < r_so - D_TOL && worst > r_so - 5e-3, "{what}"),
            }
        }
    }
}
