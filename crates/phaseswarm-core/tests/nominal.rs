//! `Simulation::step_with_nominal`: the caller's nominal input through every robot's CBF-QP.

use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, NominalError, Recorder, Scenario, Simulation, StepOutcome, Vec2};

/// Eq. (14)'s own nominal inputs, handed back as the caller's, reproduce the plain step bit
/// for bit (the paper's methods; `cbf-perturb`'s noise is part of the nominal input).
#[test]
fn own_nominal_inputs_reproduce_the_plain_step() {
    for method in [Method::CbfCos, Method::Cbf, Method::CbfPerturb] {
        let mut s = narrow_passage();
        s.method = method;
        s.duration = 20.0;
        let mut plain = Simulation::new(&s).unwrap();
        let mut byo = Simulation::new(&s).unwrap();
        let (mut rec_plain, mut rec_byo) = (Recorder::new(true), Recorder::new(true));
        loop {
            // Step a copy to learn this step's Eq. (14) inputs, then hand them to `byo`.
            let mut probe = plain.clone();
            probe.step(&mut ());
            let u_hat: Vec<Vec2> = probe.decisions().iter().map(|d| d.nominal).collect();
            let a = plain.step(&mut rec_plain);
            let b = byo.step_with_nominal(&u_hat, &mut rec_byo).unwrap();
            assert_eq!(a, b);
            assert_eq!(plain.positions(), byo.positions(), "{method}");
            assert_eq!(plain.decisions(), byo.decisions(), "{method}");
            if a == StepOutcome::Finished {
                break;
            }
        }
        assert_eq!(plain.metrics(), byo.metrics(), "{method}");
        assert_eq!(rec_plain.series, rec_byo.series, "{method}");
    }
}

/// A crowd driven hard to one point keeps r_s: the filter, not the nominal input, decides.
#[test]
fn an_adversarial_nominal_input_keeps_the_safety_distance() {
    for method in [Method::Cbf, Method::CbfRobust, Method::Forces] {
        let mut s: Scenario = narrow_passage();
        s.method = method;
        s.duration = 30.0;
        let r_s = s.params.safety_distance;
        let mut sim = Simulation::new(&s).unwrap();
        let goal = Vec2::new(4.0, 8.0);
        let mut min = f64::INFINITY;
        while sim.step_index() < 3000 {
            let u: Vec<Vec2> = sim.positions().iter().map(|x| (goal - *x) * 50.0).collect();
            let out = sim.step_with_nominal(&u, &mut ()).unwrap();
            min = min.min(phaseswarm_core::metrics::min_pair_distance(sim.positions()));
            if out == StepOutcome::Finished {
                break;
            }
        }
        if method == Method::Forces {
            // No filter: the same input packs robots closer than r_s.
            assert!(min < r_s - 1e-3, "forces: {min}");
        } else {
            assert!(min >= r_s - 1e-6, "{method}: {min} < {r_s}");
            assert!(sim.decisions().iter().any(|d| d.input != d.nominal));
        }
    }
}

/// Wrong length or a NaN: an error naming the problem, and the state does not move.
#[test]
fn bad_nominal_inputs_are_errors() {
    let s = narrow_passage();
    let n = s.robots.len();
    let mut sim = Simulation::new(&s).unwrap();
    let err = sim
        .step_with_nominal(&vec![Vec2::ZERO; n - 1], &mut ())
        .unwrap_err();
    assert_eq!(
        err,
        NominalError::Length {
            expected: n,
            got: n - 1
        }
    );
    assert!(err.to_string().contains(&n.to_string()));
    let mut u = vec![Vec2::ZERO; n];
    u[3] = Vec2::new(f64::NAN, 0.0);
    let err = sim.step_with_nominal(&u, &mut ()).unwrap_err();
    assert!(
        matches!(err, NominalError::NonFinite { robot: 3, .. }),
        "{err}"
    );
    assert_eq!(sim.step_index(), 0);
    assert_eq!(sim.positions(), s.robots.as_slice());
    // An empty slice is the plain step.
    assert_eq!(
        sim.step_with_nominal(&[], &mut ()).unwrap(),
        StepOutcome::Running
    );
    assert_eq!(sim.step_index(), 1);
}
