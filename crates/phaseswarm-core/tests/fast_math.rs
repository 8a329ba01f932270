//! The opt-in fast maths (`Numerics::Fast`, docs/fast-math.md) at the level of a run: it reaches
//! both call sites (the spacing force's `exp`, Eq. 16's `atan2` in sensing), it is as
//! deterministic as the default (bit-identical for any thread count), and the default is
//! `exact`.

use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::sense::{Observation, SensorModel, Snapshot};
use phaseswarm_core::{Method, Numerics, Recorder, Scenario, Simulation, Vec2};

fn final_state(s: &Scenario, threads: usize) -> Vec<u64> {
    let mut sim = Simulation::new(s).unwrap();
    sim.set_threads(threads).unwrap();
    let m = sim.run(&mut Recorder::new(false));
    let mut bits = vec![
        m.min_pair_distance.value.to_bits(),
        m.final_center_distance.to_bits(),
    ];
    for (x, phase) in sim.positions().iter().zip(sim.phases()) {
        bits.extend([x.x.to_bits(), x.y.to_bits(), phase.to_bits()]);
    }
    bits
}

fn scenario(method: Method, numerics: Numerics) -> Scenario {
    let mut s = narrow_passage();
    s.method = method;
    s.numerics = numerics;
    s.duration = 20.0;
    s
}

#[test]
fn the_default_is_exact() {
    assert_eq!(narrow_passage().numerics, Numerics::Exact);
    assert_eq!(Numerics::default(), Numerics::Exact);
}

#[test]
fn fast_runs_differ_from_exact_and_are_deterministic_for_any_thread_count() {
    // `cbf`: no phase shift, so only the spacing force's exp differs; `cbf-cos` adds Eq. 16.
    for method in [Method::Cbf, Method::CbfCos] {
        let exact = final_state(&scenario(method, Numerics::Exact), 1);
        let fast = final_state(&scenario(method, Numerics::Fast), 1);
        assert_ne!(exact, fast, "{method}: fast numerics changed nothing");
        assert_eq!(fast, final_state(&scenario(method, Numerics::Fast), 1));
        assert_eq!(fast, final_state(&scenario(method, Numerics::Fast), 2));
        assert_eq!(exact, final_state(&scenario(method, Numerics::Exact), 2));
    }
}

#[test]
fn sensing_uses_the_sensor_models_numerics_for_eq16() {
    let heading = Vec2::new(0.6, 0.8);
    let observe = |follower: Vec2, numerics| {
        let positions = [Vec2::new(0.0, 0.0), follower];
        let (velocities, phases) = ([Vec2::ZERO; 2], [1.0, 0.0]);
        let world = Snapshot {
            positions: &positions,
            velocities: &velocities,
            phases: &phases,
            leader: 0,
            leader_heading: heading,
            obstacles: &[],
        };
        let sensor = SensorModel {
            visible_range: 2.0,
            phase_shift: Some(0.3),
            numerics,
        };
        let mut out = Observation::default();
        sensor.observe(&world, 1, &mut out);
        out.neighbors[0].phase
    };
    let mut differ = 0;
    for k in 0..500 {
        let a = k as f64 * 0.0125;
        let rel = Vec2::new(a.cos(), a.sin()) * 1.3;
        let (exact, fast) = (observe(rel, Numerics::Exact), observe(rel, Numerics::Fast));
        assert_eq!(
            exact,
            1.0 + 0.3 * heading.cross(rel).atan2(heading.dot(rel)).abs()
        );
        assert!((fast - exact).abs() <= 0.3 * phaseswarm_core::fastmath::ATAN2_MAX_ABS + 4.5e-16);
        differ += usize::from(fast != exact);
    }
    assert!(differ > 0, "the fast atan2 never reached sensing");
}
