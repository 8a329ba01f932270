//! A small sweep run from Rust: two methods × two jittered layouts on a shortened narrow
//! passage, written to a sweep directory (resumed when run again) and summarized.
//! `cargo run --release -p phaseswarm-runs --example small_sweep`

use phaseswarm_runs::sweep::{self, exec::Shard, plan::Plan};
use std::path::Path;

const SWEEP: &str = r#"
version = 1
name = "small"
replicates = 2
[fixed]
jitter = 0.1
duration = 10.0
[axes]
method = ["cbf", "cbf-cos"]
"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let plan = Plan::new(sweep::file::parse(SWEEP, "small.toml", Path::new("."))?)?;
    let out = std::env::temp_dir().join("phaseswarm-small-sweep");
    let done = sweep::exec::execute(&plan, &out, Shard::ALL, 2, &phaseswarm_runs::NoProgress)?;
    for s in sweep::finish(&plan, &out, false)? {
        let config = plan.describe(&plan.configs[s.config]);
        println!("{config}: reached the target {}", s.success);
    }
    println!(
        "{} runs now, {} found done, in {}",
        done.ran,
        done.skipped,
        out.display()
    );
    Ok(())
}
