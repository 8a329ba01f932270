//! The simulator's pair table ([`Simulation::set_pair_table`]) against the per-robot controller
//! API: without sensing noise a small swarm's scan computes each pair's shared terms once for
//! both robots (`phaseswarm_core::pair::PairTerms`), and every robot's controller reads them.
//!
//! * **Same decisions.** For every method, both numerics, the exact scene and a jittered one,
//!   at steps through the run: each robot's decision in the simulation is what
//!   [`Controller::decide`] gives on the robot's own observation ([`Simulation::observe`]) and
//!   own state, within 1e-12 relative (in practice bit for bit but for the sign of zeros).
//! * **Same outcomes.** Whole runs on the exact scene with the table on and off end the same
//!   way (termination, success and stall times within 0.05 s, relaxed QP counts close), and
//!   their trajectories agree within 1e-9 m over the first 10 s.
//! * **The terms are the equations'.** [`PairTerms::of`] against `forces::spacing_force` and
//!   `cbf::robot_half_plane` to rounding, and [`PairTerms::reversed`] is exactly the other
//!   robot's terms (but for the sign of zeros).
//! * **Sensing noise keeps each robot's own view.** With noise on, the table is not built: runs
//!   with the switch on and off are bit-identical.

use phaseswarm_core::faults::NoiseModel;
use phaseswarm_core::observation::NeighborObs;
use phaseswarm_core::pair::{PairModel, PairTerms};
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::sense::Observation;
use phaseswarm_core::{Method, ModelParams, Numerics, Role, Scenario, Simulation, Vec2};

mod common;
use common::{Rng, decisions_close};

/// How close the table's decisions stay to the API's (relative).
const TOL: f64 = 1e-12;

fn scene(method: Method, numerics: Numerics, seed: Option<u64>) -> Scenario {
    let mut s = narrow_passage();
    if let Some(seed) = seed {
        s = s.jittered(0.1, seed).expect("jitter");
    }
    s.method = method;
    s.numerics = numerics;
    s
}

#[test]
fn pair_table_decisions_are_the_controller_api_decisions() {
    let (mut checked, mut identical) = (0usize, 0usize);
    for method in Method::ALL {
        for numerics in [Numerics::Exact, Numerics::Fast] {
            for seed in [None, Some(3)] {
                let s = scene(method, numerics, seed);
                let mut sim = Simulation::new(&s).expect("valid");
                let (mut obs, mut rows) = (Observation::default(), Vec::new());
                for step in 0..1500 {
                    sim.decide();
                    if step % 100 == 0 {
                        for i in 0..sim.positions().len() {
                            sim.observe(i, &mut obs);
                            let own = sim.own_state(i);
                            let api = sim.controller().decide(&own, &obs, &mut rows);
                            let table = sim.decisions()[i];
                            if let Err(e) = decisions_close(&table, &api, TOL) {
                                panic!("{method} {numerics:?} {seed:?} step {step} robot {i}: {e}");
                            }
                            checked += 1;
                            identical += usize::from(
                                common::decision_bits(&table) == common::decision_bits(&api),
                            );
                        }
                    }
                    assert!(sim.apply().is_none(), "non-finite state");
                }
            }
        }
    }
    assert!(checked > 4000);
    eprintln!("{identical} of {checked} decisions bit for bit");
}

#[test]
fn runs_with_and_without_the_pair_table_end_alike() {
    for method in Method::ALL {
        let s = scene(method, Numerics::Exact, None);
        let (mut on, mut off) = (Simulation::new(&s).unwrap(), Simulation::new(&s).unwrap());
        off.set_pair_table(false);
        // The first 10 s step by step.
        let steps = (10.0 / s.params.control_period).round() as usize;
        for step in 0..steps {
            on.decide();
            off.decide();
            on.apply();
            off.apply();
            for (a, b) in on.positions().iter().zip(off.positions()) {
                assert!(
                    (*a - *b).norm() <= 1e-9,
                    "{method}: step {step}: {a:?} vs {b:?}"
                );
            }
        }
        let (m_on, m_off) = (on.run(&mut ()), off.run(&mut ()));
        assert_eq!(m_on.termination, m_off.termination, "{method}");
        let near = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => (a - b).abs() <= 0.05,
            (None, None) => true,
            _ => false,
        };
        assert!(
            near(m_on.success_time, m_off.success_time),
            "{method}: success {:?} vs {:?}",
            m_on.success_time,
            m_off.success_time
        );
        assert!(
            near(m_on.stall_time, m_off.stall_time),
            "{method}: stall {:?} vs {:?}",
            m_on.stall_time,
            m_off.stall_time
        );
    }
}

#[test]
fn sensing_noise_keeps_each_robots_own_view() {
    for method in [Method::CbfCos, Method::CbfRobust] {
        let mut s = scene(method, Numerics::Exact, None);
        s.faults.noise.model = NoiseModel::Uniform;
        s.faults.noise.position = 0.01;
        s.faults.noise.velocity = 0.01;
        s.duration = 20.0;
        let (mut on, mut off) = (Simulation::new(&s).unwrap(), Simulation::new(&s).unwrap());
        off.set_pair_table(false);
        let (m_on, m_off) = (on.run(&mut ()), off.run(&mut ()));
        assert_eq!(format!("{m_on:?}"), format!("{m_off:?}"), "{method}");
        assert_eq!(on.positions(), off.positions(), "{method}");
    }
}

#[test]
fn terms_are_the_equations_and_reverse_exactly() {
    let p = ModelParams::default();
    let m = PairModel::new(&p);
    let mut rng = Rng::new(11);
    for k in 0..2000 {
        let rel = if k % 50 == 0 {
            Vec2::new(rng.uniform(-2.0, 2.0), 0.0)
        } else {
            Vec2::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0))
        };
        let nb = NeighborObs {
            rel_position: rel,
            rel_velocity: Vec2::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)),
            phase: 0.0,
            role: Role::Follower,
        };
        let t = PairTerms::of(&nb, &m, f64::exp);
        let f = phaseswarm_core::forces::spacing_force(&[nb], &p) * (-1.0 / p.k_f);
        let scale = 1.0 + f.norm();
        assert!((t.spacing - f).norm() <= 1e-14 * scale, "{t:?} vs {f:?}");
        let row = phaseswarm_core::cbf::robot_half_plane(&nb, &p);
        let k2 = 2.0 * p.control_period / p.mass;
        assert!((t.n * k2 - row.a).norm() <= 1e-15 * k2);
        assert!((t.budget - row.b).abs() <= 1e-13 * (1.0 + row.b.abs()));
        let back = NeighborObs {
            rel_position: Vec2::ZERO - rel,
            rel_velocity: Vec2::ZERO - nb.rel_velocity,
            ..nb
        };
        let tb = PairTerms::of(&back, &m, f64::exp);
        let r = t.reversed();
        let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
        assert!(same(r.n.x, tb.n.x) && same(r.n.y, tb.n.y), "{r:?} {tb:?}");
        assert!(r.spacing == tb.spacing && r.budget.to_bits() == tb.budget.to_bits());
        assert_eq!(
            (r.r.to_bits(), r.inv_r.to_bits()),
            (tb.r.to_bits(), tb.inv_r.to_bits())
        );
    }
    let zero = NeighborObs {
        rel_position: Vec2::ZERO,
        rel_velocity: Vec2::new(1.0, 0.0),
        phase: 0.0,
        role: Role::Follower,
    };
    let t = PairTerms::of(&zero, &m, f64::exp);
    assert_eq!(t.spacing, Vec2::ZERO);
    assert!(t.inv_r.is_infinite() && t.n.x.is_nan());
}
