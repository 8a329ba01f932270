//! The paper's safety claims (Section 4, Fig. 6), end to end on the built-in narrow passage,
//! over the full 200 s (10,000 control steps):
//!
//! * `forces` (Eq. 2, no CBF) lets the minimum pair distance fall below r_s (Fig. 6a);
//! * `cbf` and `cbf-cos` keep every pair at `≥ r_s − 1e-6` and every robot at `≥ r_so − 1e-6` from
//!   every obstacle at every step (Fig. 6b; requirement (ii)), on the paper's layout and on two
//!   jittered layouts.
//!
//! The distances are measured twice: by the simulator's own [`RunMetrics`], and independently
//! here, by brute force over all pairs and all obstacles at every step of a step-by-step run;
//! the two must agree exactly. The deadlock/success claims (Fig. 7–9, requirement (iii)) are
//! measured results, not invariants: they are printed (`--nocapture`), and pinned by the golden
//! test and the diagnosis tests.

use phaseswarm_core::metrics::Termination;
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, ObstacleCbf, RunMetrics, Scenario, Simulation};

const TOL: f64 = 1e-6;

/// Smallest pair distance and obstacle clearance over every step, by brute force.
fn brute_force_minima(s: &Scenario) -> (f64, f64) {
    let mut sim = Simulation::new(s).expect("valid scenario");
    let (mut pair, mut clear) = (f64::INFINITY, f64::INFINITY);
    for k in 0..=s.steps() {
        let x = sim.positions();
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                pair = pair.min(x[i].distance(x[j]));
            }
            for o in &s.obstacles {
                clear = clear.min(o.nearest(x[i]).distance);
            }
        }
        if k == s.steps() {
            break;
        }
        sim.decide();
        assert!(sim.apply().is_none(), "non-finite state at step {k}");
    }
    (pair, clear)
}

fn run(method: Method, jitter_seed: Option<u64>) -> (Scenario, RunMetrics, (f64, f64)) {
    let mut s = narrow_passage();
    if let Some(seed) = jitter_seed {
        s = s.jittered(0.1, seed).expect("jitter");
    }
    s.method = method;
    let m = Simulation::new(&s).expect("valid scenario").run(&mut ());
    let brute = brute_force_minima(&s);
    let layout = jitter_seed.map_or("paper layout".to_string(), |k| {
        format!("jitter 0.1 seed {k}")
    });
    eprintln!(
        "{method:>11} ({layout}): min pair {:.9} m at t = {:.2} s (r_s = {}), min clearance {:.9} m at t = {:.2} s (r_so = {}), \
         success {:?}, stall {:?}, final centre distance {:.3} m, relaxed QPs {} (max t* {:.3e})",
        m.min_pair_distance.value,
        m.min_pair_distance.t,
        s.params.safety_distance,
        m.min_obstacle_clearance.value,
        m.min_obstacle_clearance.t,
        s.params.obstacle_safety_distance,
        m.success_time,
        m.stall_time,
        m.final_center_distance,
        m.qp_relaxed_count,
        m.max_relaxation
    );
    assert_eq!(m.termination, Termination::Completed, "{method} ({layout})");
    assert_eq!(m.steps, 10_000, "{method} ({layout}): not a full 200 s run");
    // The simulator's metrics are the brute-force minima (bitwise for pairs; the clearance may
    // come from what the robots sensed, which is the same distance query).
    assert_eq!(
        m.min_pair_distance.value.to_bits(),
        brute.0.to_bits(),
        "{method} ({layout}): metrics {} vs brute force {}",
        m.min_pair_distance.value,
        brute.0
    );
    assert_eq!(
        m.min_obstacle_clearance.value.to_bits(),
        brute.1.to_bits(),
        "{method} ({layout}): metrics {} vs brute force {}",
        m.min_obstacle_clearance.value,
        brute.1
    );
    (s, m, brute)
}

fn assert_safe(method: Method, jitter_seed: Option<u64>) {
    let (s, m, (pair, clear)) = run(method, jitter_seed);
    let p = &s.params;
    assert!(
        pair >= p.safety_distance - TOL,
        "{method} {jitter_seed:?}: pair distance {pair} < r_s = {} (at t = {})",
        p.safety_distance,
        m.min_pair_distance.t
    );
    assert!(
        clear >= p.obstacle_safety_distance - TOL,
        "{method} {jitter_seed:?}: clearance {clear} < r_so = {} (at t = {})",
        p.obstacle_safety_distance,
        m.min_obstacle_clearance.t
    );
    // Not vacuous: the swarm does get crowded (within 10 cm of r_s) and near the walls.
    assert!(
        pair < p.safety_distance + 0.1,
        "{method} {jitter_seed:?}: the swarm never got close ({pair})"
    );
    assert!(
        clear < p.obstacle_safety_distance + 0.2,
        "{method} {jitter_seed:?}: never near a wall ({clear})"
    );
}

/// Fig. 6a: without the CBF the safety distance is violated.
#[test]
fn forces_violate_the_safety_distance() {
    let (s, m, (pair, _)) = run(Method::Forces, None);
    assert!(
        pair < s.params.safety_distance,
        "forces: min pair distance {pair} is not below r_s = {}",
        s.params.safety_distance
    );
    assert_eq!(m.qp_relaxed_count, 0, "forces solves no QP");
}

/// Fig. 6b for `cbf` (the deadlock-prone baseline), on three layouts.
#[test]
fn cbf_keeps_the_safety_distances() {
    for seed in [None, Some(1), Some(2)] {
        assert_safe(Method::Cbf, seed);
    }
}

/// Fig. 6b for the paper's method `cbf-cos`, on three layouts.
#[test]
fn cbf_cos_keeps_the_safety_distances() {
    for seed in [None, Some(1), Some(2)] {
        assert_safe(Method::CbfCos, seed);
    }
}

/// `forces` on the jittered layouts also violates r_s (and still reaches the target);
/// `cbf-perturb` keeps both safety distances; the `fixed-point` reading of the obstacle CBF
/// keeps r_s but lets `cbf` dip slightly inside r_so (its known weakness at flat walls,
/// `cbf_safety.rs`), by less than 1 mm here.
#[test]
fn other_methods_and_readings() {
    for seed in [1, 2] {
        let (s, m, (pair, _)) = run(Method::Forces, Some(seed));
        assert!(
            pair < s.params.safety_distance,
            "forces seed {seed}: {pair} not below r_s"
        );
        assert!(m.success_time.is_some(), "forces seed {seed}: {m:?}");
    }
    assert_safe(Method::CbfPerturb, None);
    for method in [Method::Cbf, Method::CbfCos] {
        let mut s = narrow_passage();
        s.method = method;
        s.obstacle_cbf = ObstacleCbf::FixedPoint;
        let m = Simulation::new(&s).unwrap().run(&mut ());
        let p = &s.params;
        eprintln!(
            "{method:>11} (obstacle CBF fixed-point): min pair {:.9} m, min clearance {:.9} m (r_so = {}), success {:?}, stall {:?}",
            m.min_pair_distance.value,
            m.min_obstacle_clearance.value,
            p.obstacle_safety_distance,
            m.success_time,
            m.stall_time
        );
        assert!(
            m.min_pair_distance.value >= p.safety_distance - TOL,
            "{method}: {m:?}"
        );
        let clear = m.min_obstacle_clearance.value;
        assert!(
            clear > p.obstacle_safety_distance - 1e-3,
            "{method}: clearance {clear}"
        );
        if method == Method::Cbf {
            assert!(
                clear < p.obstacle_safety_distance - TOL,
                "cbf fixed-point: expected the known dip inside r_so, got {clear}"
            );
        }
    }
}
