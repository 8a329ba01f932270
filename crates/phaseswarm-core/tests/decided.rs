//! Runs that stop when their outcome is decided (`Scenario::stop_when_decided`): a run that
//! arrives and stays ends at the passing arrive-and-stay check with the verdict of the whole
//! duration, and is, up to that step, the same run as the one that goes on; a run that does not
//! arrive and stay is not stopped.
//!
//! The oracle of a decided run is the run of the same scenario whose duration ends at the
//! decided step: it simulates the same steps, makes the same check at its last step, and must
//! give the same metrics (but `termination`), diagnosis, fault report and recorded outputs.

use phaseswarm_core::diagnosis::{Diagnosis, FailureMode};
use phaseswarm_core::faults::FaultValue;
use phaseswarm_core::metrics::Termination;
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, Recorder, RunMetrics, Scenario, Simulation, StepOutcome};

struct Done {
    metrics: RunMetrics,
    diagnosis: Diagnosis,
    faults: Option<phaseswarm_core::sim::FaultReport>,
    rec: Recorder,
    sim: Simulation,
}

fn run(s: &Scenario) -> Done {
    let mut sim = Simulation::new(s).unwrap();
    let mut rec = Recorder::new(true);
    let metrics = sim.run(&mut rec);
    Done {
        metrics,
        diagnosis: *sim.diagnosis().expect("finished"),
        faults: sim.fault_report(),
        rec,
        sim,
    }
}

fn with_stop(s: &Scenario, stop: bool) -> Scenario {
    Scenario {
        stop_when_decided: stop,
        ..s.clone()
    }
}

/// The decided run of `s` against its full run and against the run that ends at its step by
/// duration; returns the decided step.
fn check_decided(s: &Scenario) -> usize {
    let full = run(&with_stop(s, false));
    let decided = run(&with_stop(s, true));
    let tc = s.params.control_period;
    // The verdict of the whole duration: arrived and stayed, checked at the same time.
    assert!(full.diagnosis.facts.arrived_and_stayed, "{}", s.name);
    assert_eq!(full.diagnosis.mode, FailureMode::Reached);
    assert_eq!(decided.diagnosis.mode, FailureMode::Reached);
    assert!(decided.diagnosis.facts.arrived_and_stayed);
    let check = full.diagnosis.hold_check_time.expect("checked");
    assert_eq!(decided.diagnosis.hold_check_time, Some(check));
    let k = decided.metrics.steps;
    assert_eq!(k, (check / tc).round() as usize);
    assert!(k < s.steps(), "stopped before the duration");
    assert_eq!(
        decided.metrics.termination,
        Termination::Decided { t: k as f64 * tc }
    );
    assert_eq!(decided.metrics.termination.ended(), "decided");
    assert_eq!(full.metrics.termination.ended(), "duration");
    assert_eq!(decided.metrics.success_time, full.metrics.success_time);
    // Measures over fewer steps: never below the full run's minima, never above its counts.
    assert!(decided.metrics.min_pair_distance.value >= full.metrics.min_pair_distance.value);
    assert!(
        decided.metrics.min_obstacle_clearance.value >= full.metrics.min_obstacle_clearance.value
    );
    assert!(decided.metrics.qp_relaxed_count <= full.metrics.qp_relaxed_count);

    // Identical trajectories up to the stop step: every frame the decided run recorded before
    // its last is the full run's, bit for bit; its last is the state at step k, the full run's
    // state after k steps by hand.
    let n = decided.rec.frames.len();
    assert_eq!(decided.rec.frames[..n - 1], full.rec.frames[..n - 1]);
    assert_eq!(decided.rec.series[..n - 1], full.rec.series[..n - 1]);
    let last = &decided.rec.frames[n - 1];
    assert_eq!(last.step, k, "the stop step is recorded");
    let mut by_hand = Simulation::new(&with_stop(s, false)).unwrap();
    for _ in 0..k {
        assert_eq!(by_hand.step(&mut ()), StepOutcome::Running);
    }
    assert_eq!(by_hand.positions(), decided.sim.positions());
    assert_eq!(by_hand.velocities(), decided.sim.velocities());
    assert_eq!(by_hand.phases(), decided.sim.phases());
    let xs: Vec<_> = last.robots.iter().map(|r| r.position).collect();
    assert_eq!(xs, by_hand.positions());
    // Stepping the decided run by hand finishes at the same step, with the same metrics.
    let mut stepped = Simulation::new(&with_stop(s, true)).unwrap();
    let mut steps = 0;
    while stepped.step(&mut ()) == StepOutcome::Running {
        steps += 1;
    }
    assert_eq!(steps, k);
    assert_eq!(stepped.metrics(), &decided.metrics);
    assert_eq!(
        stepped.step(&mut ()),
        StepOutcome::Finished,
        "finished stays finished"
    );

    // The oracle: the run whose duration ends at step k, everything equal but `termination`.
    let cut = run(&Scenario {
        duration: k as f64 * tc,
        ..with_stop(s, false)
    });
    assert_eq!(cut.metrics.steps, k);
    assert_eq!(
        RunMetrics {
            termination: Termination::Completed,
            ..decided.metrics.clone()
        },
        cut.metrics
    );
    assert_eq!(decided.diagnosis, cut.diagnosis);
    assert_eq!(decided.faults, cut.faults);
    assert_eq!(decided.rec.frames, cut.rec.frames);
    assert_eq!(decided.rec.series, cut.rec.series);
    k
}

/// Not stopped: the decided option changes nothing, bit for bit.
fn check_not_stopped(s: &Scenario) {
    let full = run(&with_stop(s, false));
    let decided = run(&with_stop(s, true));
    assert!(!decided.diagnosis.facts.arrived_and_stayed, "{}", s.name);
    assert_eq!(decided.metrics.termination, Termination::Completed);
    assert_eq!(decided.metrics.steps, s.steps());
    assert_eq!(decided.metrics, full.metrics);
    assert_eq!(decided.diagnosis, full.diagnosis);
    assert_eq!(decided.faults, full.faults);
    assert_eq!(decided.rec.frames, full.rec.frames);
}

fn passage(method: Method) -> Scenario {
    Scenario {
        method,
        ..narrow_passage()
    }
}

#[test]
fn a_run_that_arrives_and_stays_stops_at_its_check_with_the_same_verdict() {
    // `cbf` on the exact scene arrives (64.94 s) and stays: checked at 94.94 s of 200.
    let k = check_decided(&passage(Method::Cbf));
    assert!(k < narrow_passage().steps() / 2, "{k}");
    // A robust method, and a run with fault models (their report ends with the run).
    check_decided(&passage(Method::CbfRobust));
    let mut lossy = passage(Method::CbfRobust);
    lossy
        .faults
        .set("messages.loss", FaultValue::Number(0.05))
        .unwrap();
    lossy
        .faults
        .set("noise.model", FaultValue::Text("uniform".into()))
        .unwrap();
    lossy
        .faults
        .set("noise.position", FaultValue::Number(0.01))
        .unwrap();
    lossy.name = "narrow-passage with loss and noise".into();
    check_decided(&lossy);
}

#[test]
fn a_run_that_does_not_arrive_and_stay_is_not_stopped() {
    // `cbf-cos` on the exact scene is encircled and never reaches the target.
    let encircled = passage(Method::CbfCos);
    check_not_stopped(&encircled);
    // `cbf` reaches the target at 64.94 s, but the check (30 s later) falls after a 90 s
    // duration: not decided, run to the end.
    let late = Scenario {
        duration: 90.0,
        ..passage(Method::Cbf)
    };
    check_not_stopped(&late);
    assert!(run(&late).metrics.success_time.is_some());
}
