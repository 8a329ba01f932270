//! Decentralization: a robot's decision depends on what it can see, and on nothing else.
//!
//! * **Far robots do not matter.** Moving a robot that is beyond r_v of robot `i` to another
//!   place still beyond r_v of `i` (and changing its velocity and phase) leaves `i`'s
//!   [`Decision`] bit-identical — at the start, through two [`Simulation::new`] (a valid moved
//!   scenario), and after 200 steps of simulation (velocities and phases non-trivial), through
//!   [`SensorModel::observe`] and [`Controller::decide`] on a modified [`Snapshot`]. Robots that
//!   *do* see the moved robot must change their decision (the test can detect a dependence).
//! * **Robot numbering does not matter.** Permuting the robots (remapping the leader index)
//!   leaves every robot's decision bit-identical to that of its image, and the whole run is
//!   permutation-equivariant bit for bit: after 300 steps every robot's position, velocity and
//!   phase equal its image's, and the run metrics agree.
//!
//! The reference pipeline used on modified snapshots is first checked to reproduce
//! [`Simulation::decide`] bit for bit. `cbf-perturb` is excluded from the permutation checks: its
//! perturbations are a seeded hash of (seed, step, robot index), so numbering changes who gets
//! which draw (a property of the simulated noise, not of the controller).

use phaseswarm_core::controller::Decision;
use phaseswarm_core::qp::HalfPlane;
use phaseswarm_core::scenario::{LatticeKind, lattice, narrow_passage};
use phaseswarm_core::sense::{Observation, SensorModel, Snapshot};
use phaseswarm_core::{Method, OwnState, Scenario, Simulation, Vec2};

mod common;
use common::Rng;

const METHODS: [Method; 6] = [
    Method::Forces,
    Method::Cbf,
    Method::CbfCos,
    Method::CbfRhr,
    Method::CbfYield,
    Method::CbfRobust,
];

/// Every field of a decision, as bits (so that `-0.0 != 0.0` and NaNs compare by payload).
fn bits(d: &Decision) -> ([u64; 7], String) {
    (common::decision_bits(d), format!("{:?}", d.qp))
}

fn scenario(method: Method, seed: u64) -> Scenario {
    let mut s = narrow_passage().jittered(0.1, seed).expect("jitter");
    s.method = method;
    s
}

/// A copy of a simulation's state that can be modified.
#[derive(Debug, Clone)]
struct State {
    positions: Vec<Vec2>,
    velocities: Vec<Vec2>,
    phases: Vec<f64>,
    leader: usize,
    heading: Vec2,
    own: Vec<OwnState>,
}

impl State {
    fn of(sim: &Simulation) -> State {
        let n = sim.positions().len();
        State {
            positions: sim.positions().to_vec(),
            velocities: sim.velocities().to_vec(),
            phases: sim.phases().to_vec(),
            leader: sim.scenario().leader,
            heading: sim.leader_heading(),
            own: (0..n).map(|i| sim.own_state(i)).collect(),
        }
    }

    /// Robot `i`'s decision from this state, by the public sensing and controller API.
    fn decide(&self, sim: &Simulation, i: usize) -> Decision {
        let sc = sim.scenario();
        let sensor = SensorModel {
            visible_range: sc.params.visible_range,
            phase_shift: sc
                .method
                .uses_phase_shift()
                .then_some(sc.params.phase_shift),
            numerics: sc.numerics,
        };
        let snap = Snapshot {
            positions: &self.positions,
            velocities: &self.velocities,
            phases: &self.phases,
            leader: self.leader,
            leader_heading: self.heading,
            obstacles: &sc.obstacles,
        };
        let mut obs = Observation::default();
        sensor.observe(&snap, i, &mut obs);
        let mut own = self.own[i];
        own.position = self.positions[i];
        own.velocity = self.velocities[i];
        own.phase = self.phases[i];
        let mut rows: Vec<HalfPlane> = Vec::new();
        sim.controller().decide(&own, &obs, &mut rows)
    }

    fn sees(&self, i: usize, x: Vec2, r_v: f64) -> bool {
        (x - self.positions[i]).norm_sq() <= r_v * r_v
    }
}

fn advance(sim: &mut Simulation, steps: usize) {
    for _ in 0..steps {
        sim.decide();
        assert!(sim.apply().is_none(), "non-finite state");
    }
}

/// The reference pipeline reproduces `Simulation::decide` bit for bit, for every method
/// (`cbf-perturb`'s draw is keyed by the robot and step its own state carries).
fn assert_pipeline_matches(sim: &mut Simulation) {
    sim.decide();
    let st = State::of(sim);
    for i in 0..st.positions.len() {
        let (mine, theirs) = (st.decide(sim, i), sim.decisions()[i]);
        assert_eq!(
            bits(&mine),
            bits(&theirs),
            "robot {i}: pipeline differs from Simulation::decide"
        );
    }
}

/// A point at distance > r_v (by `margin`) from robot `i`, inside the field.
fn far_point(rng: &mut Rng, st: &State, i: usize, r_v: f64, margin: f64) -> Vec2 {
    loop {
        let x = Vec2::new(rng.uniform(0.5, 15.5), rng.uniform(0.5, 15.5));
        if x.distance(st.positions[i]) > r_v + margin {
            return x;
        }
    }
}

/// After `warmup` steps: for many (i, j) with j beyond r_v of i, move j elsewhere beyond r_v
/// of i, give it another velocity and phase; i's decision is bit-identical. Robots that see j
/// before or after the move are counted, and some must change their decision.
fn far_robots_do_not_matter(method: Method, seed: u64, warmup: usize) {
    far_robots_do_not_matter_in(&scenario(method, seed), seed, warmup);
}

fn far_robots_do_not_matter_in(sc: &Scenario, seed: u64, warmup: usize) {
    let method = sc.method;
    let mut sim = Simulation::new(sc).expect("valid");
    advance(&mut sim, warmup);
    assert_pipeline_matches(&mut sim);
    let st = State::of(&sim);
    let r_v = sim.scenario().params.visible_range;
    let n = st.positions.len();
    let base: Vec<Decision> = (0..n).map(|i| st.decide(&sim, i)).collect();
    let mut rng = Rng(seed ^ 0xFA4);
    let (mut checked, mut affected, mut changed) = (0, 0, 0);
    for trial in 0..200 {
        let j = rng.below(n);
        let mut moved = st.clone();
        let i_anchor = (j + 1 + rng.below(n - 1)) % n;
        if st.sees(i_anchor, st.positions[j], r_v) {
            continue;
        }
        moved.positions[j] = far_point(&mut rng, &st, i_anchor, r_v, 1e-3);
        moved.velocities[j] = Vec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        moved.phases[j] += rng.uniform(-3.0, 3.0);
        for i in (0..n).filter(|&i| i != j) {
            let sees_before = st.sees(i, st.positions[j], r_v);
            let sees_after = moved.sees(i, moved.positions[j], r_v);
            let d = moved.decide(&sim, i);
            if !sees_before && !sees_after {
                checked += 1;
                assert_eq!(
                    bits(&d),
                    bits(&base[i]),
                    "{method} trial {trial}: moving far robot {j} from {:?} to {:?} changed robot {i}'s decision",
                    st.positions[j],
                    moved.positions[j]
                );
            } else {
                affected += 1;
                changed += usize::from(bits(&d) != bits(&base[i]));
            }
        }
    }
    eprintln!(
        "{method} ({n} robots) after {warmup} steps: {checked} unaffected decisions checked, {changed} of {affected} affected ones changed"
    );
    assert!(checked > 1000, "too few checks: {checked}");
    assert!(
        changed * 10 >= affected * 9 && affected > 20,
        "{changed} of {affected} robots that see the moved robot changed their decision"
    );
}

#[test]
fn far_robots_do_not_matter_mid_run() {
    for (k, method) in METHODS.into_iter().chain([Method::CbfPerturb]).enumerate() {
        far_robots_do_not_matter(method, 11 + k as u64, 200);
    }
}

#[test]
fn far_robots_do_not_matter_late_in_the_run() {
    // Later, the swarm is spread over the passage: more pairs are beyond r_v.
    far_robots_do_not_matter(Method::CbfCos, 5, 3000);
    far_robots_do_not_matter(Method::Cbf, 6, 3000);
    // The robust methods late in the run, when deadlock detectors have had time to fire.
    far_robots_do_not_matter(Method::CbfRobust, 7, 3000);
    far_robots_do_not_matter(Method::CbfRhr, 8, 3000);
}

/// At the start, through two `Simulation::new`: a valid scenario with one robot moved far from
/// robot i (and from every robot that is compared).
#[test]
fn far_robots_do_not_matter_from_scenarios() {
    let mut rng = Rng(0x5CE);
    let mut compared = 0;
    for method in METHODS {
        let sa = scenario(method, 21);
        let mut a = Simulation::new(&sa).expect("valid");
        a.decide();
        let st = State::of(&a);
        let r_v = sa.params.visible_range;
        let n = sa.robots.len();
        for _ in 0..20 {
            let j = rng.below(n);
            let mut sb = sa.clone();
            // Somewhere valid in the field.
            loop {
                let x = Vec2::new(rng.uniform(0.5, 15.5), rng.uniform(0.5, 15.5));
                sb.robots[j] = x;
                if sb.validate().is_ok() {
                    break;
                }
            }
            let mut b = Simulation::new(&sb).expect("valid");
            b.decide();
            for i in (0..n).filter(|&i| i != j) {
                if !st.sees(i, sa.robots[j], r_v) && !st.sees(i, sb.robots[j], r_v) {
                    compared += 1;
                    assert_eq!(
                        bits(&a.decisions()[i]),
                        bits(&b.decisions()[i]),
                        "{method}: moving robot {j} from {:?} to {:?} changed robot {i}'s decision",
                        sa.robots[j],
                        sb.robots[j]
                    );
                }
            }
        }
    }
    assert!(compared > 500, "{compared}");
}

// ---------------------------------------------------------------------------------------------
// Permutations.
// ---------------------------------------------------------------------------------------------

/// The scenario with robot `k` moved to index `perm[k]` and the leader index remapped.
fn permuted(s: &Scenario, perm: &[usize]) -> Scenario {
    let mut out = s.clone();
    for (k, &pk) in perm.iter().enumerate() {
        out.robots[pk] = s.robots[k];
    }
    out.leader = perm[s.leader];
    out
}

fn permuted_state(st: &State, perm: &[usize]) -> State {
    let mut out = st.clone();
    for (k, &pk) in perm.iter().enumerate() {
        out.positions[pk] = st.positions[k];
        out.velocities[pk] = st.velocities[k];
        out.phases[pk] = st.phases[k];
        out.own[pk] = st.own[k];
    }
    out.leader = perm[st.leader];
    out
}

/// Mid-run (after 200 steps): the state permuted, every robot decides as its image did.
#[test]
fn permuting_robots_mid_run_permutes_decisions() {
    let mut rng = Rng(0x9E);
    for (k, method) in METHODS.into_iter().enumerate() {
        let mut sim = Simulation::new(&scenario(method, 31 + k as u64)).expect("valid");
        advance(&mut sim, 200);
        assert_pipeline_matches(&mut sim);
        let st = State::of(&sim);
        let n = st.positions.len();
        assert!(
            st.velocities.iter().all(|v| v.norm() > 0.0)
                && st.phases.iter().any(|&p| p != st.phases[0])
        );
        for _ in 0..10 {
            let perm = rng.permutation(n);
            let pst = permuted_state(&st, &perm);
            for (i, &pi) in perm.iter().enumerate() {
                assert_eq!(
                    bits(&pst.decide(&sim, pi)),
                    bits(&sim.decisions()[i]),
                    "{method}: robot {i} (now {pi}) decides differently after permuting, leader {} -> {}",
                    st.leader,
                    pst.leader
                );
            }
        }
    }
}

/// End to end: a permuted scenario runs the same trajectories, robot for robot, bit for bit.
#[test]
fn permuting_robots_permutes_the_whole_run() {
    let mut rng = Rng(0x9F);
    for (k, method) in METHODS.into_iter().enumerate() {
        let mut s = scenario(method, 41 + k as u64);
        s.duration = 6.0; // 300 steps
        let mut perm = rng.permutation(s.robots.len());
        while perm[s.leader] == s.leader {
            perm = rng.permutation(s.robots.len()); // a permutation that moves the leader
        }
        let sp = permuted(&s, &perm);
        let (mut a, mut b) = (
            Simulation::new(&s).expect("valid"),
            Simulation::new(&sp).expect("valid"),
        );
        // Decisions at step 0, then the state step by step.
        for step in 0..=s.steps() {
            a.decide();
            b.decide();
            for (i, &pi) in perm.iter().enumerate() {
                assert_eq!(
                    bits(&a.decisions()[i]),
                    bits(&b.decisions()[pi]),
                    "{method} step {step}: robot {i} vs {pi}"
                );
                let (xa, xb) = (a.positions()[i], b.positions()[pi]);
                let (va, vb) = (a.velocities()[i], b.velocities()[pi]);
                assert_eq!(
                    (xa.x.to_bits(), xa.y.to_bits()),
                    (xb.x.to_bits(), xb.y.to_bits()),
                    "{method} step {step}: position of {i}"
                );
                assert_eq!(
                    (va.x.to_bits(), va.y.to_bits()),
                    (vb.x.to_bits(), vb.y.to_bits()),
                    "{method} step {step}: velocity of {i}"
                );
                assert_eq!(
                    a.phases()[i].to_bits(),
                    b.phases()[pi].to_bits(),
                    "{method} step {step}: phase of {i}"
                );
            }
            assert_eq!(a.leader_heading(), b.leader_heading());
            if step < s.steps() {
                a.apply();
                b.apply();
            }
        }
        // Order-independent run metrics agree too.
        let (ma, mb) = (
            Simulation::new(&s).unwrap().run(&mut ()),
            Simulation::new(&sp).unwrap().run(&mut ()),
        );
        assert_eq!(
            ma.min_pair_distance.value.to_bits(),
            mb.min_pair_distance.value.to_bits()
        );
        assert_eq!(
            ma.min_obstacle_clearance.value.to_bits(),
            mb.min_obstacle_clearance.value.to_bits()
        );
        assert_eq!(ma.qp_relaxed_count, mb.qp_relaxed_count);
        assert_eq!(ma.steps, mb.steps);
    }
}

// ---------------------------------------------------------------------------------------------
// A swarm above `sense::BRUTE_FORCE_BELOW`: the simulator senses through its neighbour grid.
// ---------------------------------------------------------------------------------------------

/// 204 robots in two hexagonal blocks on either side of the wall; the leader is the robot
/// nearest (5, 8).
fn big_swarm(method: Method, seed: u64) -> Scenario {
    let mut s = narrow_passage();
    let block = |x0: f64| lattice(LatticeKind::Hexagonal, Vec2::new(x0, 0.8), 6 * 17, 6, 1.0);
    s.robots = block(0.8).into_iter().chain(block(9.3)).collect();
    let target = Vec2::new(5.0, 8.0);
    s.leader = (0..s.robots.len())
        .min_by(|&a, &b| {
            s.robots[a]
                .distance(target)
                .total_cmp(&s.robots[b].distance(target))
        })
        .unwrap();
    s.method = method;
    let s = s.jittered(0.05, seed).expect("jitter");
    assert!(s.robots.len() > phaseswarm_core::sense::BRUTE_FORCE_BELOW);
    s
}

/// Grid sensing gives the decisions of brute-force sensing, bit for bit; far robots do not
/// matter; a permuted swarm runs the permuted trajectories.
#[test]
fn big_swarm_through_the_neighbour_grid() {
    for (k, method) in [Method::Cbf, Method::CbfCos, Method::CbfRobust]
        .into_iter()
        .enumerate()
    {
        far_robots_do_not_matter_in(&big_swarm(method, 50 + k as u64), 50 + k as u64, 150);
        let mut sim = Simulation::new(&big_swarm(method, 60 + k as u64)).unwrap();
        sim.set_threads(2).expect("pool");
        advance(&mut sim, 100);
        assert_pipeline_matches(&mut sim);
    }
    let mut rng = Rng(0xB16);
    let mut s = big_swarm(Method::CbfCos, 70);
    s.duration = 2.0;
    let perm = rng.permutation(s.robots.len());
    let sp = permuted(&s, &perm);
    let (mut a, mut b) = (Simulation::new(&s).unwrap(), Simulation::new(&sp).unwrap());
    for step in 0..=s.steps() {
        a.decide();
        b.decide();
        for (i, &pi) in perm.iter().enumerate() {
            assert_eq!(
                bits(&a.decisions()[i]),
                bits(&b.decisions()[pi]),
                "step {step}: robot {i} vs {pi}"
            );
            assert_eq!(a.positions()[i], b.positions()[pi]);
        }
        if step < s.steps() {
            a.apply();
            b.apply();
        }
    }
}
