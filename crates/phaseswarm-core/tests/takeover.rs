//! Leader takeover (`crate::takeover`, robust methods only): a follower takes over from a
//! failed leader within a second, decentralized; the paper's methods never take over.
//!
//! * Timing and safety: the leader stops (or vanishes) in front of the gap; a follower leads
//!   within 1 s, and no pair comes below r_s − 1e-6 (nor any robot below r_so − 1e-6 from an
//!   obstacle) during the takeover and after.
//! * Locality: one round of the election at robot `i` depends only on the robots within r_v
//!   of `i` (moving any other robot elsewhere leaves `i`'s value unchanged), and robots that
//!   hear a better key do change theirs.
//! * Numbering: permuting the robots (the leader and the failing robots remapped) permutes a
//!   whole run with a takeover bit for bit, the new leader included; and the thread count
//!   changes no bit.

use phaseswarm_core::faults::{FailureKind, FaultValue};
use phaseswarm_core::record::QpTag;
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::takeover::{ELECTION_ROUNDS, Election};
use phaseswarm_core::{Method, Role, Scenario, Simulation, StepOutcome, Vec2};

mod common;
use common::Rng;

fn leader_fails(method: Method, seed: u64, time: f64, mode: FailureKind) -> Scenario {
    let mut s = narrow_passage().jittered(0.1, seed).expect("jitter");
    s.method = method;
    s.faults.failures.leader = true;
    s.faults.failures.time = Some(time);
    s.faults.failures.mode = mode;
    s
}

/// Step to the end; the smallest pair distance and clearance over every step.
fn run(sim: &mut Simulation) -> (f64, f64) {
    let (mut pair, mut clear) = (f64::INFINITY, f64::INFINITY);
    loop {
        let out = sim.step(&mut ());
        let m = sim.metrics();
        pair = pair.min(m.min_pair_distance.value);
        clear = clear.min(m.min_obstacle_clearance.value);
        if out == StepOutcome::Finished {
            return (pair, clear);
        }
    }
}

#[test]
fn a_follower_leads_within_a_second_and_safety_holds() {
    for (mode, time, seed) in [
        (FailureKind::Stop, 30.0, 3),
        (FailureKind::Stop, 60.0, 4),
        (FailureKind::Vanish, 30.0, 5),
    ] {
        let s = leader_fails(Method::CbfRobust, seed, time, mode);
        let mut sim = Simulation::new(&s).expect("valid");
        let (pair, clear) = run(&mut sim);
        let t = sim.takeover().expect("a follower took over");
        assert!(t.time > time && t.time - time <= 1.0, "{mode:?}: {t:?}");
        assert_eq!(t.winners, 1);
        assert_ne!(t.leader, s.leader);
        assert_eq!(sim.leader(), t.leader);
        assert_eq!(sim.own_state(t.leader).role, Role::Leader);
        assert_eq!(sim.own_state(s.leader).role, Role::Follower);
        assert_eq!(sim.decisions()[s.leader].qp, QpTag::Failed);
        assert_ne!(sim.decisions()[t.leader].qp, QpTag::Failed);
        let p = &s.params;
        assert!(pair >= p.safety_distance - 1e-6, "{mode:?}: pair {pair}");
        assert!(
            clear >= p.obstacle_safety_distance - 1e-6,
            "{mode:?}: {clear}"
        );
        let r = sim.fault_report().unwrap();
        assert_eq!(
            (r.new_leader, r.takeover_time),
            (Some(t.leader), Some(t.time))
        );
        // The new leader follows the path on: it gets well past where the leader failed
        // (a leader stopped in the gap at 30 s can keep it waiting for the rear: not checked).
        if time < 60.0 && mode == FailureKind::Stop {
            continue;
        }
        let path = phaseswarm_core::path::Path::new(&s.waypoints);
        let from = path.nearest_arc_length(sim.positions()[s.leader]);
        assert!(
            path.nearest_arc_length(sim.positions()[t.leader]) > from + 0.5,
            "{mode:?}: the new leader did not lead on: {} vs {from}",
            path.nearest_arc_length(sim.positions()[t.leader])
        );
    }
    // Failing after the gap: the swarm arrives and stays (this layout).
    let s = leader_fails(Method::CbfRobust, 4, 60.0, FailureKind::Stop);
    let mut sim = Simulation::new(&s).expect("valid");
    sim.run(&mut ());
    assert!(sim.diagnosis().unwrap().facts.arrived_and_stayed);
}

#[test]
fn the_paper_methods_never_take_over() {
    for method in [
        Method::Cbf,
        Method::CbfCos,
        Method::Forces,
        Method::CbfPerturb,
    ] {
        let mut s = leader_fails(method, 1, 2.0, FailureKind::Stop);
        s.duration = 4.0;
        let mut sim = Simulation::new(&s).expect("valid");
        sim.run(&mut ());
        assert!(sim.takeover().is_none(), "{method}");
        assert_eq!(sim.leader(), s.leader);
        assert_eq!(sim.fault_report().unwrap().new_leader, None);
        // Asking for it is an error naming the key.
        s.faults
            .set("failures.takeover", FaultValue::Bool(true))
            .unwrap();
        let e = Simulation::new(&s).unwrap_err();
        assert_eq!(e.key, "faults.failures.takeover", "{method}");
    }
    // Switched off under a robust method: nobody takes over.
    let mut s = leader_fails(Method::CbfRobust, 1, 2.0, FailureKind::Stop);
    s.duration = 4.0;
    s.faults
        .set("failures.takeover", FaultValue::Bool(false))
        .unwrap();
    let mut sim = Simulation::new(&s).expect("valid");
    sim.run(&mut ());
    assert!(sim.takeover().is_none());
    s.faults.failures.takeover = None;
    let mut sim = Simulation::new(&s).expect("valid");
    sim.run(&mut ());
    assert!(sim.takeover().is_some());
    // A bad value is an error, not a panic.
    assert!(
        s.faults
            .set("failures.takeover", FaultValue::Number(1.0))
            .is_err()
    );
}

/// One round at robot `i` reads only the robots within r_v of `i`.
#[test]
fn an_election_round_is_local() {
    let mut rng = Rng(0x7A6E);
    let r_v = 1.5;
    let (mut checked, mut changed) = (0, 0);
    for trial in 0..200 {
        let n = 8 + rng.below(20);
        let xs: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(rng.uniform(0.0, 5.0), rng.uniform(0.0, 5.0)))
            .collect();
        let run = |_: usize| true;
        let w = Vec2::new(rng.uniform(-5.0, 10.0), rng.uniform(-5.0, 10.0));
        let Some(mut e) = Election::start(0, 0, xs[0], w, &xs, &run, r_v) else {
            continue;
        };
        for _ in 0..rng.below(ELECTION_ROUNDS - 1) {
            e.advance(&xs, &run, r_v);
        }
        let mut base = e.clone();
        base.advance(&xs, &run, r_v);
        for i in 1..n {
            // Every robot beyond r_v of i moved elsewhere beyond r_v of i.
            let mut moved = xs.clone();
            for (j, x) in moved.iter_mut().enumerate() {
                if j != i && x.distance(xs[i]) > r_v {
                    loop {
                        let y = Vec2::new(rng.uniform(-3.0, 8.0), rng.uniform(-3.0, 8.0));
                        if y.distance(xs[i]) > r_v {
                            *x = y;
                            break;
                        }
                    }
                }
            }
            let mut m = e.clone();
            m.advance(&moved, &run, r_v);
            if xs[i].distance(xs[0]) <= 2.0 * r_v {
                checked += 1;
                assert_eq!(m.best(i), base.best(i), "trial {trial}: robot {i}");
                changed += usize::from(base.best(i) != e.best(i));
            }
        }
    }
    assert!(checked > 1000, "{checked}");
    // The rounds do spread keys (the test can see a dependence).
    assert!(changed > 100, "{changed}");
}

/// One period of the tail relay at robot `i` reads only the robots within r_v of `i`.
#[test]
fn a_tail_round_is_local() {
    use phaseswarm_core::takeover::Tail;
    let path = phaseswarm_core::path::Path::new(&[Vec2::new(0.0, 0.0), Vec2::new(6.0, 0.0)]);
    let mut rng = Rng(0x7A70);
    let r_v = 1.5;
    let (mut checked, mut changed) = (0, 0);
    for trial in 0..100 {
        let n = 8 + rng.below(20);
        let xs: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(rng.uniform(0.0, 6.0), rng.uniform(-1.5, 1.5)))
            .collect();
        let run = |_: usize| true;
        let mut t = Tail::default();
        for _ in 0..rng.below(8) {
            t.advance(&path, &xs, &run, r_v);
        }
        let mut base = t.clone();
        base.advance(&path, &xs, &run, r_v);
        for i in 0..n {
            let mut moved = xs.clone();
            for (j, x) in moved.iter_mut().enumerate() {
                if j != i && x.distance(xs[i]) > r_v {
                    loop {
                        let y = Vec2::new(rng.uniform(-3.0, 9.0), rng.uniform(-4.0, 4.0));
                        if y.distance(xs[i]) > r_v {
                            *x = y;
                            break;
                        }
                    }
                }
            }
            let mut m = t.clone();
            m.advance(&path, &moved, &run, r_v);
            checked += 1;
            assert_eq!(
                m.get(i).to_bits(),
                base.get(i).to_bits(),
                "trial {trial}: robot {i}"
            );
            changed += usize::from(base.get(i) != t.get(i));
        }
    }
    assert!(checked > 1000, "{checked}");
    assert!(changed > 100, "{changed}");
}

fn permuted(s: &Scenario, perm: &[usize]) -> Scenario {
    let mut out = s.clone();
    for (k, &pk) in perm.iter().enumerate() {
        out.robots[pk] = s.robots[k];
    }
    out.leader = perm[s.leader];
    out.faults.failures.robots = s.faults.failures.robots.iter().map(|&j| perm[j]).collect();
    out
}

fn state_bits(sim: &Simulation, i: usize) -> [u64; 5] {
    let (x, v) = (sim.positions()[i], sim.velocities()[i]);
    [
        x.x.to_bits(),
        x.y.to_bits(),
        v.x.to_bits(),
        v.y.to_bits(),
        sim.phases()[i].to_bits(),
    ]
}

#[test]
fn permuting_robots_permutes_a_run_with_a_takeover() {
    let mut rng = Rng(0x7A6F);
    for (k, (method, mode)) in [
        (Method::CbfRobust, FailureKind::Stop),
        (Method::CbfYield, FailureKind::Vanish),
        (Method::CbfRhr, FailureKind::Stop),
    ]
    .into_iter()
    .enumerate()
    {
        let mut s = leader_fails(method, 50 + k as u64, 1.0, mode);
        s.faults.failures.robots = vec![(s.leader + 3) % s.robots.len()];
        s.duration = 4.0;
        let mut perm = rng.permutation(s.robots.len());
        while perm[s.leader] == s.leader {
            perm = rng.permutation(s.robots.len());
        }
        let sp = permuted(&s, &perm);
        let (mut a, mut b) = (Simulation::new(&s).unwrap(), Simulation::new(&sp).unwrap());
        a.set_threads(2).unwrap();
        loop {
            let (oa, ob) = (a.step(&mut ()), b.step(&mut ()));
            assert_eq!(oa, ob);
            assert_eq!(perm[a.leader()], b.leader(), "{method}");
            for (i, &pi) in perm.iter().enumerate() {
                assert_eq!(state_bits(&a, i), state_bits(&b, pi), "{method}: robot {i}");
            }
            if oa == StepOutcome::Finished {
                break;
            }
        }
        let (ta, tb) = (a.takeover().unwrap(), b.takeover().unwrap());
        assert_eq!((perm[ta.leader], ta.time), (tb.leader, tb.time));
        assert_ne!(ta.leader, s.leader);
    }
}
