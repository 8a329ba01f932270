//! Two robots under the robot CBF of Eq. (13): random safe starts pushed together (û the push
//! alone, and Table 1's forces with the push on top), and head-on at full speed and force.

use super::*;

/// û is exactly the push (k_F = k_P = 0): the most adversarial nominal input.
#[test]
fn two_robots_pushed_together_stay_safe() {
    let p = ModelParams {
        k_f: 0.0,
        k_p: 0.0,
        ..ModelParams::default()
    };
    let st = pair_family(0x5AFE_0001, 600, &p, Integrator::Zoh);
    assert_pair_family("pair, pure push", &st, &p);
}

/// Table 1's forces plus the push: û = f^P + f^F + push.
#[test]
fn two_robots_with_table1_forces_and_push_stay_safe() {
    let p = ModelParams::default();
    let st = pair_family(0x5AFE_0002, 400, &p, Integrator::Zoh);
    assert_pair_family("pair, Table 1 forces + push", &st, &p);
}

/// The hardest deterministic case: head-on at 1 m/s each, 40 N each, straight at each other,
/// from the closest safe start.
#[test]
fn head_on_at_full_speed_and_force() {
    let p = ModelParams {
        k_f: 0.0,
        k_p: 0.0,
        ..ModelParams::default()
    };
    for dist in [p.safety_distance + 0.05, 1.0, p.visible_range - 1e-9, 2.0] {
        let case = PairCase {
            x: [Vec2::new(-dist / 2.0, 0.0), Vec2::new(dist / 2.0, 0.0)],
            v: [Vec2::new(1.0, 0.0), Vec2::new(-1.0, 0.0)],
            push: [40.0, 40.0],
            angle: [0.0, 0.0],
        };
        let r = run_pair(&case, &p, Integrator::Zoh, STEPS);
        eprintln!("head-on from {dist}: {r:?}");
        assert!(
            r.min_h >= -H_TOL,
            "h = {:e}: {}",
            r.min_h,
            case.reproducer(&p, Integrator::Zoh)
        );
        assert!(r.min_dist_between >= p.safety_distance - D_TOL, "{r:?}");
        assert!(r.binding_steps > 0);
        // The pushes are kept up for 10 s: the pair must end pressed at (nearly) r_s.
        assert!(r.min_dist < p.safety_distance + 1e-3, "{r:?}");
    }
}
