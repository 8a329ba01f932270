//! `phaseswarm bench`: the arguments, and the table of speed and memory on the benchmark scene
//! ([`phaseswarm_runs::bench::Bench`]: ratios against the first configuration of the same run
//! and against T = 1, speed-up).

use anyhow::Result;
use phaseswarm_runs::bench::{self, Bench, BenchSettings};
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
    let settings = BenchSettings {
        steps: a.steps,
        repeats: a.repeats,
        warmup: a.warmup,
    };
    let mut b = Bench::new(&a.method, &a.robots, &a.threads, settings, a.csv.as_deref())?;
    say!("{}", b.intro_line());
    say!("{}", bench::table_header());
    b.run(|line| say!("{line}"))?;
    say!("{}", bench::TABLE_NOTE);
    if let Some(path) = b.finish()? {
        say!("wrote {}", path.display());
    }
    Ok(())
}
