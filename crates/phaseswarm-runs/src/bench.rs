//! Simulation speed and memory on scaled narrow passages: what `phaseswarm bench` measures and
//! prints.
//!
//! For a swarm size N and a thread count T: warm up, then time `repeats` batches of `steps`
//! steps (decide, measure, apply) and report the median and the spread of robot-steps per second,
//! nanoseconds per robot-step, the time per stage, the mean number of neighbours, the heap held
//! by the simulation and the process's peak resident memory.
//!
//! Also the CPU time per robot-step, summed over every thread of the process (Linux:
//! `/proc/self/task/*/schedstat`, nanoseconds): on a machine shared with other work, time
//! slicing stretches the wall clock but not the CPU time, so CPU ns at T = 2 against T = 1 shows
//! what a second thread costs in stalls, waiting and overhead, whatever the load. The speed-up
//! two free cores would give is about `2 × cpu(T=1) / cpu(T=2)` when the pool is busy; the
//! serial parts are not in that ratio (see `scripts/bench-instructions.sh`, part `threads`).

use crate::atomic::AtomicFile;
use crate::error::{Context, Result, bad};
use crate::sweep::records::num;
use phaseswarm_core::scenario::scaled_passage;
use phaseswarm_core::{Method, Simulation};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How a configuration is timed.
#[derive(Debug, Clone, Copy)]
pub struct BenchSettings {
    /// Steps per timed batch.
    pub steps: usize,
    /// Timed batches (the median and spread are over these).
    pub repeats: usize,
    /// Untimed steps before timing.
    pub warmup: usize,
}

/// The header of the CSV table, one [`Measurement::csv_line`] a row.
pub const CSV_HEADER: &str = "robots,threads,robot_steps_per_s_median,robot_steps_per_s_min,robot_steps_per_s_max,ns_per_robot_step,sense_ns,decide_ns,measure_ns,apply_ns,mean_neighbors,heap_bytes_per_robot,peak_rss_bytes,cpu_ns_per_robot_step\n";

impl Measurement {
    /// The CSV row of this measurement (with its newline).
    pub fn csv_line(&self) -> String {
        let r = self;
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.n,
            r.threads,
            num(r.median),
            num(r.min),
            num(r.max),
            num(1e9 / r.median),
            num(r.stages[0]),
            num(r.stages[1]),
            num(r.stages[2]),
            num(r.stages[3]),
            num(r.neighbors),
            num(r.heap_per_robot),
            r.peak_rss.map_or(String::new(), |b| b.to_string()),
            r.cpu_ns.map_or(String::new(), num)
        )
    }
}

/// The header of the printed table, one [`Bench::run`] line a row.
pub fn table_header() -> String {
    format!(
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
    )
}

/// What the columns of the printed table mean, told below it.
pub const TABLE_NOTE: &str = "(stages: sense = neighbour-grid rebuild; decide = per-robot observation, forces, CBF rows, QP and integration; apply = the swap of the integrated state; CPU ns = all threads' CPU time per robot-step, which other load on the machine does not stretch; peak RSS is the process's high-water mark so far)";

/// A `phaseswarm bench` checked, not measured yet: every swarm size at every thread count,
/// and the CSV destination, opened first so that a bad path fails before minutes of measuring.
pub struct Bench {
    /// The method run.
    pub method: Method,
    /// Swarm sizes.
    pub sizes: Vec<usize>,
    /// Thread counts.
    pub threads: Vec<usize>,
    /// How each configuration is timed.
    pub settings: BenchSettings,
    csv: Option<(AtomicFile, PathBuf)>,
    rows: Vec<Measurement>,
}

impl Bench {
    /// Check the flags of `bench` (`robots` default to 1,000, 10,000 and 100,000, `threads` to
    /// 1) and open the CSV destination `csv`, if any.
    pub fn new(
        method: &str,
        robots: &[usize],
        threads: &[usize],
        settings: BenchSettings,
        csv: Option<&Path>,
    ) -> Result<Bench> {
        let method = Method::from_name(method).ok_or_else(|| {
            bad(format!(
                "--method: unknown method \"{method}\" (expected one of: {})",
                Method::ALL.map(|m| m.name()).join(", ")
            ))
        })?;
        if settings.steps == 0 || settings.repeats == 0 {
            return Err(bad("--steps and --repeats must be at least 1"));
        }
        let sizes = if robots.is_empty() {
            vec![1_000, 10_000, 100_000]
        } else {
            robots.to_vec()
        };
        let max = phaseswarm_core::scenario::MAX_ROBOTS;
        if let Some(n) = sizes.iter().find(|&&n| !(2..=max).contains(&n)) {
            return Err(bad(format!("--robots {n}: must be between 2 and {max}")));
        }
        let csv = match csv {
            Some(p) => Some((AtomicFile::create(p)?, p.to_path_buf())),
            None => None,
        };
        let threads = if threads.is_empty() {
            vec![1]
        } else {
            threads.to_vec()
        };
        if threads.contains(&0) {
            return Err(bad("--threads must be at least 1"));
        }
        Ok(Bench {
            method,
            sizes,
            threads,
            settings,
            csv,
            rows: Vec::new(),
        })
    }

    /// The line told before the table: what is measured, and on how many cores.
    pub fn intro_line(&self) -> String {
        let a = &self.settings;
        format!(
            "phaseswarm bench: method {}, scaled narrow passage, {} batches of {} steps after {} warm-up steps; {} cores available",
            self.method,
            a.repeats,
            a.steps,
            a.warmup,
            crate::policy::available_threads()
        )
    }

    /// Measure every configuration, each swarm size at every thread count, giving `row` the
    /// table line of each as it is measured (with its ratios against the first configuration and
    /// against one thread at the same size).
    pub fn run(&mut self, mut row: impl FnMut(String)) -> Result<()> {
        for &n in &self.sizes {
            for &t in &self.threads {
                let r = measure(n, t, self.method, &self.settings)?;
                row(self.table_line(&r));
                self.rows.push(r);
            }
        }
        Ok(())
    }

    /// The table line of `r`, against the rows measured before it.
    fn table_line(&self, r: &Measurement) -> String {
        let ns = 1e9 / r.median;
        let first = self.rows.first().map_or(1.0, |f| ns / (1e9 / f.median));
        let speedup = self
            .rows
            .iter()
            .find(|b| b.n == r.n && b.threads == 1)
            .map_or("—".to_string(), |b| {
                format!("{:.2}×", r.median / b.median)
            });
        let rss = r
            .peak_rss
            .map_or("?".to_string(), |b| format!("{:.1} MB", b as f64 / 1e6));
        format!(
            "{:>9} {:>3} {:>14.0} {:>21} {:>10.1} {:>30} {:>10} {:>6.2} {:>10.0} {:>12} {:>7.2}× {:>8}",
            r.n,
            r.threads,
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
        )
    }

    /// Write the CSV table of the measured rows, if a destination was given; returns its path.
    pub fn finish(self) -> Result<Option<PathBuf>> {
        let Some((mut f, path)) = self.csv else {
            return Ok(None);
        };
        let mut csv = String::from(CSV_HEADER);
        for r in &self.rows {
            csv.push_str(&r.csv_line());
        }
        use std::io::Write as _;
        f.writer()
            .write_all(csv.as_bytes())
            .map_err(|e| bad(e.to_string()))?;
        f.commit()?;
        Ok(Some(path))
    }
}

/// One measured configuration.
#[derive(Debug, Clone)]
pub struct Measurement {
    /// Robots.
    pub n: usize,
    /// Threads.
    pub threads: usize,
    /// Robot-steps per second: the median over the batches.
    pub median: f64,
    /// The slowest batch's.
    pub min: f64,
    /// The fastest batch's.
    pub max: f64,
    /// Nanoseconds per robot-step of sense, decide, measure, apply.
    pub stages: [f64; 4],
    /// CPU nanoseconds per robot-step, all threads (`None` without /proc).
    pub cpu_ns: Option<f64>,
    /// Mean neighbours per robot.
    pub neighbors: f64,
    /// Heap held by the simulation per robot (bytes).
    pub heap_per_robot: f64,
    /// The process's peak resident memory so far (bytes; `None` without /proc).
    pub peak_rss: Option<u64>,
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

/// Measure `method` on the narrow passage scaled to `n` robots on `threads` threads: warm up,
/// then time `a.repeats` batches of `a.steps` steps.
pub fn measure(n: usize, threads: usize, method: Method, a: &BenchSettings) -> Result<Measurement> {
    let mut s = scaled_passage(n);
    s.method = method;
    let mut sim = Simulation::new(&s).map_err(|e| bad(e.to_string()))?;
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
    Ok(Measurement {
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
