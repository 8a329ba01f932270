//! `phaseswarm run` through the library ([`phaseswarm_runs::policy::RunRequest`]): the run
//! directory, the overrides, the output-directory policy and the trajectory policy, in fresh
//! temporary directories on the scene `small-gap.toml` of phaseswarm-testkit (5 robots, a wall
//! with a gap, 25 s: milliseconds per run). The arguments are those of the command line, parsed
//! into a request as `phaseswarm run` parses them ([`phaseswarm_testkit::run`]).
//!
//! This file holds what the tests share beyond the testkit; the tests are in
//! `run_command/`: the run directory (`run_dir.rs`), the options (`options.rs`) and determinism
//! and reproducibility (`reproducibility.rs`).

use phaseswarm_runs::outdir::{Claimed, MARKER};
use phaseswarm_testkit::csv::Csv;
use phaseswarm_testkit::files::names;
use phaseswarm_testkit::run::{Ran, bad, ok, run_args};
use phaseswarm_testkit::run_dir::{assert_same_run, close, num, summary};
use phaseswarm_testkit::{assert_no_partial_files, read, read_bytes, s as p, small_gap as small};
use std::fs;
use std::path::Path;

#[path = "run_command/options.rs"]
mod options;
#[path = "run_command/reproducibility.rs"]
mod reproducibility;
#[path = "run_command/run_dir.rs"]
mod run_dir;

/// The small scene's values the tests rely on.
const SMALL_ROBOTS: usize = 5;
const SMALL_STEPS: usize = 1250; // 25 s / 0.02 s
const SMALL_EVERY: usize = 10;
const SMALL_TARGET_RADIUS: f64 = 2.0;

const SERIES_HEADER: &str =
    "t,min_pair_distance,min_obstacle_clearance,center_distance,mean_speed,followers_ahead";
const TRAJECTORY_HEADER: &str = "t,robot,role,x,y,vx,vy,phase,ux,uy,qp";

/// `phaseswarm run SMALL FLAGS --out OUT` on the small scene in `cwd`, required to succeed.
fn run_small(cwd: &Path, flags: &[&str], out: &Path) -> Ran {
    let small = small();
    let mut args = vec!["run", p(&small)];
    args.extend_from_slice(flags);
    args.extend_from_slice(&["--out", p(out)]);
    ok(cwd, &args)
}

/// The start positions in a resolved scenario file (the `positions = [...]` block).
fn resolved_positions(dir: &Path) -> String {
    let s = read(&dir.join("scenario.resolved.toml"));
    let start = s
        .find("positions = [")
        .expect("resolved file has positions");
    let end = start + s[start..].find("\n]").expect("positions block ends");
    s[start..end].to_string()
}

/// The visible files of `dir` (the hidden output marker `.phaseswarm-output.json` left out).
fn files_in(dir: &Path) -> Vec<String> {
    names(dir).into_iter().filter(|n| n != MARKER).collect()
}
