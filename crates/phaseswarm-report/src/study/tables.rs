//! The pieces every study's STUDY.md is written with: rates with their intervals, the
//! comparison of two rates at 95%, the per-configuration table, a sweep's figures, the timing.

use phaseswarm_runs::stats::Proportion;
use phaseswarm_runs::sweep::records::RunRecord;
use phaseswarm_runs::sweep::summary::ConfigStats;
use std::fmt::Write as _;
use std::path::Path;

pub(super) use phaseswarm_runs::study::SweepDone as Done;

/// How two rates compare at 95%.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Cmp {
    Higher,
    Lower,
    Unresolved,
}

pub(super) fn cmp(a: &Proportion, b: &Proportion) -> Cmp {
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

pub(super) fn pct(p: &Proportion) -> String {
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

pub(super) fn rate_cell(p: &Proportion) -> String {
    if p.n == 0 {
        "—".into()
    } else {
        format!("{}/{} = {}", p.k, p.n, pct(p))
    }
}

pub(super) fn secs(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.1} s")
    } else {
        "—".into()
    }
}

/// A configuration's median success time with its interquartile range, or "—".
pub(super) fn median_iqr(s: &ConfigStats) -> String {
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

pub(super) fn metres(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4} m")
    } else {
        "—".into()
    }
}

/// `0.7999987 m, 1.3 µm below r_s = 0.8 m at worst` / `0.8000000 m: r_s = 0.8 m is kept …`.
pub(super) fn shortfall(d: f64, r_s: f64) -> String {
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
pub(super) fn identical_runs(a: &[&RunRecord], b: &[&RunRecord]) -> (usize, usize) {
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
pub(super) fn below(rs: &[&RunRecord], r_s: f64) -> Proportion {
    let started: Vec<_> = rs.iter().filter_map(|r| r.metrics.as_ref()).collect();
    Proportion::wilson(
        started
            .iter()
            .filter(|m| m.min_pair_distance < r_s - 1e-6)
            .count(),
        started.len(),
    )
}

pub(super) fn table(w: &mut String, d: &Done, first: &str) {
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

pub(super) fn figures(w: &mut String, d: &Done, dir: &Path) {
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
pub(super) fn trend(d: &Done) -> String {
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
pub(super) fn extremes(d: &Done) -> String {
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

pub(super) fn phrase(c: Cmp, higher: &str, lower: &str, same: &str) -> String {
    match c {
        Cmp::Higher => higher.into(),
        Cmp::Lower => lower.into(),
        Cmp::Unresolved => same.into(),
    }
}

/// The flags a study was run with, as written after `phaseswarm study NAME`: ` --replicates N`,
/// ` --full-duration`.
pub(super) fn flags(replicates: Option<u64>, done: &[Done]) -> String {
    let mut f = replicates.map_or(String::new(), |r| format!(" --replicates {r}"));
    if done.iter().any(|d| !d.plan.sweep.stop_when_decided) {
        f.push_str(" --full-duration");
    }
    f
}

/// Steps simulated and the steps of the runs' whole durations, over the runs that started.
pub(super) fn simulated_steps(d: &Done) -> (u64, u64) {
    let mut simulated = 0;
    let mut durations = 0;
    for r in &d.records {
        let (Some(m), Ok(spec)) = (&r.metrics, &d.plan.configs[r.config].spec) else {
            continue;
        };
        simulated += m.steps;
        durations += spec.base.steps() as u64;
    }
    (simulated, durations)
}

/// The share of the durations' steps simulated, as a table cell (`52%`).
pub(super) fn simulated_cell(d: &Done) -> String {
    let (simulated, durations) = simulated_steps(d);
    if durations == 0 {
        return "—".into();
    }
    format!("{:.0}%", 100.0 * simulated as f64 / durations as f64)
}

/// How long the runs were: the paragraph after the study's terms. Runs that end once decided
/// (the default) are told apart from runs of the whole duration (`--full-duration`).
pub(super) fn span_note(w: &mut String, done: &[Done]) {
    let decided: usize = done
        .iter()
        .flat_map(|d| &d.records)
        .filter(|r| r.metrics.as_ref().is_some_and(|m| m.ended == "decided"))
        .count();
    let started: usize = done
        .iter()
        .flat_map(|d| &d.records)
        .filter(|r| r.metrics.is_some())
        .count();
    let (simulated, durations) = done
        .iter()
        .map(simulated_steps)
        .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    if done.iter().all(|d| d.plan.sweep.stop_when_decided) {
        let _ = writeln!(
            w,
            "**Simulated span.** A run ends once its outcome is decided: when it has arrived and stayed \
             (at the arrive-and-stay check, `ended = decided` in `runs.csv`; {decided} of {started} runs), \
             otherwise at its duration. The verdict and the failure mode are those of the whole duration; \
             every other measure (closest distances, violations, relaxed QPs, stalls, the end-of-run facts) \
             is over the simulated span (`simulated_s`), {:.0}% of the durations' steps here. \
             `--full-duration` runs every run to its duration.\n",
            100.0 * simulated as f64 / durations.max(1) as f64
        );
    } else {
        let _ = writeln!(
            w,
            "**Simulated span.** Every run ran its whole duration (`--full-duration`): every measure is \
             over the duration.\n"
        );
    }
}

/// `## Timing`: every sweep's runs, the share of their durations simulated, and their
/// wall-clock time over the sessions that ran them; then the wall time of this session.
pub(super) fn timing_section(w: &mut String, done: &[Done], total: f64) {
    let _ = writeln!(w, "## Timing\n");
    let _ = writeln!(
        w,
        "| sweep | runs | steps simulated (of the durations) | wall-clock time of the runs | sessions | threads |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|");
    for d in done {
        let t = &d.timing;
        let _ = writeln!(
            w,
            "| {} | {} | {} | {:.1} s{} | {} | {} |",
            d.name,
            d.outcome.shard_runs,
            simulated_cell(d),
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
    wall_time_line(w, done, total);
}

/// `Wall time: …`: the measured wall-clock time of this session of the study.
pub(super) fn wall_time_line(w: &mut String, done: &[Done], total: f64) {
    let _ = writeln!(
        w,
        "\n**Wall time**: this session took {total:.1} s ({} runs run now). Times are wall-clock on this \
         machine, shared with whatever else ran on it.\n",
        done.iter().map(|d| d.outcome.ran).sum::<u64>()
    );
}
