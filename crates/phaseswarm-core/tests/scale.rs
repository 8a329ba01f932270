//! Large swarms: bit-identical results for any thread count, and safety at 10,000 robots.

use phaseswarm_core::scenario::scaled_passage;
use phaseswarm_core::{Method, Recorder, Simulation};

#[test]
fn results_are_bit_identical_for_1_2_and_4_threads() {
    let mut s = scaled_passage(3_000);
    s.duration = 2.0; // 100 steps
    s.output_every = 25;
    let run = |threads: usize| {
        let mut sim = Simulation::new(&s).unwrap();
        sim.set_threads(threads).unwrap();
        let mut rec = Recorder::new(true);
        let m = sim.run(&mut rec);
        (
            m,
            rec.series,
            rec.frames,
            sim.positions().to_vec(),
            sim.phases().to_vec(),
        )
    };
    let one = run(1);
    assert_eq!(one, run(2), "2 threads differ from 1");
    assert_eq!(one, run(4), "4 threads differ from 1");
}

#[test]
fn ten_thousand_robots_keep_the_safety_distance() {
    // A short version of the scale safety claim (the long one is ignored below).
    let mut s = scaled_passage(10_000);
    s.method = Method::CbfCos;
    s.duration = 4.0;
    let mut sim = Simulation::new(&s).unwrap();
    sim.set_threads(2).unwrap();
    let m = sim.run(&mut ());
    let r_s = s.params.safety_distance;
    assert!(
        m.min_pair_distance.value >= r_s - 1e-6,
        "{:?}",
        m.min_pair_distance
    );
    // Not vacuous: robots are pushed to within 1 cm of r_s, so the CBF is what holds them.
    assert!(
        m.min_pair_distance.value < r_s + 0.01,
        "{:?}",
        m.min_pair_distance
    );
    assert!(m.min_obstacle_clearance.value >= s.params.obstacle_safety_distance - 1e-6);
    let mean = sim.mean_neighbors();
    assert!((6.0..=9.0).contains(&mean), "mean neighbours {mean}");
}

#[test]
#[ignore = "long: 10,000 robots for 200 s (cargo test --release -- --ignored)"]
fn ten_thousand_robots_keep_the_safety_distance_for_200_s() {
    let s = scaled_passage(10_000);
    let mut sim = Simulation::new(&s).unwrap();
    sim.set_threads(std::thread::available_parallelism().map_or(1, |n| n.get()))
        .unwrap();
    let m = sim.run(&mut ());
    eprintln!("{m:?}");
    assert!(
        m.min_pair_distance.value >= s.params.safety_distance - 1e-6,
        "{:?}",
        m.min_pair_distance
    );
    assert!(m.min_obstacle_clearance.value >= s.params.obstacle_safety_distance - 1e-6);
}
