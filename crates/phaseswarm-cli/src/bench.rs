//! `phaseswarm bench`: speed and memory on the benchmark scene ([`phaseswarm_runs::bench`]) as a
//! table; ratios against the first configuration of the same run and against T = 1 (speed-up).

use anyhow::{Result, bail};
use phaseswarm_core::Method;
use phaseswarm_runs::bench::{BenchSettings, CSV_HEADER, Measurement, measure};
use std::path::PathBuf;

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
    let mut rows: Vec<Measurement> = Vec::new();
    let mut csv = String::from(CSV_HEADER);
    let settings = BenchSettings {
        steps: a.steps,
        repeats: a.repeats,
        warmup: a.warmup,
    };
    for &n in &sizes {
        for &t in &threads {
            let r = measure(n, t, method, &settings)?;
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
            csv.push_str(&r.csv_line());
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
