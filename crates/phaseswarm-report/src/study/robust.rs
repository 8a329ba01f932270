//! `STUDY.md` of `phaseswarm study robust`: every method of the sweep files' `method` axes ×
//! every setting, on held-out seeds; arrive-and-stay and reach rates, the failure-mode
//! breakdown, time to target, safety and relaxations.
//!
//! Nothing here names a method: the methods are read from the configurations, so a method added
//! to the study files appears in every table.

use super::tables::{Cmp, Done, cmp, figures, median_iqr, metres, rate_cell};
use phaseswarm_core::diagnosis::FailureMode;
use phaseswarm_runs::stats::Proportion;
use phaseswarm_runs::sweep::summary::ConfigStats;
use std::fmt::Write as _;
use std::path::Path;

/// The method of a configuration, and the rest of its settings.
pub(super) fn split_label(d: &Done, s: &ConfigStats) -> (String, String) {
    let c = &d.plan.configs[s.config];
    let method = d
        .plan
        .sweep
        .value(&c.combo, "method")
        .map(|v| v.label())
        .unwrap_or_else(|| "(base scenario's)".into());
    let rest: Vec<String> = c
        .combo
        .values
        .iter()
        .filter(|(n, _)| n != "method")
        .map(|(n, v)| format!("{n} = {}", v.label()))
        .collect();
    let setting = if rest.is_empty() {
        d.name.to_string()
    } else {
        format!("{}: {}", d.name, rest.join(", "))
    };
    (method, setting)
}

/// Methods in order of first appearance over every sweep.
pub(super) fn methods(done: &[Done]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for d in done {
        for s in &d.stats {
            let (m, _) = split_label(d, s);
            if !out.contains(&m) {
                out.push(m);
            }
        }
    }
    out
}

/// A rate with its interval, as in `study paper`'s tables.
fn short(p: &Proportion) -> String {
    super::tables::pct(p)
}

pub(super) fn mode_cell(p: &Proportion) -> String {
    if p.n == 0 || p.k == 0 {
        "·".into()
    } else {
        format!("{} ({:.0}%)", p.k, 100.0 * p.rate())
    }
}

/// Pool proportions.
pub(super) fn pool<'a>(ps: impl Iterator<Item = &'a Proportion>) -> Proportion {
    let (k, n) = ps.fold((0, 0), |(k, n), p| (k + p.k, n + p.n));
    Proportion::wilson(k, n)
}

/// The head of a per-configuration table: `first` (the setting's column), method, arrive and
/// stay, reach, median time, one column per failure mode, then `tail`.
pub(super) fn config_table_head(w: &mut String, first: &str, tail: &[&str]) {
    let _ = write!(
        w,
        "| {first} | method | arrive and stay | reach | median time to target [IQR] |"
    );
    for mode in FailureMode::ALL {
        let _ = write!(w, " {mode} |");
    }
    for t in tail {
        let _ = write!(w, " {t} |");
    }
    let _ = writeln!(
        w,
        "\n|---|---|---|---|---|{}{}",
        "---|".repeat(FailureMode::ALL.len()),
        "---|".repeat(tail.len())
    );
}

/// The cells of configuration `s` that [`config_table_head`] names before its tail (the row is
/// left open for the caller's).
pub(super) fn config_row_head(w: &mut String, d: &Done, s: &ConfigStats) {
    let (m, mut set) = split_label(d, s);
    if s.errors > 0 {
        set.push_str(&format!(" ({} runs could not start)", s.errors));
    }
    let _ = write!(
        w,
        "| {set} | `{m}` | {} | {} | {} |",
        rate_cell(&s.arrived),
        short(&s.success),
        median_iqr(s)
    );
    for p in &s.modes {
        let _ = write!(w, " {} |", mode_cell(p));
    }
}

/// Write the report of the `robust` study.
pub fn report(
    done: &[Done],
    dir: &Path,
    jobs: usize,
    replicates: Option<u64>,
    total: f64,
) -> String {
    let methods = methods(done);
    let base = phaseswarm_core::scenario::narrow_passage();
    let p = base.params;
    let mut r = String::new();
    let w = &mut r;
    let _ = writeln!(
        w,
        "# phaseswarm study `robust`: does the swarm arrive and stay, and what fails when it does not?\n"
    );
    let seeds: Vec<String> = done
        .iter()
        .map(|d| {
            let s = &d.plan.sweep;
            format!(
                "{} {}–{}",
                d.name,
                s.seed,
                s.seed + s.replicates.saturating_sub(1)
            )
        })
        .collect();
    let _ = writeln!(
        w,
        "Produced by `phaseswarm study robust{}` (phaseswarm {}, {jobs} threads). Methods: {}. Every method \
         runs every setting on the same start layouts: replicate r has seed 1000 + r in every configuration \
         (held-out seeds, never used for tuning: {}). Start positions are jittered by ±0.1 m per \
         coordinate; `cbf-perturb` runs at 8 N, its best amplitude in `study paper`. The narrow-passage \
         settings are the built-in scene (20 robots, gap 2.5 m, leader at {} m/s, {} s, Table 1 \
         parameters) but for the setting a sweep varies; `course-slalom` and `course-forest` are the open-field \
         obstacle courses of `scenarios/` (56 and 72 robots).\n",
        super::tables::flags(replicates, done),
        env!("CARGO_PKG_VERSION"),
        methods
            .iter()
            .map(|m| format!("`{m}`"))
            .collect::<Vec<_>>()
            .join(", "),
        seeds.join(", "),
        base.cruise_speed,
        base.duration,
    );
    let _ = writeln!(
        w,
        "**Arrive and stay** (the success of this study): the swarm centre enters the target radius, is still \
         inside `hold` = {} s later, and the swarm is then one connected component (robots linked within \
         r_v = {} m). **Reach**: the centre enters the target radius at all (`success_time`, the criterion of \
         `study paper`). **Failure modes** (first rule that applies; definitions in docs/failure-modes.md): \
         `reached` (arrived and stayed), `leader-encircled` (stalled, followers ahead of the leader within r_v \
         and the leader's QP active while it wants to move, for most of the last 10 s), `jammed-at-gap` \
         (stalled next to a free-space constriction no wider than 2 r_so + 3 r_c = {} m), `split` (ends in \
         more than one group), `stalled-other`, `timeout-moving` (still moving at the end). Rates are k/n with \
         95% Wilson intervals.\n",
        p.hold,
        p.visible_range,
        phaseswarm_core::diagnosis::narrow_width(&p)
    );
    super::tables::span_note(w, done);

    // ---- Overview.
    let _ = writeln!(w, "## Arrive-and-stay rate by setting and method\n");
    let _ = write!(w, "| setting |");
    for m in &methods {
        let _ = write!(w, " `{m}` |");
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|{}", "---|".repeat(methods.len()));
    for d in done {
        let mut settings: Vec<String> = Vec::new();
        for s in &d.stats {
            let (_, set) = split_label(d, s);
            if !settings.contains(&set) {
                settings.push(set);
            }
        }
        for set in &settings {
            let _ = write!(w, "| {set} |");
            for m in &methods {
                let cell = d
                    .stats
                    .iter()
                    .find(|s| split_label(d, s) == (m.clone(), set.clone()))
                    .map(|s| short(&s.arrived))
                    .unwrap_or_else(|| "—".into());
                let _ = write!(w, " {cell} |");
            }
            let _ = writeln!(w);
        }
    }
    let _ = writeln!(w);

    // ---- Failure modes pooled per method.
    let _ = writeln!(
        w,
        "## Failure modes by method, over every setting\n\nRuns of each mode, pooled over all settings of \
         all sweeps (so the narrow-passage settings, which are more numerous, weigh more than the course; \
         a configuration that appears in several sweeps, such as the built-in scene itself in `gap`, `size` \
         and `speed`, counts once per sweep).\n"
    );
    let _ = write!(w, "| method | runs |");
    for mode in FailureMode::ALL {
        let _ = write!(w, " `{mode}` |");
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|---|{}", "---|".repeat(FailureMode::ALL.len()));
    for m in &methods {
        let of_m: Vec<&ConfigStats> = done
            .iter()
            .flat_map(|d| d.stats.iter().filter(move |s| split_label(d, s).0 == *m))
            .collect();
        let n: usize = of_m.iter().map(|s| s.arrived.n).sum();
        let _ = write!(w, "| `{m}` | {n} |");
        for k in 0..FailureMode::ALL.len() {
            let _ = write!(w, " {} |", short(&pool(of_m.iter().map(|s| &s.modes[k]))));
        }
        let _ = writeln!(w);
    }
    let _ = writeln!(w);

    // ---- Per sweep.
    for d in done {
        let _ = writeln!(
            w,
            "## `{}`: {}\n",
            d.name,
            d.plan.sweep.description.as_deref().unwrap_or("")
        );
        config_table_head(
            w,
            "setting",
            &[
                "min pair distance",
                "min obstacle clearance",
                "relaxed QPs (runs)",
            ],
        );
        for s in &d.stats {
            config_row_head(w, d, s);
            let _ = writeln!(
                w,
                " {} | {} | {} ({}) |",
                metres(s.min_pair_distance),
                metres(s.min_obstacle_clearance),
                s.qp_relaxed_count,
                s.qp_relaxed_runs
            );
        }
        let _ = writeln!(w);
        // The paper's method against every other method, per setting.
        let mut lines = Vec::new();
        for s in &d.stats {
            let (m, set) = split_label(d, s);
            if m == "cbf-cos" {
                continue;
            }
            let Some(cos) = d
                .stats
                .iter()
                .find(|x| split_label(d, x) == ("cbf-cos".to_string(), set.clone()))
            else {
                continue;
            };
            let verdict = match cmp(&s.arrived, &cos.arrived) {
                Cmp::Higher => "higher than",
                Cmp::Lower => "lower than",
                Cmp::Unresolved => "not resolved apart from",
            };
            lines.push(format!(
                "- {set}: `{m}` arrives and stays in {}, {verdict} `cbf-cos` ({}).",
                short(&s.arrived),
                short(&cos.arrived)
            ));
        }
        if !lines.is_empty() {
            let _ = writeln!(
                w,
                "**Against the paper's method** (different only when the 95% intervals do not overlap):\n"
            );
            for l in lines {
                let _ = writeln!(w, "{l}");
            }
            let _ = writeln!(w);
        }
        figures(w, d, dir);
    }

    flow_section(w, done);

    // ---- Safety.
    let rs = p.safety_distance;
    let _ = writeln!(
        w,
        "## Safety\n\nOver every run of every setting (the targets: min pair distance ≥ r_s − 1e-6 and min \
         obstacle clearance ≥ r_so − 1e-6 in every run). Distances are printed to 0.1 mm; the counts use the \
         exact values.\n"
    );
    let _ = writeln!(
        w,
        "| method | min pair distance | runs below r_s − 1e-6 | min obstacle clearance | runs below r_so − 1e-6 | relaxed QPs (runs) |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|");
    let rso = p.obstacle_safety_distance;
    for m in &methods {
        let mut dmin = f64::INFINITY;
        let mut cmin = f64::INFINITY;
        let (mut below, mut n, mut relaxed, mut relaxed_runs) = (0usize, 0usize, 0u64, 0usize);
        let mut below_o = 0usize;
        for d in done {
            for s in d.stats.iter().filter(|s| split_label(d, s).0 == *m) {
                dmin = dmin.min(s.min_pair_distance);
                cmin = cmin.min(s.min_obstacle_clearance);
                relaxed += s.qp_relaxed_count;
                relaxed_runs += s.qp_relaxed_runs;
                for rec in d.records.iter().filter(|r| r.config == s.config) {
                    if let Some(x) = &rec.metrics {
                        n += 1;
                        if x.min_pair_distance < rs - 1e-6 {
                            below += 1;
                        }
                        if x.min_obstacle_clearance < rso - 1e-6 {
                            below_o += 1;
                        }
                    }
                }
            }
        }
        let _ = writeln!(
            w,
            "| `{m}` | {} | {below}/{n} | {} | {below_o}/{n} | {relaxed} ({relaxed_runs}) |",
            metres(dmin),
            metres(cmin)
        );
    }
    let _ = writeln!(w);

    super::tables::timing_section(w, done, total);
    let _ = writeln!(w, "## Files\n");
    let _ = writeln!(
        w,
        "One directory per sweep (`gap/`, `size/`, …), each with `runs.csv` (one row per run, with \
         `arrived_and_stayed` and `failure_mode`), `summary.csv` (one row per configuration, with the \
         arrive-and-stay rate and the share of each failure mode), `plots/` (`success_*` and `arrived_*`), \
         `sweep.resolved.toml` and `configs/`; `scenes/` holds the scene files the study names. Repeat any run \
         alone: `phaseswarm run SWEEP/configs/config-NNNN.toml --seed SEED --out DIR` with the row's `config` \
         and `seed`; its `summary.json` gives the facts behind the failure mode."
    );
    r
}

/// `## Flow through the gap`: for every sweep whose scene has a gate (the built-in passage),
/// each configuration's median steady flow, speed through the gate, flow over its lane bound
/// and time to target (docs/terms.md); nothing when no sweep has one.
fn flow_section(w: &mut String, done: &[Done]) {
    let with_gate: Vec<&Done> = done
        .iter()
        .filter(|d| d.stats.iter().any(|s| s.gate.flow_median.is_finite()))
        .collect();
    if with_gate.is_empty() {
        return;
    }
    let _ = writeln!(
        w,
        "## Flow through the gap\n\nThe gate spans the gap at the wall's far face. Per configuration, \
         medians over its runs: the steady flow (robots crossing per second, the first and last tenth of \
         the crossings left out), the robots' speed through the gate, the flow over the lane bound \
         `lanes · speed / r_s` (3 hexagonal lanes r_s apart fit a 2.5 m gap with r_so to each side; above 1: \
         robots packed nearer than r_s), and the time to target (median [IQR]). Definitions: docs/terms.md.\n"
    );
    let _ = writeln!(
        w,
        "| setting | method | robots crossed (mean) | flow | speed through the gap | flow ÷ lane bound | time to target |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|");
    let num = |v: f64, unit: &str| {
        if v.is_finite() {
            format!("{v:.3}{unit}")
        } else {
            "—".into()
        }
    };
    for d in with_gate {
        for s in &d.stats {
            let (m, set) = split_label(d, s);
            let g = &s.gate;
            let _ = writeln!(
                w,
                "| {set} | `{m}` | {} | {} | {} | {} | {} |",
                num(g.crossed_mean, ""),
                num(g.flow_median, " /s"),
                num(g.speed_median, " m/s"),
                num(g.efficiency_median, ""),
                median_iqr(s)
            );
        }
    }
    let _ = writeln!(w);
}
