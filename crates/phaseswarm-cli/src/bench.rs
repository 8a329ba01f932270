//! `phaseswarm bench`: simulation speed and memory on scaled narrow passages.
//!
//! For every swarm size N and thread count T: warm up, then time `repeats` batches of `steps`
//! steps (decide, measure, apply) and report the median and the spread of robot-steps per second,
//! nanoseconds per robot-step, the time per stage, the mean number of neighbours, the heap held
//! by the simulation and the process's peak resident memory. Ratios are against the first
//! configuration measured in the same run (cost per robot-step) and against T = 1 (speed-up).
//!
//! Also the CPU time per robot-step, summed over every thread of the process (Linux:
//! `/proc/self/task/*/schedstat`, nanoseconds): on a machine shared with other work, time
//! slicing stretches the wall clock but not the CPU time, so CPU ns at T = 2 against T = 1 shows
//! what a second thread costs in stalls, waiting and overhead, whatever the load. The speed-up
//! two free cores would give is about `2 × cpu(T=1) / cpu(T=2)` when the pool is busy; the
//! serial parts are not in that ratio (see `scripts/bench-instructions.sh`, part `threads`).

use anyhow::{Context, Result, bail};
use phaseswarm_core::scenario::scaled_passage;
use phaseswarm_core::{Method, Simulation};
use phaseswarm_runs::sweep::records::num;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `phaseswarm bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Swarm sizes (repeatable); default 1,000, 10,000 and 100,000.
    #[arg(long = "robots", value_name = "N")]
    robots: Vec<usize>,
    /// Thread counts (repeatable); default 1.
    #[arg(long = "threads", value_name = "T")]
    threads: Vec<usize>,
    /// Steps per timed batch.
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// Timed batches (the median and spread are over these).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Untimed steps before timing.
    #[arg(long, default_value_t = 20)]
    warmup: usize,
    /// Method to run.
    #[arg(long, default_value = "cbf-cos")]
    method: String,
    /// Also write the table as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
}

/// One measured configuration.
struct Row {
    n: usize,
    threads: usize,
    median: f64,
    min: f64,
    max: f64,
    stages: [f64; 4],
    /// CPU nanoseconds per robot-step, all threads (`None` without /proc).
    cpu_ns: Option<f64>,
    neighbors: f64,
    heap_per_robot: f64,
    peak_rss: Option<u64>,
}

/// Peak resident set size of this process (bytes), from /proc/self/status.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// CPU time (ns) used so far by the live threads of this process, from
/// `/proc/self/task/*/schedstat` (its first field); `None` where that is not available.
fn process_cpu_ns() -> Option<u64> {
    let mut total = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        total += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total)
}

fn measure(n: usize, threads: usize, method: Method, a: &BenchArgs) -> Result<Row> {
    let mut s = scaled_passage(n);
    s.method = method;
    let mut sim = Simulation::new(&s).map_err(|e| anyhow::anyhow!("{e}"))?;
    drop(s);
    sim.set_threads(threads)
        .context("cannot start the thread pool")?;
    let step = |sim: &mut Simulation| {
        sim.decide();
        std::hint::black_box(sim.measure());
        sim.apply();
    };
    for _ in 0..a.warmup {
        step(&mut sim);
    }
    let mut rates = Vec::with_capacity(a.repeats);
    let mut stage_total = [0.0; 4];
    let mut stepped = 0u64;
    let mut cpu_total = Some(0u64);
    for _ in 0..a.repeats {
        sim.enable_timing(true);
        let cpu0 = process_cpu_ns();
        let t0 = Instant::now();
        for _ in 0..a.steps {
            sim.decide();
            let tm = Instant::now();
            std::hint::black_box(sim.measure());
            let measure = tm.elapsed().as_secs_f64();
            let ta = Instant::now();
            sim.apply();
            stage_total[2] += measure;
            stage_total[3] += ta.elapsed().as_secs_f64();
        }
        let dt = t0.elapsed().as_secs_f64();
        cpu_total = match (cpu_total, cpu0, process_cpu_ns()) {
            (Some(t), Some(c0), Some(c1)) => Some(t + c1.saturating_sub(c0)),
            _ => None,
        };
        let st = sim.stage_times().expect("timing on");
        stage_total[0] += st.sense.as_secs_f64();
        stage_total[1] += st.decide.as_secs_f64();
        stepped += a.steps as u64;
        rates.push((n * a.steps) as f64 / dt);
    }
    rates.sort_by(f64::total_cmp);
    let per_step = |t: f64| 1e9 * t / (stepped as f64 * n as f64);
    Ok(Row {
        n,
        threads,
        median: rates[rates.len() / 2],
        min: rates[0],
        max: rates[rates.len() - 1],
        stages: stage_total.map(per_step),
        cpu_ns: cpu_total.map(|c| c as f64 / (stepped as f64 * n as f64)),
        neighbors: sim.mean_neighbors(),
        heap_per_robot: sim.heap_bytes() as f64 / n as f64,
        peak_rss: peak_rss(),
    })
}

/// Run `phaseswarm bench`.
pub fn bench(a: BenchArgs) -> Result<()> {
    let method = Method::from_name(&a.method).ok_or_else(|| {
        anyhow::anyhow!(
            "--method: unknown method \"{}\" (expected one of: {})",
            a.method,
            Method::ALL.map(|m| m.name()).join(", ")
        )
    })?;
    if a.steps == 0 || a.repeats == 0 {
        bail!("--steps and --repeats must be at least 1");
    }
    let sizes = if a.robots.is_empty() {
        vec![1_000, 10_000, 100_000]
    } else {
        a.robots.clone()
    };
    if let Some(n) = sizes
        .iter()
        .find(|&&n| !(2..=phaseswarm_core::scenario::MAX_ROBOTS).contains(&n))
    {
        bail!(
            "--robots {n}: must be between 2 and {}",
            phaseswarm_core::scenario::MAX_ROBOTS
        );
    }
    // Open the CSV destination first, so a bad path fails before minutes of measuring.
    let mut csv_file = match &a.csv {
        Some(p) => Some(phaseswarm_runs::atomic::AtomicFile::create(p)?),
        None => None,
    };
    let threads = if a.threads.is_empty() {
        vec![1]
    } else {
        a.threads.clone()
    };
    if threads.contains(&0) {
        bail!("--threads must be at least 1");
    }
    say!(
        "phaseswarm bench: method {method}, scaled narrow passage, {} batches of {} steps after {} warm-up steps; {} cores available",
        a.repeats,
        a.steps,
        a.warmup,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    say!(
        "{:>9} {:>3} {:>14} {:>21} {:>10} {:>30} {:>10} {:>6} {:>10} {:>12} {:>8} {:>8}",
        "N",
        "T",
        "robot-steps/s",
        "spread (min..max)",
        "ns/r-step",
        "sense/decide/measure/apply ns",
        "CPU ns/r-s",
        "nbrs",
        "heap B/r",
        "peak RSS",
        "vs first",
        "speedup"
    );
    let mut rows: Vec<Row> = Vec::new();
    let mut csv = String::from(
        "robots,threads,robot_steps_per_s_median,robot_steps_per_s_min,robot_steps_per_s_max,ns_per_robot_step,sense_ns,decide_ns,measure_ns,apply_ns,mean_neighbors,heap_bytes_per_robot,peak_rss_bytes,cpu_ns_per_robot_step\n",
    );
    for &n in &sizes {
        for &t in &threads {
            let r = measure(n, t, method, &a)?;
            let ns = 1e9 / r.median;
            let first = rows.first().map_or(1.0, |f| ns / (1e9 / f.median));
            let speedup = rows
                .iter()
                .find(|b| b.n == n && b.threads == 1)
                .map_or("—".to_string(), |b| {
                    format!("{:.2}×", r.median / b.median)
                });
            let rss = r
                .peak_rss
                .map_or("?".to_string(), |b| format!("{:.1} MB", b as f64 / 1e6));
            say!(
                "{:>9} {:>3} {:>14.0} {:>21} {:>10.1} {:>30} {:>10} {:>6.2} {:>10.0} {:>12} {:>7.2}× {:>8}",
                n,
                t,
                r.median,
                format!("{:.2e}..{:.2e}", r.min, r.max),
                ns,
                format!(
                    "{:.0}/{:.0}/{:.0}/{:.0}",
                    r.stages[0], r.stages[1], r.stages[2], r.stages[3]
                ),
                r.cpu_ns.map_or("?".to_string(), |c| format!("{c:.1}")),
                r.neighbors,
                r.heap_per_robot,
                rss,
                first,
                speedup
            );
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                n,
                t,
                num(r.median),
                num(r.min),
                num(r.max),
                num(ns),
                num(r.stages[0]),
                num(r.stages[1]),
                num(r.stages[2]),
                num(r.stages[3]),
                num(r.neighbors),
                num(r.heap_per_robot),
                r.peak_rss.map_or(String::new(), |b| b.to_string()),
                r.cpu_ns.map_or(String::new(), num)
            );
            rows.push(r);
        }
    }
    say!(
        "(stages: sense = neighbour-grid rebuild; decide = per-robot observation, forces, CBF rows, QP and integration; apply = the swap of the integrated state; CPU ns = all threads' CPU time per robot-step, which other load on the machine does not stretch; peak RSS is the process's high-water mark so far)"
    );
    if let (Some(mut f), Some(path)) = (csv_file.take(), &a.csv) {
        use std::io::Write as _;
        f.writer().write_all(csv.as_bytes())?;
        f.commit()?;
        say!("wrote {}", path.display());
    }
    Ok(())
}
