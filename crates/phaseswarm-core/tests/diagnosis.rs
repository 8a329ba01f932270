//! The failure diagnosis end to end, on runs whose outcome is known: the exact narrow passage.
//!
//! `cbf-cos` on the exact scene deadlocks at the gap with followers in front of the leader (the
//! paper's Fig. 4 situation, `stall_time` ≈ 27 s); `forces` and `cbf` reach the target and stay.

use phaseswarm_core::diagnosis::{Diagnosis, FailureMode};
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, RunMetrics, Simulation};

fn run(method: Method, hold: Option<f64>) -> (RunMetrics, Diagnosis) {
    let mut s = narrow_passage();
    s.method = method;
    if let Some(h) = hold {
        s.params.hold = h;
    }
    let mut sim = Simulation::new(&s).unwrap();
    assert!(sim.diagnosis().is_none(), "no diagnosis before the run");
    let m = sim.run(&mut ());
    (m, *sim.diagnosis().unwrap())
}

#[test]
fn exact_scene_cbf_cos_is_leader_encircled_at_the_gap() {
    let (m, d) = run(Method::CbfCos, None);
    assert!(m.success_time.is_none() && m.stall_time.is_some());
    assert_eq!(d.mode, FailureMode::LeaderEncircled);
    let f = d.facts;
    assert!(f.stalled() && !f.arrived_and_stayed && f.final_components == 1);
    // Followers ahead and the leader blocked in (nearly) every step of the last 10 s.
    assert!(f.window.followers_ahead_share() > 0.9, "{f:?}");
    assert!(f.window.leader_blocked_share() > 0.9, "{f:?}");
    // It is also at the gap: the narrowest chord near the swarm is the 2.5 m gap.
    assert!(f.near_constriction());
    assert!((f.constriction_width - 2.5).abs() < 0.05, "{f:?}");
    assert_eq!(d.hold_check_time, None);
}

#[test]
fn exact_scene_forces_and_cbf_arrive_and_stay() {
    for method in [Method::Forces, Method::Cbf] {
        let (m, d) = run(method, None);
        let t_s = m.success_time.expect("reaches the target");
        assert!(d.facts.arrived_and_stayed, "{method}: {d:?}");
        assert_eq!(d.mode, FailureMode::Reached, "{method}");
        assert_eq!(d.hold, 30.0);
        let check = d.hold_check_time.unwrap();
        assert!(
            (check - (t_s + 30.0)).abs() < 1e-9,
            "{method}: {check} vs {t_s}"
        );
        assert!(!d.facts.stalled());
    }
}

#[test]
fn a_hold_longer_than_the_rest_of_the_run_is_not_an_arrival() {
    // cbf reaches the target near t = 65 s of 200 s: a 140 s hold cannot be checked.
    let (m, d) = run(Method::Cbf, Some(140.0));
    assert!(m.success_time.unwrap() + 140.0 > 200.0);
    assert!(!d.facts.arrived_and_stayed);
    assert_eq!(d.hold_check_time, None);
    // In the target at the end, so not stalled: the run "timed out" for this criterion.
    assert_eq!(d.mode, FailureMode::TimeoutMoving);
    // Hold 0: the check is at the arrival itself.
    let (m, d) = run(Method::Cbf, Some(0.0));
    assert_eq!(d.hold_check_time, m.success_time);
    assert!(d.facts.arrived_and_stayed);
}

/// Stepping by hand with [`Simulation::step`] gives exactly what [`Simulation::run`] gives:
/// every metric, the diagnosis and every recorded row and frame.
#[test]
fn stepping_by_hand_matches_run() {
    use phaseswarm_core::{Recorder, StepOutcome};
    for method in [Method::CbfCos, Method::Cbf] {
        let mut s = narrow_passage();
        s.method = method;
        let mut by_run = Simulation::new(&s).unwrap();
        let mut rec_run = Recorder::new(true);
        let m_run = by_run.run(&mut rec_run);

        let mut by_hand = Simulation::new(&s).unwrap();
        let mut rec_hand = Recorder::new(true);
        let mut steps = 0;
        while by_hand.step(&mut rec_hand) == StepOutcome::Running {
            steps += 1;
            assert!(by_hand.diagnosis().is_none(), "no diagnosis while running");
            assert_eq!(by_hand.metrics().steps, by_hand.step_index());
        }
        assert_eq!(steps, s.steps(), "{method}");
        // Once finished, further steps change nothing.
        assert_eq!(by_hand.step(&mut rec_hand), StepOutcome::Finished);

        assert_eq!(by_hand.metrics(), &m_run, "{method}");
        assert_eq!(by_hand.metrics(), by_run.metrics(), "{method}");
        assert_eq!(by_hand.diagnosis(), by_run.diagnosis(), "{method}");
        assert!(by_hand.diagnosis().is_some());
        assert_eq!(rec_hand.series, rec_run.series, "{method}");
        assert_eq!(rec_hand.frames, rec_run.frames, "{method}");
        assert_eq!(by_hand.positions(), by_run.positions(), "{method}");
    }
    // The two methods end differently, so the comparison covers both diagnoses.
    let (_, cos) = run(Method::CbfCos, None);
    let (_, cbf) = run(Method::Cbf, None);
    assert_ne!(cos.mode, cbf.mode);
}
