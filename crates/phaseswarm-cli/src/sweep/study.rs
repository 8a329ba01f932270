//! `phaseswarm study NAME`: a named set of sweep files (built into the binary, and shipped
//! under `studies/NAME/`), each run into its own directory, summarized in `STUDY.md`.
//!
//! `STUDY.md` states what the numbers say by rule, not by hand: two rates "differ" only when
//! their 95% Wilson intervals do not overlap (a conservative reading); otherwise the difference
//! is "not resolved" at the sample size used.

use super::file::Scalar;
use super::records::RunRecord;
use super::summary::ConfigStats;
use crate::atomic::write_atomic;
use crate::stats::Proportion;
use anyhow::{Result, anyhow, bail};
use phaseswarm_runs::study::{self as lib, SweepDone as Done, TIMING};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

mod faults;
mod paper;
mod robust;

/// How two rates compare at 95%.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cmp {
    Higher,
    Lower,
    Unresolved,
}

fn cmp(a: &Proportion, b: &Proportion) -> Cmp {
    if a.n == 0 || b.n == 0 {
        Cmp::Unresolved
    } else if a.lo > b.hi {
        Cmp::Higher
    } else if a.hi < b.lo {
        Cmp::Lower
    } else {
        Cmp::Unresolved
    }
}

fn pct(p: &Proportion) -> String {
    if p.n == 0 {
        "—".into()
    } else {
        format!(
            "{:.0}% [{:.0}, {:.0}]",
            100.0 * p.rate(),
            100.0 * p.lo,
            100.0 * p.hi
        )
    }
}

fn rate_cell(p: &Proportion) -> String {
    if p.n == 0 {
        "—".into()
    } else {
        format!("{}/{} = {}", p.k, p.n, pct(p))
    }
}

fn secs(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.1} s")
    } else {
        "—".into()
    }
}

/// A configuration's median success time with its interquartile range, or "—".
fn median_iqr(s: &ConfigStats) -> String {
    if s.success_time_median.is_finite() {
        format!(
            "{} [{:.1}, {:.1}]",
            secs(s.success_time_median),
            s.success_time_q1,
            s.success_time_q3
        )
    } else {
        "—".into()
    }
}

fn metres(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4} m")
    } else {
        "—".into()
    }
}

/// `0.7999987 m, 1.3 µm below r_s = 0.8 m at worst` / `0.8000000 m: r_s = 0.8 m is kept …`.
fn shortfall(d: f64, r_s: f64) -> String {
    if !d.is_finite() {
        "—".into()
    } else if d >= r_s - 1e-9 {
        format!("{d:.7} m: r_s = {r_s} m is kept in every run")
    } else {
        format!(
            "{d:.7} m, {:.1} µm below r_s = {r_s} m at worst",
            (r_s - d) * 1e6
        )
    }
}

/// Runs of `a` and `b` with the same seed and identical measured values (wall clock aside).
fn identical_runs(a: &[&RunRecord], b: &[&RunRecord]) -> (usize, usize) {
    let mut same = 0;
    let mut pairs = 0;
    for x in a {
        if let Some(y) = b.iter().find(|y| y.seed == x.seed) {
            pairs += 1;
            if x.status == y.status && x.metrics == y.metrics && x.error == y.error {
                same += 1;
            }
        }
    }
    (same, pairs)
}

/// Runs whose smallest pair distance is below `r_s` (to 1 µm).
fn below(rs: &[&RunRecord], r_s: f64) -> Proportion {
    let started: Vec<_> = rs.iter().filter_map(|r| r.metrics.as_ref()).collect();
    Proportion::wilson(
        started
            .iter()
            .filter(|m| m.min_pair_distance < r_s - 1e-6)
            .count(),
        started.len(),
    )
}

fn table(w: &mut String, d: &Done, first: &str) {
    let _ = writeln!(
        w,
        "| {first} | reached the target | deadlocked | stalled (at some time) | ends split | median success time [IQR] | min pair distance | min obstacle clearance | relaxed QPs (runs) |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|");
    for s in &d.stats {
        let c = &d.plan.configs[s.config];
        let iqr = median_iqr(s);
        let mut label = d.plan.describe(c);
        if s.errors > 0 {
            label.push_str(&format!(" ({} runs could not start)", s.errors));
        }
        let _ = writeln!(
            w,
            "| {label} | {} | {} | {} | {} | {iqr} | {} | {} | {} ({}) |",
            rate_cell(&s.success),
            rate_cell(&s.deadlock),
            rate_cell(&s.stall),
            rate_cell(&s.split),
            metres(s.min_pair_distance),
            metres(s.min_obstacle_clearance),
            s.qp_relaxed_count,
            s.qp_relaxed_runs
        );
    }
    let _ = writeln!(w);
}

fn figures(w: &mut String, d: &Done, dir: &Path) {
    let plots = dir.join(d.name).join("plots");
    let mut names: Vec<String> = std::fs::read_dir(&plots)
        .map(|it| {
            it.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".png"))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    for n in names {
        let stem = n.trim_end_matches(".png");
        let _ = writeln!(
            w,
            "![{} — {stem}]({}/plots/{n})  \n([SVG]({}/plots/{stem}.svg))\n",
            d.name, d.name, d.name
        );
    }
}

/// "from 12% [..] at c = 0 to …": every configuration's success in order.
fn trend(d: &Done) -> String {
    d.stats
        .iter()
        .map(|s| {
            format!(
                "{} at {}",
                pct(&s.success),
                d.plan.describe(&d.plan.configs[s.config])
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The best and worst configuration of a one-axis sweep, and whether they differ.
fn extremes(d: &Done) -> String {
    let valid: Vec<&ConfigStats> = d.stats.iter().filter(|s| s.success.n > 0).collect();
    let (Some(best), Some(worst)) = (
        valid
            .iter()
            .max_by(|a, b| a.success.rate().total_cmp(&b.success.rate())),
        valid
            .iter()
            .min_by(|a, b| a.success.rate().total_cmp(&b.success.rate())),
    ) else {
        return "No run could start.".into();
    };
    let desc = |s: &ConfigStats| d.plan.describe(&d.plan.configs[s.config]);
    let verdict = match cmp(&best.success, &worst.success) {
        Cmp::Higher => "the two intervals do not overlap: the setting matters",
        _ => "their intervals overlap: no difference is resolved at this sample size",
    };
    format!(
        "Highest success at {} ({}), lowest at {} ({}); {verdict}.",
        desc(best),
        pct(&best.success),
        desc(worst),
        pct(&worst.success)
    )
}

fn phrase(c: Cmp, higher: &str, lower: &str, same: &str) -> String {
    match c {
        Cmp::Higher => higher.into(),
        Cmp::Lower => lower.into(),
        Cmp::Unresolved => same.into(),
    }
}

/// `## Timing`: every sweep's runs and their wall-clock time over the sessions that ran them.
fn timing_section(w: &mut String, done: &[Done], total: f64) {
    let _ = writeln!(w, "## Timing\n");
    let _ = writeln!(
        w,
        "| sweep | runs | wall-clock time of the runs | sessions | threads |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|");
    for d in done {
        let t = &d.timing;
        let _ = writeln!(
            w,
            "| {} | {} | {:.1} s{} | {} | {} |",
            d.name,
            d.outcome.shard_runs,
            t.seconds,
            if t.runs == d.outcome.shard_runs {
                String::new()
            } else {
                format!(" for {} of the runs", t.runs)
            },
            t.sessions,
            t.threads
        );
    }
    let _ = writeln!(
        w,
        "\nThis session took {total:.1} s ({} runs run now). Times are wall-clock on this machine, shared with \
         whatever else ran on it.\n",
        done.iter().map(|d| d.outcome.ran).sum::<u64>()
    );
}

/// A study directory is resumed when it holds only what a study writes (its sweeps'
/// directories, `STUDY.md`, the timing file); each sweep directory is then checked to be that
/// sweep's when it is run. Anything else is refused (`--force` replaces the directory).
fn check_study_dir(out: &Path, sweeps: &[&str]) -> Result<()> {
    if !crate::outdir::is_nonempty(out)? {
        return Ok(());
    }
    if !out.is_dir() {
        bail!(anyhow!(
            "cannot create output directory {}: a file of that name exists",
            out.display()
        ));
    }
    let rd = std::fs::read_dir(out)
        .map_err(|e| anyhow!("cannot read directory {}: {e}", out.display()))?;
    for entry in rd.filter_map(|e| e.ok()) {
        let name = entry.file_name().to_string_lossy().into_owned();
        let known = name == "STUDY.md"
            || name == TIMING
            || name == "scenes"
            || name.starts_with('.')
            || sweeps.contains(&name.as_str());
        if !known {
            bail!(anyhow!(
                "{} holds `{name}`, which a study does not write: it is not this study's directory; choose another --out, or pass --force to replace the directory whole",
                out.display()
            ));
        }
    }
    Ok(())
}

/// Run the study `name` into `out` and write `out/STUDY.md`.
pub fn study(
    name: &str,
    out: &Path,
    jobs: usize,
    replicates: Option<u64>,
    force: bool,
) -> Result<()> {
    let files = lib::files(name)?;
    // The directory policy first: nothing is written into a directory that is not this study's.
    if force {
        crate::outdir::force_clear(out, "study")?;
    } else {
        let names: Vec<&str> = files.iter().map(|(n, _)| *n).collect();
        check_study_dir(out, &names)?;
    }
    // Every sweep is checked before anything runs.
    let plans = lib::plans(name, out, replicates)?;
    let (runs, secs) = estimate(&plans, jobs);
    let secs = secs * cost_factor(name);
    eprintln!(
        "study {name}: {} sweeps, {} runs; estimated {} on {jobs} thread{} (runs already in {} are skipped)",
        plans.len(),
        thousands(runs),
        human_duration(secs),
        if jobs == 1 { "" } else { "s" },
        out.display()
    );
    std::fs::create_dir_all(out)
        .map_err(|e| anyhow!("cannot create output directory {}: {e}", out.display()))?;
    let t0 = Instant::now();
    let mut done = Vec::new();
    for (sweep_name, plan) in plans {
        let label = format!("study {name}/{sweep_name}");
        let progress = crate::progress::RunsProgress::new(&label);
        let d = lib::run_sweep(out, sweep_name, plan, jobs, &progress)?;
        super::plots::write_plots(&d.plan, &d.stats, &out.join(sweep_name).join("plots"))?;
        eprintln!(
            "{label}: {} runs ({} now) in {:.1} s",
            d.outcome.shard_runs, d.outcome.ran, d.outcome.seconds
        );
        done.push(d);
    }
    let total = t0.elapsed().as_secs_f64();
    let report = match name {
        "robust" => robust::report(&done, out, jobs, replicates, total),
        "faults" => faults::report(&done, out, jobs, replicates, total),
        _ => paper::report(&done, out, jobs, replicates, total),
    };
    write_atomic(&out.join("STUDY.md"), report.as_bytes())?;
    for d in &done {
        say!("{}:", d.name);
        super::print_summary_with(&d.plan, &d.stats, name != "paper");
    }
    say!("wrote {}", out.join("STUDY.md").display());
    Ok(())
}

/// Robot-steps per second of one thread, as `phaseswarm bench` measures them on a 2-core machine
/// (3.0–3.4 million at 1,000 to 100,000 robots; narrow-passage runs with their QPs and outputs
/// come out at about that rate too: the `paper` study's 920 M robot-steps took 130 s on 2 cores).
const ROBOT_STEPS_PER_THREAD_SECOND: f64 = 3.3e6;

/// How much slower than [`ROBOT_STEPS_PER_THREAD_SECOND`] a study's robot-steps were measured
/// to be (the full study's wall-clock time on 2 cores over its robot-steps): the robust
/// methods, the obstacle courses and the fault models cost more per robot-step than the
/// narrow passage's paper methods (`robust`: about 2 h where the rate alone gives 22 min;
/// `faults`: 48 min against 18 min).
fn cost_factor(study: &str) -> f64 {
    match study {
        "robust" => 5.5,
        "faults" => 2.7,
        _ => 1.0,
    }
}

/// The runs of `plans` and a rough estimate of their wall-clock time on `jobs` threads (s).
pub fn estimate(plans: &[(&str, crate::sweep::plan::Plan)], jobs: usize) -> (u64, f64) {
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
