//! `phaseswarm run` through the library ([`phaseswarm_runs::policy::RunRequest`]): the run
//! directory, the overrides, the output-directory policy and the trajectory policy, in fresh
//! temporary directories on the scene `tests/fixtures/small-gap.toml` (5 robots, a wall with a
//! gap, 25 s: milliseconds per run). The arguments are those of the command line, parsed here
//! into a request as `phaseswarm run` parses them.
//!
//! This file holds the harness (the run, its summary and files read back); the tests are in
//! `run_command/`: the run directory (`run_dir.rs`), the options (`options.rs`) and determinism
//! and reproducibility (`reproducibility.rs`).

use phaseswarm_runs::outdir::Claimed;
use phaseswarm_runs::policy::{Overrides, PreparedRun, RunRequest, TrajectoryRequest};
use phaseswarm_runs::rundir::RunSummary;
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};

#[path = "run_command/options.rs"]
mod options;
#[path = "run_command/reproducibility.rs"]
mod reproducibility;
#[path = "run_command/run_dir.rs"]
mod run_dir;

/// What a run did.
#[allow(dead_code)]
struct Ran {
    prepared: PreparedRun,
    claimed: Claimed,
    summary: RunSummary,
}

/// `phaseswarm run ARGS` in the working directory `cwd`, through the library.
fn run_args(cwd: &Path, args: &[&str]) -> phaseswarm_runs::Result<Ran> {
    assert_eq!(args[0], "run");
    let path = |a: &str| cwd.join(a);
    let (mut scenario, mut method, mut seed, mut jitter, mut set) =
        (None, None, None, None, vec![]);
    let mut req = TrajectoryRequest {
        none: false,
        all: false,
        budget_mb: 200,
    };
    let (mut robots, mut gap, mut threads, mut out, mut force) = (None, None, None, None, false);
    let mut it = args[1..].iter();
    while let Some(&a) = it.next() {
        let mut value = || it.next().expect("a flag's value").to_string();
        match a {
            "--method" => method = Some(value()),
            "--seed" => seed = Some(value().parse().expect("a seed")),
            "--jitter" => jitter = Some(value().parse().expect("a jitter")),
            "--set" => set.push(value()),
            "--no-trajectories" => req.none = true,
            "--trajectories" => req.all = true,
            "--trajectory-budget" => req.budget_mb = value().parse().expect("MB"),
            "--robots" => robots = Some(value().parse().expect("N")),
            "--gap" => gap = Some(value().parse().expect("W")),
            "--threads" => threads = Some(value().parse().expect("T")),
            "--out" => out = Some(path(&value())),
            "--force" => force = true,
            f if f.starts_with("--") => panic!("unknown flag {f}"),
            s => scenario = Some(path(s)),
        }
    }
    let request = RunRequest {
        scenario: scenario.as_deref(),
        robots,
        gap,
        overrides: Overrides {
            method: method.as_deref(),
            seed,
            jitter,
            set: &set,
        },
        trajectories: req,
        threads,
        out,
        force,
    };
    let prepared = request.prepare()?;
    let claimed = prepared.claim()?;
    let summary = prepared.execute(&phaseswarm_runs::NoProgress)?.summary;
    Ok(Ran {
        prepared,
        claimed,
        summary,
    })
}

/// Run and require success.
fn ok(cwd: &Path, args: &[&str]) -> Ran {
    run_args(cwd, args).unwrap_or_else(|e| panic!("{args:?}: {e}"))
}

/// Run and require an error naming each of `needles`; returns its message.
fn bad(cwd: &Path, args: &[&str], needles: &[&str]) -> String {
    let e = match run_args(cwd, args) {
        Ok(_) => panic!("{args:?} succeeded"),
        Err(e) => e.to_string(),
    };
    for n in needles {
        assert!(
            e.contains(n),
            "{args:?}: the error does not mention {n:?}: {e}"
        );
    }
    e
}

/// The small scene's values the tests rely on.
const SMALL_ROBOTS: usize = 5;
const SMALL_STEPS: usize = 1250; // 25 s / 0.02 s
const SMALL_EVERY: usize = 10;
const SMALL_TARGET_RADIUS: f64 = 2.0;

const SERIES_HEADER: &str =
    "t,min_pair_distance,min_obstacle_clearance,center_distance,mean_speed,followers_ahead";
const TRAJECTORY_HEADER: &str = "t,robot,role,x,y,vx,vy,phase,ux,uy,qp";

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("fixtures")
        .join(name)
}

/// The file marking a directory as one command's output ([`phaseswarm_runs::outdir::MARKER`]).
const MARKER: &str = ".phaseswarm-output.json";

fn small() -> PathBuf {
    fixture("small-gap.toml")
}

/// Every file under `dir`, recursively, sorted.
fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap_or_else(|e| panic!("cannot list {}: {e}", d.display())) {
            let p = e.expect("directory entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// No temporary file is left in `dir`: every file is written under a hidden temporary name
/// (run files, reports and MP4s as `.NAME.partial`, figures and GIFs by the viz crate as
/// `.NAME.tmp-…`) and renamed into place, so any hidden file but the output marker is one left
/// behind. Returns the figures (PNG, SVG) and GIFs seen, so a caller can check they were there.
fn assert_no_partial_files(dir: &Path) -> usize {
    let files = walk(dir);
    let partial: Vec<&PathBuf> = files
        .iter()
        .filter(|p| {
            p.file_name().is_some_and(|n| {
                let n = n.to_string_lossy();
                (n.starts_with('.') && n != ".phaseswarm-output.json")
                    || n.contains(".partial")
                    || n.contains(".tmp-")
            })
        })
        .collect();
    assert!(partial.is_empty(), "temporary files left: {partial:?}");
    files
        .iter()
        .filter(|p| {
            p.extension()
                .is_some_and(|e| e == "png" || e == "svg" || e == "gif")
        })
        .count()
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

fn read_bytes(path: &Path) -> Vec<u8> {
    fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

fn summary(dir: &Path) -> Value {
    let s = read(&dir.join("summary.json"));
    serde_json::from_str(&s).unwrap_or_else(|e| panic!("summary.json does not parse: {e}\n{s}"))
}

/// summary.json without its one run-dependent line (`wall_clock_s`).
fn summary_without_wall_clock(dir: &Path) -> String {
    read(&dir.join("summary.json"))
        .lines()
        .filter(|l| !l.contains("\"wall_clock_s\""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A CSV file without quoting: header and rows of cells.
struct Csv {
    header: String,
    rows: Vec<Vec<String>>,
}

impl Csv {
    fn read(path: &Path) -> Csv {
        let s = read(path);
        assert!(
            s.ends_with('\n'),
            "{} does not end with a newline",
            path.display()
        );
        let mut lines = s.lines();
        let header = lines
            .next()
            .unwrap_or_else(|| panic!("{} is empty", path.display()))
            .to_string();
        let width = header.split(',').count();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(
                r.len(),
                width,
                "{} row {} has {} cells, the header {width}",
                path.display(),
                i + 1,
                r.len()
            );
        }
        Csv { header, rows }
    }

    fn col(&self, name: &str) -> usize {
        self.header
            .split(',')
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {}", self.header))
    }

    /// Column `name` as numbers; empty cells (inf/NaN) as infinity.
    fn floats(&self, name: &str) -> Vec<f64> {
        let c = self.col(name);
        self.rows
            .iter()
            .map(|r| {
                if r[c].is_empty() {
                    f64::INFINITY
                } else {
                    r[c].parse()
                        .unwrap_or_else(|e| panic!("{name} = {:?} is not a number: {e}", r[c]))
                }
            })
            .collect()
    }
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("summary.{key} is not a number: {}", v[key]))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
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
    let mut names: Vec<String> = fs::read_dir(dir)
        .expect("list run dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n != MARKER)
        .collect();
    names.sort();
    names
}

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}
