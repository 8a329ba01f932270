//! Batch evaluation of the arrive-and-stay criterion, used to tune and to measure the
//! robust methods (docs/robust-methods.md).
//!
//! ```text
//! cargo run --release -p phaseswarm-scenario --example robust_eval -- \
//!     SETTING METHOD SEED_FROM SEED_COUNT [NAME=VALUE ...]
//! ```
//! SETTING: `gap=2.0`, `robots=40`, `speed=0.08`, or a scenario file path (jitter 0.1 m unless
//! the file sets one). `duration=S` as a NAME=VALUE overrides the duration; `faults.KEY=VALUE`
//! sets a fault key (`faults.failures.leader=true`); `leader_fails_in_gap=1` makes the leader
//! fail when it first stands in the middle of the wall (a pilot run without the failure finds
//! that time per layout); any other NAME is a model parameter.
//!
//! With failures it also prints the takeover (time from the leader's failure until a follower
//! took its role, and until the new leader had passed the failed one along the path), the
//! failure modes of the failed runs, and the runs in which a stopped robot closes the passage
//! (`diagnosis::room_beside` below `r_s + r_so`, counted apart). Two worker threads. Prints one line: successes / runs with the 95 % Wilson
//! interval, the failure counts, the median time to target, min distances, relaxations.
//!
//! Success ("arrived and stayed") and the failure counts are core's diagnosis
//! (`phaseswarm_core::diagnosis`: in the target again `hold` s after arriving, and one connected
//! component then); the scene of `robots=N` is core's `scenes::narrow_passage_robots`, the one
//! a sweep's `robots` axis builds.

use phaseswarm_core::diagnosis::{Diagnosis, room_beside};
use phaseswarm_core::faults::FaultValue;
use phaseswarm_core::path::Path;
use phaseswarm_core::record::QpTag;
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
    let mut in_gap = false;
    for kv in &args[4..] {
        let (k, v) = kv.split_once('=').expect("NAME=VALUE");
        if let Some(key) = k.strip_prefix("faults.") {
            let value = match v {
                "true" => FaultValue::Bool(true),
                "false" => FaultValue::Bool(false),
                _ => v
                    .parse()
                    .map_or_else(|_| FaultValue::Text(v.to_string()), FaultValue::Number),
            };
            base.faults
                .set(key, value)
                .unwrap_or_else(|e| panic!("{e}"));
            continue;
        }
        let v: f64 = v.parse().expect("number");
        if k == "leader_fails_in_gap" {
            in_gap = v != 0.0;
        } else if k == "duration" {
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
        mode: String,
        failed: Vec<usize>,
        closed: bool,
        tight: bool,
        takeover: Option<(f64, usize, usize)>,
        passed: Option<f64>,
        fail_time: Option<f64>,
        where_: String,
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
                    let mut s: Scenario = base.jittered(jitter, seed).expect("jitter");
                    if in_gap {
                        // Pilot: the first time the leader stands in the middle of the wall.
                        let mut p = s.clone();
                        p.faults.failures.leader = false;
                        p.faults.failures.time = None;
                        let mut pilot = Simulation::new(&p).expect("valid");
                        let mid = s.obstacles.iter().find_map(|o| match o {
                            phaseswarm_core::Obstacle::Rect { min, max } if max.y - min.y < 8.0 => {
                                Some(0.5 * (min.x + max.x))
                            }
                            _ => None,
                        });
                        let mid = mid.expect("a wall");
                        while pilot.step(&mut ()) == phaseswarm_core::StepOutcome::Running {
                            if pilot.positions()[s.leader].x >= mid {
                                break;
                            }
                        }
                        s.faults.failures.time = Some(pilot.time());
                    }
                    let mut sim = Simulation::new(&s).expect("valid");
                    let path = Path::new(&s.waypoints);
                    let mut passed = None;
                    let mut taken: Option<(usize, f64)> = None;
                    while sim.step(&mut ()) == phaseswarm_core::StepOutcome::Running {
                        if passed.is_some() {
                            continue;
                        }
                        if let Some(t) = sim.takeover() {
                            let origin = *taken.get_or_insert_with(|| {
                                (t.leader, path.nearest_arc_length(sim.positions()[s.leader]))
                            });
                            let x = sim.positions()[sim.leader()];
                            if path.nearest_arc_length(x) > origin.1 + 0.5 {
                                passed = Some(sim.time());
                            }
                        }
                    }
                    let m = sim.metrics().clone();
                    let d = *sim.diagnosis().expect("a finished run has a diagnosis");
                    let failed: Vec<usize> = sim
                        .decisions()
                        .iter()
                        .enumerate()
                        .filter(|(_, d)| d.qp == QpTag::Failed)
                        .map(|(j, _)| j)
                        .collect();
                    let p = &s.params;
                    let need = p.safety_distance + p.obstacle_safety_distance;
                    let vanish =
                        s.faults.failures.mode == phaseswarm_core::faults::FailureKind::Vanish;
                    let closed = !vanish
                        && failed
                            .iter()
                            .any(|&j| room_beside(&s.obstacles, sim.positions()[j], 10.0) < need);
                    let tight_need = p.safety_distance + 2.0 * p.obstacle_safety_distance;
                    let tight = !vanish
                        && failed.iter().any(|&j| {
                            room_beside(&s.obstacles, sim.positions()[j], 10.0) < tight_need
                        });
                    let report = sim.fault_report();
                    let where_ = failed
                        .iter()
                        .map(|&j| {
                            let x = sim.positions()[j];
                            let room = room_beside(&s.obstacles, x, 10.0);
                            format!("({:.2}, {:.2}) room {room:.2}", x.x, x.y)
                        })
                        .collect::<Vec<_>>()
                        .join("; ");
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
                        mode: d.mode.to_string(),
                        failed,
                        closed,
                        tight,
                        takeover: sim.takeover().map(|t| (t.time, t.leader, t.winners)),
                        passed,
                        fail_time: report.and_then(|r| r.leader_failed_time),
                        where_,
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
    if r.iter().any(|o| !o.failed.is_empty()) {
        let closed = r.iter().filter(|o| o.closed).count();
        let open: Vec<&Out> = r.iter().filter(|o| !o.closed).collect();
        let ok_open = open.iter().filter(|o| o.ok).count();
        let (lo, hi) = wilson(ok_open, open.len().max(1));
        let mut modes = std::collections::BTreeMap::<String, usize>::new();
        for o in r.iter().filter(|o| !o.ok) {
            *modes.entry(o.mode.clone()).or_default() += 1;
        }
        let mut delays: Vec<f64> = r
            .iter()
            .filter_map(|o| Some(o.takeover?.0 - o.fail_time?))
            .collect();
        delays.sort_by(f64::total_cmp);
        let mut pass: Vec<f64> = r
            .iter()
            .filter_map(|o| Some(o.passed? - o.fail_time?))
            .collect();
        pass.sort_by(f64::total_cmp);
        let med = |v: &[f64]| {
            if v.is_empty() {
                f64::NAN
            } else {
                v[v.len() / 2]
            }
        };
        let multi = r
            .iter()
            .filter(|o| o.takeover.is_some_and(|t| t.2 > 1))
            .count();
        let mut ft: Vec<f64> = r.iter().filter_map(|o| o.fail_time).collect();
        ft.sort_by(f64::total_cmp);
        println!(
            "  faults: passage closed by a stopped robot in {closed} runs; the others {ok_open}/{} = {:.1}% [{:.1}, {:.1}] | failure modes {:?} | takeovers {} (max delay {:.2} s, median {:.2} s, >1 winner in {multi}) | new leader passed the failed one in {} runs, median {:.1} s after the failure | leader failure time median {:.1} s [{:.1}, {:.1}]",
            open.len(),
            100.0 * ok_open as f64 / open.len().max(1) as f64,
            100.0 * lo,
            100.0 * hi,
            modes,
            delays.len(),
            delays.last().copied().unwrap_or(f64::NAN),
            med(&delays),
            pass.len(),
            med(&pass),
            med(&ft),
            ft.first().copied().unwrap_or(f64::NAN),
            ft.last().copied().unwrap_or(f64::NAN),
        );
        let tight: Vec<&Out> = r.iter().filter(|o| o.tight).collect();
        let tight_ok = tight.iter().filter(|o| o.ok).count();
        let loose: Vec<&Out> = r.iter().filter(|o| !o.tight).collect();
        let loose_ok = loose.iter().filter(|o| o.ok).count();
        let (a, b) = wilson(loose_ok, loose.len().max(1));
        println!(
            "  a stopped robot with room beside it below r_s + 2 r_so: {} runs, {tight_ok} arrived and stayed; the other {} runs: {loose_ok} = {:.1}% [{:.1}, {:.1}]",
            tight.len(),
            loose.len(),
            100.0 * loose_ok as f64 / loose.len().max(1) as f64,
            100.0 * a,
            100.0 * b
        );
        if std::env::var("VERBOSE").is_ok() {
            for o in r.iter().filter(|o| !o.ok) {
                println!(
                    "  seed {} {} failed {:?} at {} closed {} takeover {:?} passed {:?}",
                    o.seed, o.mode, o.failed, o.where_, o.closed, o.takeover, o.passed
                );
            }
        }
    }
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
