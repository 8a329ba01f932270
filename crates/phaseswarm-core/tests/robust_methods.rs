//! The robust methods (`cbf-rhr`, `cbf-yield`, `cbf-robust`; `phaseswarm_core::robust`):
//! safety end to end (min pair distance ≥ r_s − 1e-6, min obstacle clearance ≥ r_so − 1e-6) on
//! the narrow passage, at the default and the narrowest gap; a leader with followers standing in
//! its way gets through; the deadlock detector
//! fires and its memory is per robot and deterministic. The obstacle courses are checked in the
//! scenario crate (`crates/phaseswarm-scenario/tests/courses.rs`), which reads their files.

use phaseswarm_core::scenario::{narrow_passage, narrow_passage_with_gap};
use phaseswarm_core::{Method, RunMetrics, Scenario, Simulation, Vec2};

const ROBUST: [Method; 3] = [Method::CbfRhr, Method::CbfYield, Method::CbfRobust];

fn assert_safe(s: &Scenario, m: &RunMetrics) {
    let p = &s.params;
    assert!(
        m.min_pair_distance.value >= p.safety_distance - 1e-6,
        "{} seed {}: min pair distance {} at t = {}",
        s.method,
        s.seed,
        m.min_pair_distance.value,
        m.min_pair_distance.t
    );
    assert!(
        m.min_obstacle_clearance.value >= p.obstacle_safety_distance - 1e-6,
        "{} seed {}: min clearance {} at t = {}",
        s.method,
        s.seed,
        m.min_obstacle_clearance.value,
        m.min_obstacle_clearance.t
    );
}

/// Every robust method keeps r_s and r_so over whole runs: the narrow passage at its default
/// gap and at 2.0 m, jittered.
#[test]
fn robust_methods_keep_the_safety_distances_on_the_narrow_passage() {
    for method in ROBUST {
        for (gap, seed) in [(2.5, 1u64), (2.0, 2), (2.0, 3)] {
            let mut s = narrow_passage_with_gap(gap);
            s.method = method;
            let s = s.jittered(0.1, seed).unwrap();
            let m = Simulation::new(&s).unwrap().run(&mut ());
            assert_safe(&s, &m);
        }
    }
}

/// Many runs of the combined method (long: `cargo test --release -- --ignored`).
#[test]
#[ignore]
fn cbf_robust_is_safe_on_fifty_layouts() {
    for seed in 0..50 {
        for gap in [2.0, 2.5, 3.0] {
            let mut s = narrow_passage_with_gap(gap);
            s.method = Method::CbfRobust;
            let s = s.jittered(0.1, seed).unwrap();
            let m = Simulation::new(&s).unwrap().run(&mut ());
            assert_safe(&s, &m);
        }
    }
}

/// A leader heading east with four followers in a block straight ahead of it, nothing else:
/// the followers must clear the leader's way (and stay safe) for it to reach the end of its path.
fn head_on(method: Method) -> (Scenario, RunMetrics, Vec2) {
    let mut s = narrow_passage();
    s.obstacles.truncate(4); // the boundary walls only
    s.robots = vec![
        Vec2::new(4.0, 8.0),
        Vec2::new(5.0, 8.0),
        Vec2::new(5.5, 7.13),
        Vec2::new(5.5, 8.87),
        Vec2::new(6.0, 8.0),
    ];
    s.leader = 0;
    s.waypoints = vec![Vec2::new(4.0, 8.0), Vec2::new(11.0, 8.0)];
    s.target = Vec2::new(11.0, 8.0);
    s.target_radius = 1.5;
    s.duration = 150.0;
    s.method = method;
    let mut sim = Simulation::new(&s).unwrap();
    let m = sim.run(&mut ());
    let leader = sim.positions()[0];
    (s, m, leader)
}

#[test]
fn followers_straight_ahead_let_the_leader_through() {
    for method in [Method::CbfYield, Method::CbfRobust] {
        let (s, m, leader) = head_on(method);
        assert_safe(&s, &m);
        assert!(
            leader.distance(s.target) < 0.5,
            "{method}: the leader ended at {leader:?}"
        );
        assert!(
            m.success_time.is_some(),
            "{method}: the centre never arrived"
        );
    }
}

/// The deadlock detector fires in the narrow passage (under `cbf-rhr`), only robust methods
/// keep memories, and a rerun gives the same memories bit for bit.
#[test]
fn deadlock_memories_are_per_robot_and_deterministic() {
    let mut s = narrow_passage().jittered(0.1, 4).unwrap();
    s.method = Method::CbfRhr;
    s.duration = 120.0;
    let run = |s: &Scenario| {
        let mut sim = Simulation::new(s).unwrap();
        let mut fired = 0usize;
        for _ in 0..s.steps() {
            sim.decide();
            sim.apply();
            fired += sim.memories().iter().filter(|m| m.hold > 0.0).count();
        }
        let bits: Vec<(u64, u64, u64)> = sim
            .memories()
            .iter()
            .map(|m| (m.stuck.to_bits(), m.hold.to_bits(), m.rng))
            .collect();
        (fired, bits)
    };
    let (fired, a) = run(&s);
    assert!(fired > 0, "no deadlock response in 120 s of cbf-rhr");
    let (_, b) = run(&s);
    assert_eq!(a, b);
    // The paper's methods never touch the memory.
    let mut p = s.clone();
    p.method = Method::CbfCos;
    let mut sim = Simulation::new(&p).unwrap();
    let start = sim.memories().to_vec();
    for _ in 0..2000 {
        sim.decide();
        sim.apply();
    }
    assert_eq!(sim.memories(), &start[..]);
}

/// The new methods are selectable by name and are flagged as not the paper's.
#[test]
fn robust_methods_have_names() {
    for m in ROBUST {
        assert_eq!(Method::from_name(m.name()), Some(m));
        assert!(!m.is_paper_method() && m.uses_cbf() && m.uses_phase_shift());
    }
    for m in [
        Method::Forces,
        Method::Cbf,
        Method::CbfCos,
        Method::CbfPerturb,
    ] {
        assert!(m.is_paper_method());
        assert!(!m.uses_symmetry_breaking() && !m.uses_leader_priority());
    }
}

/// The leader at the back or in the middle of the formation: with the followers ahead of it
/// following the mission path (`robust::ahead_guidance`), `cbf-robust` arrives and stays,
/// safely, on held-out layouts; without that rule the robots ahead turn back and encircle the
/// leader at the back.
#[test]
fn cbf_robust_arrives_with_the_leader_at_the_back_or_in_the_middle() {
    use phaseswarm_core::scenes::LeaderPlacement;
    for (placement, seed) in [
        (LeaderPlacement::Back, 1000u64),
        (LeaderPlacement::Back, 1001),
        (LeaderPlacement::Middle, 1002),
    ] {
        let mut s = narrow_passage();
        s.method = Method::CbfRobust;
        s.leader = placement.leader(&s.robots, &s.waypoints).unwrap();
        assert_ne!(s.leader, 0);
        let s = s.jittered(0.1, seed).unwrap();
        let mut sim = Simulation::new(&s).unwrap();
        let m = sim.run(&mut ());
        assert_safe(&s, &m);
        assert!(
            sim.diagnosis().unwrap().facts.arrived_and_stayed,
            "{placement:?} seed {seed}: reached at {:?}, final centre distance {}",
            m.success_time,
            m.final_center_distance
        );
        if placement == LeaderPlacement::Back {
            let mut off = s.clone();
            off.params.ahead_guidance = 0.0;
            let mut sim = Simulation::new(&off).unwrap();
            sim.run(&mut ());
            assert!(
                !sim.diagnosis().unwrap().facts.arrived_and_stayed,
                "seed {seed}: arrives without the rule too"
            );
        }
    }
}
