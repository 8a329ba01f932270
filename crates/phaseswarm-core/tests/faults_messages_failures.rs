//! Phase messages and robot failures (`[faults.messages]`, `[faults.failures]`): exact checks
//! of what each robot uses, against the recorded phases and an independent recomputation of
//! the loss hash sequence; failed robots avoided, at rest, removed; determinism.

use phaseswarm_core::faults::messages::is_lost;
use phaseswarm_core::faults::{FailureFaults, FailureKind, FaultReport, Faults, MessageFaults};
use phaseswarm_core::observation::Observation;
use phaseswarm_core::oscillator::observed_leader_phase;
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, QpTag, Scenario, Simulation, StepOutcome, Vec2};

fn scenario(method: Method, duration: f64) -> Scenario {
    Scenario {
        method,
        duration,
        seed: 5,
        ..narrow_passage()
    }
}

fn with_faults(s: &Scenario, messages: MessageFaults, failures: FailureFaults) -> Scenario {
    Scenario {
        faults: Faults {
            messages,
            failures,
            ..Faults::default()
        },
        ..s.clone()
    }
}

fn sim_with(s: &Scenario, m: MessageFaults, f: FailureFaults) -> Simulation {
    Simulation::new(&with_faults(s, m, f)).expect("valid scenario")
}

/// The robot at relative position `rel` from robot `i` (exact: relative positions are computed
/// the same way by sensing).
fn who(sim: &Simulation, i: usize, rel: Vec2) -> usize {
    let x = sim.positions();
    (0..x.len())
        .find(|&j| j != i && x[j] - x[i] == rel)
        .expect("a neighbour is a robot")
}

/// What every robot uses for every neighbour, step by step, compared with `expect(step, i, j)`
/// (`None`: unknown); returns how many (known, unknown) phases were checked.
fn check_phases(
    sim: &mut Simulation,
    steps: usize,
    mut expect: impl FnMut(&Simulation, &[Vec<f64>], usize, usize, usize) -> Option<f64>,
) -> (usize, usize) {
    let mut history: Vec<Vec<f64>> = Vec::new();
    let mut obs = Observation::default();
    let (mut known, mut unknown) = (0, 0);
    for s in 0..steps {
        history.push(sim.phases().to_vec());
        for i in 0..sim.positions().len() {
            sim.observe_with_faults(i, &mut obs);
            for nb in &obs.neighbors {
                let j = who(sim, i, nb.rel_position);
                match expect(sim, &history, s, i, j) {
                    Some(phase) => {
                        assert_eq!(
                            nb.phase.to_bits(),
                            phase.to_bits(),
                            "step {s}, {i} sees {j}"
                        );
                        known += 1;
                    }
                    None => {
                        assert!(nb.phase.is_nan(), "step {s}, {i} sees {j}: {}", nb.phase);
                        unknown += 1;
                    }
                }
            }
        }
        assert_eq!(sim.step(&mut ()), StepOutcome::Running);
    }
    (known, unknown)
}

fn messages(loss: f64, delay: usize, timeout: usize, predict: bool) -> MessageFaults {
    MessageFaults {
        loss,
        delay,
        timeout,
        predict: Some(predict),
    }
}

/// Independently of the simulator: the newest sending step whose message `j → i` is not lost,
/// at least `delay` and at most `timeout` periods before `step`.
fn newest_sent(seed: u64, m: &MessageFaults, step: usize, i: usize, j: usize) -> Option<usize> {
    (0..=step)
        .rev()
        .filter(|&t| step - t >= m.delay && step - t <= m.timeout)
        .find(|&t| !is_lost(seed, t, i, j, m.loss))
}

/// The phase `i` perceives for `j` when it has `phase` for it: Eq. (16)'s shift on the leader
/// under `cbf-cos`, added on reception with the current geometry.
fn perceived(sim: &Simulation, s: &Scenario, i: usize, j: usize, phase: f64) -> f64 {
    if s.method == Method::CbfCos && j == s.leader {
        let rel = sim.positions()[j] - sim.positions()[i];
        observed_leader_phase(phase, s.params.phase_shift, sim.leader_heading(), -rel)
    } else {
        phase
    }
}

#[test]
fn with_delay_k_robot_i_uses_phi_j_of_s_minus_k() {
    for (method, k) in [(Method::Cbf, 5), (Method::CbfCos, 3), (Method::Cbf, 1)] {
        let s = scenario(method, 60.0);
        let m = MessageFaults {
            delay: k,
            ..MessageFaults::default()
        };
        let mut sim = sim_with(&s, m, FailureFaults::default());
        let (known, unknown) = check_phases(&mut sim, 400, |sim, hist, step, i, j| {
            let sent = step.checked_sub(k)?;
            Some(perceived(sim, &s, i, j, hist[sent][j]))
        });
        // Never heard of in the first k steps; known from then on.
        assert!(known > 1000 && unknown > 0, "{known} {unknown}");
        let r = sim.fault_report().expect("messages are active");
        assert_eq!(r.messages_lost, 0);
        assert_eq!(r.phase_age_max, k as u64);
    }
}

#[test]
fn prediction_advances_a_phase_by_its_natural_frequency_over_its_age() {
    let s = scenario(Method::CbfCos, 60.0);
    let m = messages(0.4, 3, 10, true);
    let mut sim = sim_with(&s, m, FailureFaults::default());
    let (p, tc) = (s.params, s.params.control_period);
    let (known, _) = check_phases(&mut sim, 300, |sim, hist, step, i, j| {
        let sent = newest_sent(s.seed, &m, step, i, j)?;
        let omega = if j == s.leader {
            p.omega_0 + p.omega_l
        } else {
            p.omega_0
        };
        let phase = hist[sent][j] + omega * (tc * (step - sent) as f64);
        Some(perceived(sim, &s, i, j, phase))
    });
    assert!(known > 1000, "{known}");
}

#[test]
fn lost_messages_age_exactly_and_time_out() {
    let s = scenario(Method::Cbf, 60.0);
    let m = messages(0.5, 2, 6, false);
    let mut sim = sim_with(&s, m, FailureFaults::default());
    let seed = s.seed;
    let mut ages = Vec::new();
    let (known, unknown) = check_phases(&mut sim, 400, |_, hist, step, i, j| {
        let sent = newest_sent(seed, &m, step, i, j)?;
        ages.push(step - sent);
        Some(hist[sent][j])
    });
    // Some phases timed out (0.5^5 of them, about 3 %), most are known.
    assert!(unknown > 20 && known > 20 * unknown, "{known} {unknown}");
    let r = sim.fault_report().unwrap();
    assert_eq!(r.phase_age_max, *ages.iter().max().unwrap() as u64);
    let mean = ages.iter().sum::<usize>() as f64 / ages.len() as f64;
    // The report counts the decisions' phases: the same pairs and the same sequence.
    assert_eq!(r.phase_age_mean, Some(mean));
    let lost = r.message_loss_fraction.unwrap();
    assert!((0.45..0.55).contains(&lost), "{lost}");
}

#[test]
fn all_messages_lost_every_phase_unknown_and_r_s_kept() {
    for method in [Method::Cbf, Method::CbfCos] {
        let s = scenario(method, 120.0);
        let m = MessageFaults {
            loss: 1.0,
            ..MessageFaults::default()
        };
        let mut sim = sim_with(&s, m, FailureFaults::default());
        let mut obs = Observation::default();
        for _ in 0..50 {
            for i in 0..s.robots.len() {
                sim.observe_with_faults(i, &mut obs);
                assert!(obs.neighbors.iter().all(|n| n.phase.is_nan()));
            }
            sim.step(&mut ());
        }
        let metrics = sim.run(&mut ());
        let r = sim.fault_report().unwrap();
        assert_eq!(r.phase_unknown_fraction, Some(1.0));
        assert_eq!(r.phase_age_mean, None);
        assert_eq!(r.messages_lost, r.messages_due);
        // No phase: Eq. (8) is Ω_i for everyone; the CBF keeps r_s without phases.
        assert!(
            metrics.min_pair_distance.value >= s.params.safety_distance - 1e-6,
            "{method:?}: {}",
            metrics.min_pair_distance.value
        );
        let followers: Vec<f64> = (1..s.robots.len()).map(|j| sim.phases()[j]).collect();
        assert!(followers.windows(2).all(|w| w[0] == w[1]));
    }
}

#[test]
fn off_is_no_runtime() {
    let s = scenario(Method::CbfCos, 10.0);
    let m = MessageFaults {
        timeout: 3,
        ..MessageFaults::default()
    };
    let sim = sim_with(&s, m, FailureFaults::default());
    assert!(sim.fault_report().is_none());
    // Bad values are errors naming the key.
    let bad = MessageFaults {
        loss: -0.1,
        ..MessageFaults::default()
    };
    let e = Simulation::new(&with_faults(&s, bad, FailureFaults::default())).unwrap_err();
    assert_eq!(e.key, "faults.messages.loss");
    let bad = FailureFaults {
        robots: vec![99],
        time: Some(1.0),
        ..FailureFaults::default()
    };
    let e = Simulation::new(&with_faults(&s, MessageFaults::default(), bad)).unwrap_err();
    assert_eq!(e.key, "faults.failures.robots[0]");
    assert!(e.reason.contains("no robot 99"), "{}", e.reason);
}

/// The robots nearest the gap at the start: the rest of the swarm must pass them.
fn front_robots(s: &Scenario, k: usize) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..s.robots.len()).filter(|&j| j != s.leader).collect();
    idx.sort_by(|&a, &b| {
        let d = |j: usize| s.robots[j].distance(Vec2::new(7.5, 8.0));
        d(a).total_cmp(&d(b))
    });
    idx.truncate(k);
    idx
}

#[test]
fn stopped_robots_are_avoided_reach_rest_and_stay() {
    let s = scenario(Method::CbfCos, 150.0);
    let stopped = front_robots(&s, 3);
    let f = FailureFaults {
        mode: FailureKind::Stop,
        time: Some(10.0),
        robots: stopped.clone(),
        ..FailureFaults::default()
    };
    let mut sim = sim_with(&s, MessageFaults::default(), f);
    let fail_step = (10.0 / s.params.control_period).round() as usize;
    let r_s = s.params.safety_distance;
    let (mut closest, mut rest_at) = (f64::INFINITY, None::<Vec<Vec2>>);
    loop {
        let k = sim.step_index();
        let x = sim.positions().to_vec();
        for &j in &stopped {
            for (i, xi) in x.iter().enumerate() {
                if i != j && !stopped.contains(&i) {
                    let d = xi.distance(x[j]);
                    assert!(d >= r_s - 1e-6, "step {k}: {i} at {d} from stopped {j}");
                    if k > fail_step {
                        closest = closest.min(d);
                    }
                }
            }
        }
        if k >= fail_step + 100 {
            // Rest 2 s after the failure, and no motion after that.
            let here: Vec<Vec2> = stopped.iter().map(|&j| x[j]).collect();
            for &j in &stopped {
                assert!(sim.velocities()[j].norm() < 1e-8, "{j} still moving");
            }
            match &rest_at {
                None => rest_at = Some(here),
                Some(r) => {
                    for (a, b) in r.iter().zip(&here) {
                        assert!(a.distance(*b) < 1e-9, "a stopped robot moved");
                    }
                }
            }
        }
        if sim.step(&mut ()) == StepOutcome::Finished {
            break;
        }
        if k + 1 == fail_step {
            // The decisions of step k were normal; from the failure step on, `failed`.
            assert!(
                stopped
                    .iter()
                    .all(|&j| sim.decisions()[j].qp != QpTag::Failed)
            );
        }
        if k == fail_step {
            assert!(
                stopped
                    .iter()
                    .all(|&j| sim.decisions()[j].qp == QpTag::Failed)
            );
        }
    }
    // The swarm did pass close by them.
    assert!(closest < 1.0, "closest healthy robot {closest}");
    let r = sim.fault_report().unwrap();
    assert_eq!(r.robots_failed, 3);
    assert_eq!(r.first_failure_time, Some(10.0));
    assert_eq!(r.leader_failed_time, None);
}

#[test]
fn vanished_robots_leave_every_observation() {
    let s = scenario(Method::Cbf, 40.0);
    let f = FailureFaults {
        mode: FailureKind::Vanish,
        time: Some(2.0),
        count: 3,
        leader: true,
        ..FailureFaults::default()
    };
    let mut sim = sim_with(&s, MessageFaults::default(), f);
    let fail_step = 100;
    let mut obs = Observation::default();
    let mut gone = Vec::new();
    loop {
        let k = sim.step_index();
        if k > fail_step && k % 25 == 0 {
            for i in 0..s.robots.len() {
                sim.observe_with_faults(i, &mut obs);
                if gone.contains(&i) {
                    assert!(obs.neighbors.is_empty() && obs.obstacles.is_empty());
                    continue;
                }
                for nb in &obs.neighbors {
                    assert!(!gone.contains(&who(&sim, i, nb.rel_position)));
                }
                assert!(obs.leader_heading.is_none(), "the leader vanished");
            }
        }
        if sim.step(&mut ()) == StepOutcome::Finished {
            break;
        }
        if k == fail_step {
            gone = (0..s.robots.len())
                .filter(|&j| sim.decisions()[j].qp == QpTag::Failed)
                .collect();
            assert_eq!(gone.len(), 4);
        }
    }
    let r = sim.fault_report().unwrap();
    assert_eq!(r.robots_failed, 4);
    assert_eq!(r.leader_failed_time, Some(2.0));
}

/// A whole run with `threads` threads: the final positions and phases (bits), the metrics and
/// the fault report.
fn run_bits(
    s: &Scenario,
    m: MessageFaults,
    f: FailureFaults,
    threads: usize,
) -> (Vec<u64>, phaseswarm_core::RunMetrics, FaultReport) {
    let mut sim = sim_with(s, m, f);
    sim.set_threads(threads).unwrap();
    let metrics = sim.run(&mut ());
    let bits: Vec<u64> = sim
        .positions()
        .iter()
        .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
        .chain(sim.phases().iter().map(|p| p.to_bits()))
        .collect();
    (bits, metrics, sim.fault_report().unwrap())
}

#[test]
fn failures_are_seeded_and_thread_count_independent() {
    let run = |seed: u64, threads: usize| {
        let s = Scenario {
            seed,
            ..scenario(Method::CbfCos, 40.0)
        };
        let f = FailureFaults {
            mode: FailureKind::Stop,
            rate: 0.05,
            ..FailureFaults::default()
        };
        run_bits(&s, messages(0.3, 2, 20, true), f, threads)
    };
    let a = run(3, 1);
    assert!(a.2.robots_failed > 0);
    assert_eq!(a, run(3, 2));
    assert_eq!(a, run(3, 1));
    assert_ne!(a.0, run(4, 1).0);
}

/// A swarm sensed through the neighbour grid (more than `sense::BRUTE_FORCE_BELOW` robots):
/// the same under 1 and 3 threads, with messages, failures and vanished robots.
#[test]
fn large_swarms_are_thread_count_independent_too() {
    let s = Scenario {
        duration: 20.0,
        seed: 9,
        ..phaseswarm_core::scenes::scaled_passage(80)
    };
    let f = FailureFaults {
        mode: FailureKind::Vanish,
        time: Some(3.0),
        count: 6,
        ..FailureFaults::default()
    };
    let run = |threads: usize| run_bits(&s, messages(0.2, 3, 30, false), f.clone(), threads);
    let a = run(1);
    assert_eq!(a.2.robots_failed, 6);
    assert!(a.2.messages_lost > 0);
    assert_eq!(a, run(3));
}
