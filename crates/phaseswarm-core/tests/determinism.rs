//! Determinism: the same scenario gives the same run, bit for bit; seeds make the differences
//! they should, and only those.
//!
//! Floating-point values are compared by their bits (`to_bits`), which is stricter than `==`
//! (it tells `-0.0` from `0.0`); `RunMetrics` and the recorded rows and frames are also compared
//! with `==`.

use phaseswarm_core::metrics::Termination;
use phaseswarm_core::scenario::{LatticeKind, lattice, narrow_passage};
use phaseswarm_core::{Frame, Method, Recorder, RunMetrics, Scenario, SeriesRow, Simulation, Vec2};

fn v(b: &mut Vec<u64>, x: Vec2) {
    b.push(x.x.to_bits());
    b.push(x.y.to_bits());
}

fn row_bits(r: &SeriesRow) -> Vec<u64> {
    vec![
        r.t.to_bits(),
        r.min_pair_distance.to_bits(),
        r.min_obstacle_clearance.to_bits(),
        r.center_distance.to_bits(),
        r.mean_speed.to_bits(),
        r.followers_ahead as u64,
    ]
}

fn frame_bits(f: &Frame) -> Vec<u64> {
    let mut b = vec![f.step as u64, f.t.to_bits(), f.leader as u64];
    for r in &f.robots {
        v(&mut b, r.position);
        v(&mut b, r.velocity);
        b.push(r.phase.to_bits());
        v(&mut b, r.input);
        b.push(r.qp as u64);
    }
    b
}

fn metrics_bits(m: &RunMetrics) -> Vec<u64> {
    let opt = |x: Option<f64>| x.map_or(u64::MAX, f64::to_bits);
    let mut b = vec![
        m.min_pair_distance.value.to_bits(),
        m.min_pair_distance.t.to_bits(),
        m.min_obstacle_clearance.value.to_bits(),
        m.min_obstacle_clearance.t.to_bits(),
        opt(m.success_time),
        opt(m.stall_time),
        m.final_center_distance.to_bits(),
        m.qp_relaxed_count,
        m.max_relaxation.to_bits(),
        m.steps as u64,
    ];
    if let Termination::NonFinite { t, robot } = m.termination {
        b.extend([t.to_bits(), robot as u64]);
    }
    b
}

fn run(s: &Scenario, frames: bool) -> (RunMetrics, Recorder) {
    let mut rec = Recorder::new(frames);
    let m = Simulation::new(s).expect("valid scenario").run(&mut rec);
    (m, rec)
}

fn assert_identical(what: &str, a: &(RunMetrics, Recorder), b: &(RunMetrics, Recorder)) {
    assert_eq!(a.0, b.0, "{what}: metrics differ");
    assert_eq!(
        metrics_bits(&a.0),
        metrics_bits(&b.0),
        "{what}: metrics differ in bits"
    );
    assert_eq!(a.1.series.len(), b.1.series.len(), "{what}: series lengths");
    assert_eq!(a.1.frames.len(), b.1.frames.len(), "{what}: frame counts");
    for (k, (ra, rb)) in a.1.series.iter().zip(&b.1.series).enumerate() {
        assert!(
            ra == rb && row_bits(ra) == row_bits(rb),
            "{what}: series row {k} differs: {ra:?} vs {rb:?}"
        );
    }
    for (k, (fa, fb)) in a.1.frames.iter().zip(&b.1.frames).enumerate() {
        assert!(
            fa == fb && frame_bits(fa) == frame_bits(fb),
            "{what}: frame {k} (step {}) differs",
            fa.step
        );
    }
}

fn with(method: Method, duration: f64) -> Scenario {
    let mut s = narrow_passage();
    s.method = method;
    s.duration = duration;
    s
}

/// The paper's method over the full 200 s, twice: identical metrics, series and frames.
#[test]
fn same_scenario_same_run_full_length() {
    let s = with(Method::CbfCos, 200.0);
    let (a, b) = (run(&s, true), run(&s, true));
    assert_eq!(a.0.termination, Termination::Completed);
    assert_eq!(a.0.steps, 10_000);
    // Step 0, every 10 steps, and the last: 1001 outputs, each frame with all 20 robots.
    assert_eq!(a.1.series.len(), 1001);
    assert_eq!(a.1.frames.len(), 1001);
    assert!(
        a.1.frames
            .iter()
            .all(|f| f.robots.len() == 20 && f.step % 10 == 0)
    );
    assert_identical("cbf-cos 200 s", &a, &b);
}

/// Every method (cbf-perturb draws random perturbations) on a jittered start, twice.
#[test]
fn same_scenario_same_run_every_method() {
    for method in Method::ALL {
        let s = with(method, 40.0).jittered(0.1, 3).expect("jitter");
        assert_identical(method.name(), &run(&s, true), &run(&s, true));
    }
}

/// What is observed does not change what is simulated: with or without frames, or with the
/// `()` observer, the metrics and series are the same.
#[test]
fn observer_does_not_affect_the_run() {
    let s = with(Method::CbfPerturb, 30.0);
    let (a, b) = (run(&s, true), run(&s, false));
    assert!(b.1.frames.is_empty());
    assert_eq!(metrics_bits(&a.0), metrics_bits(&b.0));
    assert_eq!(
        a.1.series.iter().map(row_bits).collect::<Vec<_>>(),
        b.1.series.iter().map(row_bits).collect::<Vec<_>>()
    );
    let m = Simulation::new(&s).unwrap().run(&mut ());
    assert_eq!(metrics_bits(&a.0), metrics_bits(&m));
}

/// A run is a function of its state: a clone taken mid-run and continued ends where the
/// original ends; a run in another thread, concurrently, ends the same; and the step-by-step
/// API (`decide`, `apply`) reproduces the recorded frames.
#[test]
fn clone_threads_and_manual_stepping_agree() {
    let s = with(Method::CbfPerturb, 20.0);
    let reference = run(&s, true);

    let mut sim = Simulation::new(&s).unwrap();
    for _ in 0..317 {
        sim.decide();
        sim.apply();
    }
    let mut twin = sim.clone();
    let (mut ra, mut rb) = (Recorder::new(true), Recorder::new(true));
    let (ma, mb) = (sim.run(&mut ra), twin.run(&mut rb));
    assert_identical("clone", &(ma, ra), &(mb, rb));

    let handles: Vec<_> = (0..2)
        .map(|_| {
            let s = s.clone();
            std::thread::spawn(move || run(&s, true))
        })
        .collect();
    for h in handles {
        assert_identical("thread", &reference, &h.join().unwrap());
    }

    // Manual stepping: the state before the k-th decision is the frame of step k.
    let mut sim = Simulation::new(&s).unwrap();
    let every = s.output_every;
    let mut frames = reference.1.frames.iter();
    for k in 0..=s.steps() {
        sim.decide();
        if k % every == 0 || k == s.steps() {
            let f = frames.next().expect("a frame for this step");
            assert_eq!(f.step, k);
            for (i, r) in f.robots.iter().enumerate() {
                assert_eq!(r.position, sim.positions()[i], "step {k} robot {i}");
                assert_eq!(r.velocity, sim.velocities()[i]);
                assert_eq!(r.phase.to_bits(), sim.phases()[i].to_bits());
                assert_eq!(r.input, sim.decisions()[i].input);
            }
            assert_eq!(
                row_bits(&sim.measure()),
                row_bits(&reference.1.series[k / every])
            );
        }
        if k < s.steps() {
            sim.apply();
        }
    }
    assert!(frames.next().is_none());
}

/// The jitter is a function of the seed: the same seed gives the same start, different seeds
/// different starts (every robot moved, within the amplitude), amplitude 0 the base layout; and
/// different starts give different runs.
#[test]
fn seeds_change_start_positions_and_only_through_the_seed() {
    let base = narrow_passage();
    let seeds = [0u64, 1, 2, 3, 42, 1 << 40];
    let layouts: Vec<Vec<Vec2>> = seeds
        .iter()
        .map(|&k| base.jittered(0.1, k).unwrap().robots)
        .collect();
    for (a, &sa) in seeds.iter().enumerate() {
        assert_eq!(
            base.jittered(0.1, sa).unwrap().robots,
            layouts[a],
            "seed {sa} is not reproducible"
        );
        assert_eq!(base.jittered(0.1, sa).unwrap().seed, sa);
        let moved = layouts[a]
            .iter()
            .zip(&base.robots)
            .filter(|(x, x0)| x != x0)
            .count();
        assert_eq!(
            moved,
            base.robots.len(),
            "seed {sa}: only {moved} robots moved"
        );
        for (x, x0) in layouts[a].iter().zip(&base.robots) {
            assert!((x.x - x0.x).abs() <= 0.1 && (x.y - x0.y).abs() <= 0.1);
        }
        for (b, &sb) in seeds.iter().enumerate().skip(a + 1) {
            let same = layouts[a]
                .iter()
                .zip(&layouts[b])
                .filter(|(x, y)| x == y)
                .count();
            assert_eq!(same, 0, "seeds {sa} and {sb} share {same} start positions");
        }
    }
    assert_eq!(base.jittered(0.0, 9).unwrap().robots, base.robots);
    // Different starts, different runs.
    let mut s1 = base.jittered(0.1, 1).unwrap();
    let mut s2 = base.jittered(0.1, 2).unwrap();
    s1.duration = 10.0;
    s2.duration = 10.0;
    let (a, b) = (run(&s1, false), run(&s2, false));
    assert_ne!(
        a.1.series.iter().map(row_bits).collect::<Vec<_>>(),
        b.1.series.iter().map(row_bits).collect::<Vec<_>>()
    );
}

/// Without jitter the seed only drives the `cbf-perturb` perturbations (and the dither of the
/// robust methods' deadlock response): for the deterministic methods a different seed changes
/// nothing; for `cbf-perturb` it changes the run.
#[test]
fn seed_drives_only_the_perturbations() {
    for method in Method::ALL {
        let mut a = with(method, 10.0);
        let mut b = a.clone();
        a.seed = 7;
        b.seed = 8;
        let (ra, rb) = (run(&a, true), run(&b, true));
        let same = ra.1.frames.iter().map(frame_bits).collect::<Vec<_>>()
            == rb.1.frames.iter().map(frame_bits).collect::<Vec<_>>();
        if method == Method::CbfPerturb {
            assert!(!same, "cbf-perturb: seeds 7 and 8 gave the same run");
        } else if method.uses_symmetry_breaking() {
            // The seed drives the dither once a deadlock is detected; nothing to assert.
        } else {
            assert!(same, "{method}: the seed changed a deterministic run");
            assert_eq!(metrics_bits(&ra.0), metrics_bits(&rb.0));
        }
    }
}

/// A swarm large enough (204 robots) for the neighbour grid and for several decide chunks: two
/// hexagonal blocks on either side of the wall, the leader the robot nearest (5, 8).
fn big_swarm(method: Method, duration: f64) -> Scenario {
    let mut s = narrow_passage();
    let block = |x0: f64| lattice(LatticeKind::Hexagonal, Vec2::new(x0, 0.8), 6 * 17, 6, 1.0);
    s.robots = block(0.8).into_iter().chain(block(9.3)).collect();
    s.leader = (0..s.robots.len())
        .min_by(|&a, &b| {
            s.robots[a]
                .distance(Vec2::new(5.0, 8.0))
                .total_cmp(&s.robots[b].distance(Vec2::new(5.0, 8.0)))
        })
        .unwrap();
    s.method = method;
    s.duration = duration;
    s.validate().expect("valid big swarm");
    s
}

/// The thread count does not change a run: 1, 2 and 3 worker threads give identical metrics,
/// series and frames, on the narrow passage and on a swarm of a few hundred robots (where the
/// robots are decided in several parallel chunks, through the neighbour grid).
#[test]
fn thread_count_does_not_change_the_run() {
    let small = with(Method::CbfPerturb, 20.0);
    let big = big_swarm(Method::CbfCos, 4.0);
    assert!(big.robots.len() > 200, "{}", big.robots.len());
    let robust = big_swarm(Method::CbfRobust, 4.0);
    for s in [small, big, robust] {
        let mut reference = None;
        for threads in [1, 2, 3] {
            let mut sim = Simulation::new(&s).unwrap();
            sim.set_threads(threads).expect("thread pool");
            let mut rec = Recorder::new(true);
            let m = sim.run(&mut rec);
            let out = (m, rec);
            match &reference {
                None => reference = Some(out),
                Some(r) => assert_identical(
                    &format!("{} robots, {threads} threads", s.robots.len()),
                    r,
                    &out,
                ),
            }
        }
    }
}

/// Robots are decided and integrated in parallel chunks; from 65,536 robots the grid rebuild
/// and the obstacle clearance run on the pool too: 1, 2 and 3 threads still give bit-identical
/// states, step by step.
#[test]
fn thread_count_does_not_change_a_large_swarm() {
    for (n, steps) in [(6000, 25), (9000, 4), (66_000, 2)] {
        large_swarm_agrees(n, steps);
    }
}

fn large_swarm_agrees(n: usize, steps: usize) {
    let s = phaseswarm_core::scenario::scaled_passage(n);
    let mut sims: Vec<Simulation> = [1, 2, 3]
        .into_iter()
        .map(|t| {
            let mut sim = Simulation::new(&s).unwrap();
            sim.set_threads(t).expect("thread pool");
            sim
        })
        .collect();
    for step in 0..steps {
        let mut states = Vec::new();
        for sim in &mut sims {
            sim.decide();
            let row = sim.measure();
            let bad = sim.apply();
            let mut b = row_bits(&row);
            for (x, v) in sim.positions().iter().zip(sim.velocities()) {
                b.extend([x.x.to_bits(), x.y.to_bits(), v.x.to_bits(), v.y.to_bits()]);
            }
            b.extend(sim.phases().iter().map(|p| p.to_bits()));
            states.push((bad, b));
        }
        assert!(
            states.windows(2).all(|w| w[0] == w[1]),
            "{n} robots, step {step}: thread counts disagree"
        );
    }
}

/// Every bit of a simulation's per-robot state (positions, velocities, phases, memories) and
/// the leader's heading.
fn state_bits(sim: &Simulation) -> Vec<u64> {
    let mut b = Vec::new();
    for ((x, v), p) in sim
        .positions()
        .iter()
        .zip(sim.velocities())
        .zip(sim.phases())
    {
        b.extend([x.x.to_bits(), x.y.to_bits(), v.x.to_bits(), v.y.to_bits()]);
        b.push(p.to_bits());
    }
    for m in sim.memories() {
        b.extend([m.stuck.to_bits(), m.hold.to_bits(), m.rng]);
    }
    let h = sim.leader_heading();
    b.extend([h.x.to_bits(), h.y.to_bits(), sim.step_index() as u64]);
    b
}

/// The decide stage integrates each robot into a second state buffer, which `apply` swaps in;
/// a copy made between decide and apply has no such buffer and integrates in place (in
/// parallel chunks from 4,096 robots on a pool). Both give the same state bit for bit, step
/// after step, on 1, 2 and 3 threads, for the paper's and the robust methods (memories), and
/// an `apply` without a decide first integrates in place with the last decisions.
#[test]
fn apply_of_the_decided_state_is_the_in_place_integration() {
    let mut robust = narrow_passage();
    robust.method = Method::CbfRobust;
    let large = phaseswarm_core::scenario::scaled_passage(5000);
    for (name, s, steps) in [("narrow", robust, 40), ("5,000 robots", large, 3)] {
        for threads in [1, 2, 3] {
            let mut sim = Simulation::new(&s).unwrap();
            sim.set_threads(threads).expect("thread pool");
            for step in 0..steps {
                sim.decide();
                // The copy shares the pool.
                let mut copy = sim.clone();
                let (a, b) = (sim.apply(), copy.apply());
                let at = format!("{name}, {threads} threads, step {step}");
                assert_eq!(a, b, "{at}");
                assert!(state_bits(&sim) == state_bits(&copy), "{at}: states differ");
                if step == 1 {
                    // No decide: both integrate in place with the decisions of step 1.
                    let mut copy = sim.clone();
                    assert_eq!(sim.apply(), copy.apply());
                    assert!(state_bits(&sim) == state_bits(&copy), "{at}: second apply");
                }
            }
        }
    }
}
