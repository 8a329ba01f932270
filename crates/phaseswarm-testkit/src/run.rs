//! `phaseswarm run ARGS` through the library ([`phaseswarm_runs::policy::RunRequest`]): the
//! arguments parsed into a request as the command line parses them, then prepared, the
//! directory claimed and the run executed.

use phaseswarm_runs::outdir::Claimed;
use phaseswarm_runs::policy::{Overrides, PreparedRun, RunRequest, TrajectoryRequest};
use phaseswarm_runs::rundir::RunSummary;
use std::path::{Path, PathBuf};

/// What a run did.
pub struct Ran {
    /// The run as prepared.
    pub prepared: PreparedRun,
    /// How its directory was taken.
    pub claimed: Claimed,
    /// Its summary.
    pub summary: RunSummary,
}

/// The flags of `run`, parsed (paths relative to the working directory).
#[derive(Default)]
struct Flags {
    scenario: Option<PathBuf>,
    method: Option<String>,
    seed: Option<u64>,
    jitter: Option<f64>,
    set: Vec<String>,
    no_trajectories: bool,
    trajectories: bool,
    budget_mb: Option<u64>,
    robots: Option<usize>,
    gap: Option<f64>,
    threads: Option<usize>,
    out: Option<PathBuf>,
    force: bool,
}

/// `phaseswarm run ARGS` (`args[0]` is `"run"`) in the working directory `cwd`.
pub fn run_args(cwd: &Path, args: &[&str]) -> phaseswarm_runs::Result<Ran> {
    assert_eq!(args[0], "run");
    let mut f = Flags::default();
    let mut it = args[1..].iter();
    while let Some(&a) = it.next() {
        let mut value = || it.next().expect("a flag's value").to_string();
        match a {
            "--method" => f.method = Some(value()),
            "--seed" => f.seed = Some(value().parse().expect("a seed")),
            "--jitter" => f.jitter = Some(value().parse().expect("a jitter")),
            "--set" => f.set.push(value()),
            "--no-trajectories" => f.no_trajectories = true,
            "--trajectories" => f.trajectories = true,
            "--trajectory-budget" => f.budget_mb = Some(value().parse().expect("MB")),
            "--robots" => f.robots = Some(value().parse().expect("N")),
            "--gap" => f.gap = Some(value().parse().expect("W")),
            "--threads" => f.threads = Some(value().parse().expect("T")),
            "--out" => f.out = Some(cwd.join(value())),
            "--force" => f.force = true,
            flag if flag.starts_with("--") => panic!("unknown flag {flag}"),
            path => f.scenario = Some(cwd.join(path)),
        }
    }
    let request = RunRequest {
        scenario: f.scenario.as_deref(),
        robots: f.robots,
        gap: f.gap,
        overrides: Overrides {
            method: f.method.as_deref(),
            seed: f.seed,
            jitter: f.jitter,
            set: &f.set,
        },
        trajectories: TrajectoryRequest {
            none: f.no_trajectories,
            all: f.trajectories,
            budget_mb: f.budget_mb.unwrap_or(200),
        },
        threads: f.threads,
        out: f.out,
        force: f.force,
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

/// [`run_args`], required to succeed.
pub fn ok(cwd: &Path, args: &[&str]) -> Ran {
    run_args(cwd, args).unwrap_or_else(|e| panic!("{args:?}: {e}"))
}

/// [`run_args`], required to fail with an error naming each of `needles`; returns its message.
pub fn bad(cwd: &Path, args: &[&str], needles: &[&str]) -> String {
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
