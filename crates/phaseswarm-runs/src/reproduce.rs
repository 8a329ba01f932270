//! The library part of `phaseswarm reproduce` (the paper's Section 4): the runs — `forces`,
//! `cbf` and `cbf-cos` on the exact narrow-passage scene and on jittered seeds — each written as
//! a run directory, run in parallel by the sweep executor's [`run_parallel`]; their `runs.csv`;
//! the per-method statistics over the seeds. Figures and `REPORT.md` are the caller's.

use crate::Progress;
use crate::error::{Result, invalid};
use crate::output::{self, OutputSelection, RunOutput};
use crate::rundir::RunSummary;
use crate::stats::{Proportion, median};
use crate::sweep::exec::run_parallel;
use phaseswarm_core::{Method, Scenario};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Methods compared on the exact scene and over seeds.
pub const METHODS: [Method; 3] = [Method::Forces, Method::Cbf, Method::CbfCos];

/// Whether a run gets an animation and a viewer page: `cbf` and `cbf-cos`, exact scene and
/// seed 0.
pub fn animated(m: Method, seed: Option<u64>) -> bool {
    matches!(m, Method::Cbf | Method::CbfCos) && seed.is_none_or(|s| s == 0)
}

/// One run of the reproduction.
pub struct Job {
    /// Its method.
    pub method: Method,
    /// `None` for the exact scene.
    pub seed: Option<u64>,
    /// Its run directory.
    pub dir: PathBuf,
    /// The scenario to run (method set, jitter applied).
    pub scenario: Scenario,
}

/// One run of the reproduction, done.
pub struct Done {
    /// Its method.
    pub method: Method,
    /// `None` for the exact scene.
    pub seed: Option<u64>,
    /// What it wrote (the summary; series and, on the exact scene and the animated runs,
    /// frames for the figures and the colour scale).
    pub out: RunOutput,
}

fn run_job(jitter: f64, job: &Job) -> Result<Done> {
    let exact = job.seed.is_none();
    let sel = OutputSelection {
        trajectories: exact || animated(job.method, job.seed),
    };
    let applied = if exact { 0.0 } else { jitter };
    // Frames are kept for the figures (exact scene) and the shared colour scale (animated runs).
    let keep_frames = exact || animated(job.method, job.seed);
    let out = output::run_to_dir(&job.scenario, applied, &job.dir, sel, keep_frames, 1)?;
    Ok(Done {
        method: job.method,
        seed: job.seed,
        out,
    })
}

/// The base scene (the built-in narrow passage) and the runs of a reproduction with `seeds`
/// jittered seeds per method, jitter `jitter`, into `out`: every scenario resolved and every
/// jittered layout drawn, nothing written.
pub fn jobs(seeds: usize, jitter: f64, out: &Path) -> Result<(Scenario, Vec<Job>)> {
    if seeds == 0 {
        // The figures and statistics over the seeds need at least one.
        return Err(invalid!("--seeds: must be at least 1, got 0"));
    }
    if !(jitter.is_finite() && jitter >= 0.0) {
        return Err(invalid!(
            "--jitter: must be a finite number >= 0, got {jitter}"
        ));
    }
    let base = phaseswarm_scenario::builtin_narrow_passage_spec().resolve()?;
    let mut jobs = Vec::new();
    for m in METHODS {
        let mut s = base.clone();
        s.method = m;
        jobs.push(Job {
            method: m,
            seed: None,
            dir: run_dir(out, m, None),
            scenario: s,
        });
    }
    for m in METHODS {
        for seed in 0..seeds as u64 {
            let mut s = base.clone();
            s.method = m;
            let s = s
                .jittered(jitter, seed)
                .map_err(|e| invalid!("--jitter {jitter}: seed {seed}: {}", e.reason))?;
            jobs.push(Job {
                method: m,
                seed: Some(seed),
                dir: run_dir(out, m, Some(seed)),
                scenario: s,
            });
        }
    }
    Ok((base, jobs))
}

/// Run every job (`threads` at a time, each single-threaded) into its run directory.
pub fn run(
    jobs: &[Job],
    jitter: f64,
    threads: usize,
    progress: &dyn Progress,
) -> Result<Vec<Done>> {
    progress.start(jobs.len() as u64, 0, None);
    run_parallel(jobs, threads, progress, |job| run_job(jitter, job))
}

/// The directory of a run: `exact/METHOD` or `seeds/METHOD/seed-NNNN`.
pub fn run_dir(out: &Path, m: Method, seed: Option<u64>) -> PathBuf {
    match seed {
        None => out.join("exact").join(m.name()),
        Some(s) => out
            .join("seeds")
            .join(m.name())
            .join(format!("seed-{s:04}")),
    }
}

/// Write the reproduction's `runs.csv`: one line per run, in the jobs' order.
pub fn write_runs_csv(path: &Path, done: &[Done]) -> Result<()> {
    let mut s = String::from(
        "method,seed,dir,min_pair_distance,min_pair_distance_time,min_obstacle_clearance,success_time,stall_time,final_center_distance,qp_relaxed_count,max_relaxation,wall_clock_s\n",
    );
    // The CSV number format of every file (exponent form beyond 1e-4 … 1e16); `inf` as before.
    let num = |x: f64| {
        if x.is_finite() {
            crate::sweep::records::num(x)
        } else {
            x.to_string()
        }
    };
    let opt = |v: Option<f64>| v.map(num).unwrap_or_default();
    for d in done {
        let u = &d.out.summary;
        let dir = d.seed.map_or_else(
            || format!("exact/{}", d.method),
            |s| format!("seeds/{}/seed-{s:04}", d.method),
        );
        writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            d.method,
            d.seed
                .map(|x| x.to_string())
                .unwrap_or_else(|| "exact".into()),
            dir,
            num(u.min_pair_distance),
            num(u.min_pair_distance_time),
            num(u.min_obstacle_clearance),
            opt(u.success_time),
            opt(u.stall_time),
            num(u.final_center_distance),
            u.qp_relaxed_count,
            num(u.max_relaxation),
            num(u.wall_clock_s)
        )
        .expect("string write");
    }
    crate::atomic::write_atomic(path, s.as_bytes())
}

/// Per-method statistics over the jittered seeds.
pub struct SeedStats {
    /// Jittered runs.
    pub n: usize,
    /// Reached the target.
    pub success: Proportion,
    /// Stalled at some point.
    pub stall: Proportion,
    /// Stalled and never reached the target.
    pub deadlock: Proportion,
    /// Closest pair below r_s − 1e-6 m.
    pub below_rs: Proportion,
    /// Closest pair over the runs (m).
    pub min_pair: f64,
    /// Smallest obstacle clearance over the runs (m).
    pub min_clearance: f64,
    /// Median time to the target of the runs that reached it (s).
    pub median_success: f64,
    /// Robot-steps with a relaxed QP, summed.
    pub relaxed: u64,
}

/// The statistics of method `m` over the jittered runs of `done`, with safety distance `r_s`.
pub fn seed_stats(done: &[Done], m: Method, r_s: f64) -> SeedStats {
    let runs: Vec<&RunSummary> = done
        .iter()
        .filter(|d| d.method == m && d.seed.is_some())
        .map(|d| &d.out.summary)
        .collect();
    let n = runs.len();
    let count = |f: &dyn Fn(&RunSummary) -> bool| runs.iter().filter(|s| f(s)).count();
    let mut times: Vec<f64> = runs.iter().filter_map(|s| s.success_time).collect();
    SeedStats {
        n,
        success: Proportion::wilson(count(&|s| s.success_time.is_some()), n),
        stall: Proportion::wilson(count(&|s| s.stall_time.is_some()), n),
        deadlock: Proportion::wilson(
            count(&|s| s.stall_time.is_some() && s.success_time.is_none()),
            n,
        ),
        below_rs: Proportion::wilson(count(&|s| s.min_pair_distance < r_s - 1e-6), n),
        min_pair: runs
            .iter()
            .map(|s| s.min_pair_distance)
            .fold(f64::INFINITY, f64::min),
        min_clearance: runs
            .iter()
            .map(|s| s.min_obstacle_clearance)
            .fold(f64::INFINITY, f64::min),
        median_success: median(&mut times),
        relaxed: runs.iter().map(|s| s.qp_relaxed_count).sum(),
    }
}
