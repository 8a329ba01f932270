//! A crowd: every robot pushed towards the centroid.

use super::*;

#[derive(Debug, Clone, Copy, Default)]
struct CrowdRun {
    min_h: f64,
    min_dist: f64,
    min_dist_between: f64,
    /// Steps in which some robot's QP was relaxed.
    relaxed: usize,
}

fn run_crowd(x0: &[Vec2], v0: &[Vec2], push: f64, p: &ModelParams, steps: usize) -> CrowdRun {
    let n = x0.len();
    let ctrl = follower_controller(*p, Method::Cbf, ObstacleCbf::Surface);
    let (sensor, disc, sub) = sensing(p, Integrator::Zoh);
    let (mut x, mut v) = (x0.to_vec(), v0.to_vec());
    let phases = vec![0.0; n];
    let mut obs = Observation::default();
    let mut rows: Vec<HalfPlane> = Vec::new();
    let mut out = CrowdRun {
        min_h: f64::INFINITY,
        min_dist: f64::INFINITY,
        min_dist_between: f64::INFINITY,
        relaxed: 0,
    };
    let pair_min = |x: &[Vec2], v: &[Vec2]| {
        let (mut h, mut d) = (f64::INFINITY, f64::INFINITY);
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                h = h.min(robot_barrier(x[j] - x[i], v[j] - v[i], p));
                d = d.min(x[i].distance(x[j]));
            }
        }
        (h, d)
    };
    let mut u = vec![Vec2::ZERO; n];
    for k in 0..=steps {
        let (h, d) = pair_min(&x, &v);
        out.min_h = out.min_h.min(h);
        out.min_dist = out.min_dist.min(d);
        if k == steps {
            break;
        }
        let centroid = x.iter().fold(Vec2::ZERO, |a, b| a + *b) / n as f64;
        let snap = leaderless(&x, &v, &phases, &[]);
        let mut all_solved = true;
        for i in 0..n {
            sensor.observe(&snap, i, &mut obs);
            let towards = (centroid - x[i]).try_unit(1e-9).unwrap_or(Vec2::ZERO);
            let dec = ctrl.filter(&follower(x[i], v[i]), &obs, towards * push, &mut rows);
            all_solved &= dec.qp == QpTag::Solved;
            u[i] = dec.input;
        }
        out.relaxed += usize::from(!all_solved);
        let (mut xs, mut vs) = (x.clone(), v.clone());
        for _ in 0..SUB {
            for i in 0..n {
                (xs[i], vs[i]) = sub.step(xs[i], vs[i], u[i]);
            }
            out.min_dist_between = out.min_dist_between.min(pair_min(&xs, &vs).1);
        }
        for i in 0..n {
            (x[i], v[i]) = disc.step(x[i], v[i], u[i]);
        }
    }
    out
}

/// 3 to 12 robots in a random cluster, all pushed at the centroid with 40 N: several CBF rows
/// per QP. Asserted for every run in which every QP was solved exactly (the premise of the CBF
/// guarantee; a relaxed QP gives up the guarantee by design): `h ≥ −1e-9` for every pair at
/// every step and distance `≥ r_s − 1e-6`, also between instants. Most runs must qualify.
#[test]
fn crowd_pushed_to_its_centroid_stays_safe() {
    let p = ModelParams {
        k_f: 0.0,
        k_p: 0.0,
        ..ModelParams::default()
    };
    let mut rng = Rng(0xC0_0D);
    let (mut worst_h, mut worst_d, mut relaxed_steps, mut clean_runs) =
        (f64::INFINITY, f64::INFINITY, 0, 0);
    let mut failures = Vec::new();
    for idx in 0..40 {
        let n = 3 + idx % 10;
        let mut x: Vec<Vec2> = Vec::new();
        while x.len() < n {
            let c = Vec2::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
            if x.iter().all(|y| y.distance(c) >= p.safety_distance + 0.05) {
                x.push(c);
            }
        }
        let v: Vec<Vec2> = (0..n)
            .map(|_| rng.unit_vec() * rng.uniform(0.0, 1.0))
            .collect();
        let r = run_crowd(&x, &v, 40.0, &p, STEPS);
        worst_h = worst_h.min(r.min_h);
        worst_d = worst_d.min(r.min_dist.min(r.min_dist_between));
        relaxed_steps += r.relaxed;
        if r.relaxed > 0 {
            eprintln!(
                "crowd #{idx} (n = {n}) relaxed a QP at {} steps: {r:?}",
                r.relaxed
            );
            continue;
        }
        clean_runs += 1;
        if r.min_h < -H_TOL || r.min_dist.min(r.min_dist_between) < p.safety_distance - D_TOL {
            failures.push(format!(
                "crowd #{idx} (n = {n}): {r:?}\n    x = {x:?}\n    v = {v:?}"
            ));
        }
    }
    eprintln!(
        "crowd: 40 clusters, worst h = {worst_h:e}, min distance {worst_d:.6}, steps with a relaxed QP: {relaxed_steps}"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(
        clean_runs >= 30,
        "only {clean_runs} of 40 crowd runs solved every QP exactly"
    );
    assert!(
        worst_d < p.safety_distance + 5e-3,
        "the crowd never came within 5 mm of r_s: {worst_d}"
    );
}
