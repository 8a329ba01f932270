//! Batch evaluation of the arrive-and-stay criterion, used to tune and to measure the
//! robust methods (docs/robust-methods.md).
//!
//! ```text
//! cargo run --release -p phaseswarm-scenario --example robust_eval -- \
//!     SETTING METHOD SEED_FROM SEED_COUNT [NAME=VALUE ...]
//! ```
//! SETTING: `gap=2.0`, `robots=40`, `speed=0.08`, or a scenario file path (jitter 0.1 m unless
//! the file sets one). `duration=S` as a NAME=VALUE overrides the duration; any other NAME is a
//! model parameter. Two worker threads. Prints one line: successes / runs with the 95 % Wilson
//! interval, the failure counts, the median time to target, min distances, relaxations.
//!
//! Success ("arrived and stayed") and the failure counts are core's diagnosis
//! (`phaseswarm_core::diagnosis`: in the target again `hold` s after arriving, and one connected
//! component then); the scene of `robots=N` is core's `scenes::narrow_passage_robots`, the one
//! a sweep's `robots` axis builds.

use phaseswarm_core::diagnosis::Diagnosis;
use phaseswarm_core::scenario::narrow_passage_with_gap;
use phaseswarm_core::scenes::narrow_passage_robots;
use phaseswarm_core::{Method, Scenario, Simulation, Vec2};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// An ASCII map of the final state (debugging): `L` leader, `o` follower, `#` obstacle.
fn dump(sim: &Simulation, d: &Diagnosis) {
    let s = sim.scenario();
    let (lo, hi) = s.field;
    let res = 0.5;
    let (nx, ny) = (
        ((hi.x - lo.x) / res) as usize + 1,
        ((hi.y - lo.y) / res) as usize + 1,
    );
    let mut g = vec![vec![' '; nx]; ny];
    for (iy, row) in g.iter_mut().enumerate() {
        for (ix, c) in row.iter_mut().enumerate() {
            let p = lo + Vec2::new(ix as f64 * res, iy as f64 * res);
            if s.obstacles.iter().any(|o| o.nearest(p).distance <= 0.0) {
                *c = '#';
            }
        }
    }
    for (i, p) in sim.positions().iter().enumerate() {
        let ix = ((p.x - lo.x) / res).round() as usize;
        let iy = ((p.y - lo.y) / res).round() as usize;
        if iy < ny && ix < nx {
            g[iy][ix] = if i == s.leader {
                'L'
            } else if g[iy][ix] == 'o' {
                '8'
            } else {
                'o'
            };
        }
    }
    let t = s.target;
    let (ix, iy) = (((t.x - lo.x) / res) as usize, ((t.y - lo.y) / res) as usize);
    if iy < ny && ix < nx && g[iy][ix] == ' ' {
        g[iy][ix] = 'T';
    }
    for row in g.iter().rev() {
        eprintln!("|{}|", row.iter().collect::<String>());
    }
    eprintln!(
        "t = {:.1}, entered {:?}, arrived and stayed {}, {}, memories holding: {}",
        sim.time(),
        sim.metrics().success_time,
        d.facts.arrived_and_stayed,
        d.mode,
        sim.memories().iter().filter(|m| m.hold > 0.0).count()
    );
}

fn wilson(k: usize, n: usize) -> (f64, f64) {
    let (k, n, z) = (k as f64, n as f64, 1.959964f64);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    (c - h, c + h)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        eprintln!("usage: robust_eval SETTING METHOD SEED_FROM SEED_COUNT [NAME=VALUE ...]");
        std::process::exit(2);
    }
    let method = Method::from_name(&args[1]).expect("method");
    let from: u64 = args[2].parse().expect("seed");
    let count: u64 = args[3].parse().expect("count");
    let (mut base, jitter) = if let Some(g) = args[0].strip_prefix("gap=") {
        (narrow_passage_with_gap(g.parse().unwrap()), 0.1)
    } else if let Some(n) = args[0].strip_prefix("robots=") {
        let mut s = narrow_passage_with_gap(2.5);
        s.robots = narrow_passage_robots(n.parse().unwrap()).unwrap_or_else(|e| panic!("{e}"));
        (s, 0.1)
    } else if let Some(v) = args[0].strip_prefix("speed=") {
        let mut s = narrow_passage_with_gap(2.5);
        s.cruise_speed = v.parse().unwrap();
        (s, 0.1)
    } else {
        let spec = phaseswarm_scenario::load_spec(std::path::Path::new(&args[0]))
            .unwrap_or_else(|e| panic!("{e}"));
        let j = if spec.jitter > 0.0 { spec.jitter } else { 0.1 };
        (spec.base, j)
    };
    base.method = method;
    for kv in &args[4..] {
        let (k, v) = kv.split_once('=').expect("NAME=VALUE");
        let v: f64 = v.parse().expect("number");
        if k == "duration" {
            base.duration = v;
        } else {
            base.params.set(k, v).unwrap_or_else(|e| panic!("{e}"));
        }
    }
    struct Out {
        seed: u64,
        ok: bool,
        reached: Option<f64>,
        split: bool,
        pair: f64,
        clear: f64,
        relaxed: u64,
        max_relax: f64,
        stalled: bool,
    }
    let results: Mutex<Vec<Out>> = Mutex::new(Vec::new());
    let next = AtomicUsize::new(0);
    let threads: usize = std::env::var("JOBS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    std::thread::scope(|sc| {
        for _ in 0..threads {
            sc.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst) as u64;
                    if k >= count {
                        break;
                    }
                    let seed = from + k;
                    let s: Scenario = base.jittered(jitter, seed).expect("jitter");
                    let mut sim = Simulation::new(&s).expect("valid");
                    let m = sim.run(&mut ());
                    let d = *sim.diagnosis().expect("a finished run has a diagnosis");
                    if std::env::var("DUMP")
                        .ok()
                        .and_then(|v| v.parse::<u64>().ok())
                        == Some(seed)
                    {
                        dump(&sim, &d);
                    }
                    results.lock().unwrap().push(Out {
                        seed,
                        ok: d.facts.arrived_and_stayed,
                        reached: m.success_time,
                        split: d.facts.final_components > 1,
                        pair: m.min_pair_distance.value,
                        clear: m.min_obstacle_clearance.value,
                        relaxed: m.qp_relaxed_count,
                        max_relax: m.max_relaxation,
                        stalled: m.stall_time.is_some(),
                    });
                }
            });
        }
    });
    let mut r = results.into_inner().unwrap();
    r.sort_by_key(|o| o.seed);
    let n = r.len();
    let k = r.iter().filter(|o| o.ok).count();
    let (lo, hi) = wilson(k, n);
    let mut times: Vec<f64> = r.iter().filter_map(|o| o.reached).collect();
    times.sort_by(f64::total_cmp);
    let median = if times.is_empty() {
        f64::NAN
    } else {
        times[times.len() / 2]
    };
    let reached = r.iter().filter(|o| o.reached.is_some()).count();
    let split = r.iter().filter(|o| !o.ok && o.split).count();
    let stalled = r.iter().filter(|o| !o.ok && o.stalled).count();
    let pair = r.iter().map(|o| o.pair).fold(f64::INFINITY, f64::min);
    let clear = r.iter().map(|o| o.clear).fold(f64::INFINITY, f64::min);
    let relaxed: u64 = r.iter().map(|o| o.relaxed).sum();
    let relaxed_runs = r.iter().filter(|o| o.relaxed > 0).count();
    let max_relax = r.iter().map(|o| o.max_relax).fold(0.0, f64::max);
    let fails: Vec<String> = r
        .iter()
        .filter(|o| !o.ok)
        .take(12)
        .map(|o| o.seed.to_string())
        .collect();
    println!(
        "{} {} seeds {}..{}: {k}/{n} = {:.1}% [{:.1}, {:.1}] | reached {reached} | fail: split {split} stalled {stalled} | median t {median:.1} s | min pair {pair:.7} clear {clear:.7} | relaxed {relaxed} steps in {relaxed_runs} runs, max t* {max_relax:.3e} | failing {}",
        args[0],
        method,
        from,
        from + count - 1,
        100.0 * k as f64 / n as f64,
        100.0 * lo,
        100.0 * hi,
        fails.join(",")
    );
}
