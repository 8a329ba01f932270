//! The studies (`phaseswarm study NAME`): a named set of sweep files (built into the binary, and
//! shipped under `studies/NAME/`), each run into its own directory with its plots
//! ([`run`]), summarized in `STUDY.md` ([`write_report`]).
//!
//! `STUDY.md` states what the numbers say by rule, not by hand: two rates "differ" only when
//! their 95% Wilson intervals do not overlap (a conservative reading); otherwise the difference
//! is "not resolved" at the sample size used.

use phaseswarm_runs::atomic::write_atomic;
use phaseswarm_runs::study::{self as lib, TIMING};
use phaseswarm_runs::sweep::plan::Plan;
use phaseswarm_runs::{Result, bad};
use std::path::Path;

pub use phaseswarm_runs::study::SweepDone as Done;

mod faults;
mod paper;
mod robust;
mod tables;

/// A study directory is resumed when it holds only what a study writes (its sweeps'
/// directories, `STUDY.md`, the timing file); each sweep directory is then checked to be that
/// sweep's when it is run. Anything else is refused (`--force` replaces the directory).
pub fn check_dir(out: &Path, sweeps: &[&str]) -> Result<()> {
    if phaseswarm_runs::outdir::is_free(out)? {
        return Ok(());
    }
    let rd = std::fs::read_dir(out)
        .map_err(|e| bad(format!("cannot read directory {}: {e}", out.display())))?;
    for entry in rd.filter_map(|e| e.ok()) {
        let name = entry.file_name().to_string_lossy().into_owned();
        let known = name == "STUDY.md"
            || name == TIMING
            || name == "scenes"
            || name.starts_with('.')
            || sweeps.contains(&name.as_str());
        if !known {
            return Err(bad(format!(
                "{} holds `{name}`, which a study does not write: it is not this study's directory; choose another --out, or pass --force to replace the directory whole",
                out.display()
            )));
        }
    }
    Ok(())
}

/// Run every sweep of a study (`plans`, from [`lib::plans`]) into `out`, each resumed where it
/// stopped, with its plots; `progress` makes the progress display of a sweep from its label
/// (`study NAME/SWEEP`), and `done` is told of each sweep when it is done.
pub fn run<P: phaseswarm_runs::Progress>(
    name: &str,
    out: &Path,
    plans: Vec<(&'static str, Plan)>,
    jobs: usize,
    progress: impl Fn(&str) -> P,
    mut done: impl FnMut(&str, &Done),
) -> Result<Vec<Done>> {
    std::fs::create_dir_all(out).map_err(|e| {
        bad(format!(
            "cannot create output directory {}: {e}",
            out.display()
        ))
    })?;
    let mut all = Vec::new();
    for (sweep_name, plan) in plans {
        let label = format!("study {name}/{sweep_name}");
        let d = lib::run_sweep(out, sweep_name, plan, jobs, &progress(&label))?;
        crate::plots::write_plots(&d.plan, &d.stats, &out.join(sweep_name).join("plots"))?;
        done(&label, &d);
        all.push(d);
    }
    Ok(all)
}

/// Write `out/STUDY.md` of the study `name` from its sweeps; `total`: the session's seconds.
pub fn write_report(
    name: &str,
    done: &[Done],
    out: &Path,
    jobs: usize,
    replicates: Option<u64>,
    total: f64,
) -> Result<()> {
    let report = match name {
        "robust" => robust::report(done, out, jobs, replicates, total),
        "faults" => faults::report(done, out, jobs, replicates, total),
        _ => paper::report(done, out, jobs, replicates, total),
    };
    write_atomic(&out.join("STUDY.md"), report.as_bytes())
}

/// The runs of `plans` of the study `name` and the estimate of their wall-clock time on
/// `jobs` threads (s), corrected by the study's measured cost and, when its runs end once
/// decided (the default), by the measured share of the full-duration time that takes.
pub fn estimate_study(name: &str, plans: &[(&str, Plan)], jobs: usize) -> (u64, f64) {
    let (runs, secs) = estimate(plans, jobs);
    let decided = plans.iter().all(|(_, p)| p.sweep.stop_when_decided);
    let share = if decided { decided_share(name) } else { 1.0 };
    (runs, secs * cost_factor(name) * share)
}

/// The wall-clock time of a study whose runs end once decided (the default), as a share of the
/// same study with `--full-duration`: measured on reduced studies, one job, in one session
/// (docs/performance.md#decided-runs). `robust` (`--replicates 20`): 0.62–0.69 (67 % of the
/// steps simulated; the steps after arrival are the dearer ones); `faults` (`--replicates 3`):
/// 0.64 (69 % of the steps); `paper` (`--replicates 20`): 0.86 (84 % of the steps).
pub fn decided_share(study: &str) -> f64 {
    match study {
        "robust" => 0.65,
        "faults" => 0.64,
        _ => 0.86,
    }
}

/// Robot-steps per second of one thread, as `phaseswarm bench` measures them on a 2-core machine
/// (3.0–3.4 million at 1,000 to 100,000 robots; narrow-passage runs with their QPs and outputs
/// come out at about that rate too: the `paper` study's 920 M robot-steps took 130 s on 2 cores).
pub const ROBOT_STEPS_PER_THREAD_SECOND: f64 = 3.3e6;

/// How much slower than [`ROBOT_STEPS_PER_THREAD_SECOND`] a study's robot-steps were measured
/// to be (the full study's wall-clock time on 2 cores over its robot-steps): the robust
/// methods, the obstacle courses and the fault models cost more per robot-step than the
/// narrow passage's paper methods (`robust`: about 2 h where the rate alone gives 22 min;
/// `faults`: 48 min against 18 min).
pub fn cost_factor(study: &str) -> f64 {
    match study {
        "robust" => 5.5,
        "faults" => 2.7,
        _ => 1.0,
    }
}

/// The runs of `plans` and a rough estimate of their wall-clock time on `jobs` threads (s).
pub fn estimate(plans: &[(&str, Plan)], jobs: usize) -> (u64, f64) {
    let mut runs = 0;
    let mut robot_steps = 0.0;
    for (_, plan) in plans {
        runs += plan.total;
        let per_config = plan.total as f64 / plan.configs.len().max(1) as f64;
        for c in &plan.configs {
            if let Ok(spec) = &c.spec {
                robot_steps +=
                    per_config * spec.base.robots.len() as f64 * spec.base.steps() as f64;
            }
        }
    }
    (
        runs,
        robot_steps / ROBOT_STEPS_PER_THREAD_SECOND / jobs.max(1) as f64,
    )
}

/// `18,200`.
pub fn thousands(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// `about 40 s`, `about 12 min`, `about 2.1 h`.
pub fn human_duration(secs: f64) -> String {
    if secs < 90.0 {
        format!("about {:.0} s", secs.max(1.0))
    } else if secs < 5400.0 {
        format!("about {:.0} min", secs / 60.0)
    } else {
        format!("about {:.1} h", secs / 3600.0)
    }
}

#[cfg(test)]
mod estimate_tests {
    use super::*;

    #[test]
    fn numbers_in_words() {
        assert_eq!(thousands(0), "0");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(18_200), "18,200");
        assert_eq!(thousands(1_234_567), "1,234,567");
        assert_eq!(human_duration(40.2), "about 40 s");
        assert_eq!(human_duration(720.0), "about 12 min");
        assert_eq!(human_duration(7560.0), "about 2.1 h");
    }

    /// The paper study: 4,600 runs of 20 robots × 10,000 steps, estimated near the 130 s it
    /// takes on 2 cores.
    #[test]
    fn the_paper_study_is_estimated_near_its_measured_time() {
        let dir = tempfile::TempDir::new().unwrap();
        let plans = lib::plans("paper", dir.path(), None).unwrap();
        let (runs, secs) = estimate(&plans, 2);
        assert_eq!(runs, 4_600);
        assert!((80.0..250.0).contains(&secs), "{secs}");
    }
}
