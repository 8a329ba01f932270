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
        let iqr = if s.success_time_median.is_finite() {
            format!(
                "{} [{:.1}, {:.1}]",
                secs(s.success_time_median),
                s.success_time_q1,
                s.success_time_q3
            )
        } else {
            "—".into()
        };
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
    let report = if name == "robust" {
        robust::report(&done, out, jobs, replicates, total)
    } else {
        report(&done, out, jobs, replicates, total)
    };
    write_atomic(&out.join("STUDY.md"), report.as_bytes())?;
    for d in &done {
        say!("{}:", d.name);
        super::print_summary(&d.plan, &d.stats);
    }
    say!("wrote {}", out.join("STUDY.md").display());
    Ok(())
}

fn report(done: &[Done], dir: &Path, jobs: usize, replicates: Option<u64>, total: f64) -> String {
    let get = |n: &str| {
        done.iter()
            .find(|d| d.name == n)
            .expect("sweep of the study")
    };
    let methods = get("methods");
    let base = phaseswarm_core::scenario::narrow_passage();
    let p = base.params;
    let reps = methods.plan.sweep.replicates;
    let mut r = String::new();
    let w = &mut r;
    let _ = writeln!(
        w,
        "# phaseswarm study `paper`: how often does each method work?\n"
    );
    let _ = writeln!(
        w,
        "Produced by `phaseswarm study paper{}` (phaseswarm {}, {jobs} threads). The paper shows one run per \
         method; here every configuration is run on {reps} start layouts. Every run is the built-in narrow \
         passage — {} robots, a {} m gap in the wall x ∈ [7.5, 8.5], the leader at {} m/s on the path to \
         ({}, {}), {} s, Table 1 parameters (r_s = {} m, c = {}) — except for the one setting a sweep varies; \
         start positions are jittered by ±0.1 m per coordinate. Replicate r uses seed r in every \
         configuration (common random numbers), so configurations are compared on the same {reps} start \
         layouts; the first 20 are those of `phaseswarm reproduce`.\n",
        replicates.map_or(String::new(), |r| format!(" --replicates {r}")),
        env!("CARGO_PKG_VERSION"),
        base.robots.len(),
        2.5,
        base.cruise_speed,
        base.target.x,
        base.target.y,
        base.duration,
        p.safety_distance,
        p.phase_shift,
    );
    let _ = writeln!(
        w,
        "**Reached the target** (success): the swarm centre comes within {} m of the target within the run. \
         **Stalled**: a 5 s window with mean speed below 0.01 m/s while the centre is outside the target (a run \
         that stalled may reach the target later). **Deadlocked**: stalled and never reached the target (the \
         paper's deadlock). **Ends split**: at the end the \
         swarm is more than one group (robots linked when within r_v = {} m). Rates are k/n with 95% Wilson \
         intervals; two rates are called different only when their intervals do not overlap. Nothing was \
         tuned: the study files under `studies/paper/` fix every setting before any run.\n",
        base.target_radius, p.visible_range
    );

    // ---- Methods.
    let _ = writeln!(w, "## The three methods of Section 4\n");
    table(w, methods, "method");
    figures(w, methods, dir);
    let m = |name: &str| {
        let v = Scalar::Method(phaseswarm_core::Method::from_name(name).expect("method"));
        methods.config("method", &v).expect("method in the sweep")
    };
    let (forces, cbf, cos) = (m("forces"), m("cbf"), m("cbf-cos"));
    let _ = writeln!(w, "**What the numbers say.**\n");
    let _ = writeln!(
        w,
        "- The paper's method `cbf-cos` reaches the target in {}; `cbf` (no phase shift) in {}; `forces` (no \
         CBF) in {}. {} `cbf-cos` misses the target in {} of the {} layouts{}.\n",
        pct(&cos.success),
        pct(&cbf.success),
        pct(&forces.success),
        phrase(
            cmp(&cos.success, &cbf.success),
            "`cbf-cos` succeeds more often than `cbf`: the phase shift helps, as the paper claims.",
            "`cbf-cos` succeeds *less* often than `cbf`: the paper's claim that the phase shift resolves the \
             deadlock does not hold in this implementation.",
            "The success of `cbf-cos` and `cbf` is not resolved apart at this sample size: the data do not \
             show that the phase shift helps.",
        ),
        cos.success.n - cos.success.k,
        cos.success.n,
        if cos.success.hi < 0.9 {
            ": the deadlock-free passage the paper's single run shows is not what happens in most start layouts"
        } else {
            ""
        }
    );
    let _ = writeln!(
        w,
        "- Deadlocks (stalled, never reached the target — the paper's deadlock): `cbf` {}, `cbf-cos` {}, `forces` {}. {}\n",
        pct(&cbf.deadlock),
        pct(&cos.deadlock),
        pct(&forces.deadlock),
        phrase(
            cmp(&cbf.deadlock, &cos.deadlock),
            "`cbf` deadlocks more often than `cbf-cos`.",
            "`cbf-cos` deadlocks more often than `cbf`.",
            "The deadlock rates of `cbf` and `cbf-cos` are not resolved apart.",
        )
    );
    let rs = p.safety_distance;
    let below_f = below(&methods.records_of(forces.config), rs);
    let safe_min = cbf.min_pair_distance.min(cos.min_pair_distance);
    let _ = writeln!(
        w,
        "- Safety: without CBF (`forces`) robots come closer than r_s = {rs} m in {} of the runs (closest {}), \
         as the paper's Fig. 6a shows. With CBF the smallest pair distance over all `cbf` and `cbf-cos` runs is \
         {}; {} robot-step{} with a relaxed QP.\n",
        rate_cell(&below_f),
        metres(forces.min_pair_distance),
        shortfall(safe_min, rs),
        cbf.qp_relaxed_count + cos.qp_relaxed_count,
        if cbf.qp_relaxed_count + cos.qp_relaxed_count == 1 {
            ""
        } else {
            "s"
        }
    );

    // ---- One-axis sweeps.
    for (name, title, axis, note) in [
        (
            "phase-shift",
            "`cbf-cos` against the phase-shift weight c (Eq. 16)",
            "c",
            "The paper uses c = 0.3; c = 0 observes the leader's phase unshifted, i.e. `cbf`.",
        ),
        (
            "gap",
            "`cbf-cos` against the gap width",
            "gap",
            "The paper's scene: 2.5 m (our reading of Fig. 5). Robots need r_so = 0.4 m from each wall.",
        ),
        (
            "speed",
            "`cbf-cos` against the leader's cruise speed",
            "cruise_speed",
            "The paper's scene: 0.10 m/s. The run lasts 200 s at every speed.",
        ),
        (
            "size",
            "`cbf-cos` against the swarm size",
            "robots",
            "N = 20 is the paper's layout; N = 10 its first 10 robots; N = 40 grows it on the same lattice. The \
             run lasts 200 s at every size.",
        ),
    ] {
        let d = get(name);
        let _ = writeln!(w, "## {title}\n\n{note}\n");
        table(w, d, axis);
        figures(w, d, dir);
        let _ = writeln!(
            w,
            "**What the numbers say.** Success: {}. {}\n",
            trend(d),
            extremes(d)
        );
        if name == "phase-shift" {
            if let Some(c0) = d.config("c", &Scalar::Number(0.0)) {
                let (same, pairs) =
                    identical_runs(&d.records_of(c0.config), &methods.records_of(cbf.config));
                let _ = writeln!(
                    w,
                    "Check: c = 0 and `cbf` give identical runs for {same} of {pairs} seeds{}.\n",
                    if same == pairs {
                        ", as they must"
                    } else {
                        " — **they should all be identical**"
                    }
                );
            }
        }
    }

    // ---- Perturbations.
    let d = get("perturbation");
    let _ = writeln!(
        w,
        "## The baseline the paper argues against: `cbf-perturb`\n\n`cbf` plus a seeded uniform perturbation \
         in [−a, a] N per coordinate on every follower's nominal input û, before the QP (a = 0 is `cbf`). The \
         paper (Sec. 3.2 and 4): \"small perturbations to û are cancelled out by the CBF. Large perturbations \
         prevent task achievement and cause the swarm to shred.\" For scale: the leader's drive is \
         η·v_cruise = {} N; k_F = {} N.\n",
        p.damping * base.cruise_speed,
        p.k_f
    );
    let _ = writeln!(
        w,
        "Read success, not stalls, for this method: the stall criterion (mean speed below 0.01 m/s for 5 s) \
         cannot see a deadlock in which the perturbations keep the robots moving.\n"
    );
    table(w, d, "amplitude a (N)");
    figures(w, d, dir);
    let amp = |a: f64| d.config("perturbation", &Scalar::Number(a));
    if let Some(zero) = amp(0.0) {
        let (same, pairs) =
            identical_runs(&d.records_of(zero.config), &methods.records_of(cbf.config));
        let _ = writeln!(w, "**What the numbers say.**\n");
        let _ = writeln!(
            w,
            "- Check: a = 0 and `cbf` give identical runs for {same} of {pairs} seeds{}.\n",
            if same == pairs {
                ", as they must"
            } else {
                " — **they should all be identical**"
            }
        );
        for s in d
            .stats
            .iter()
            .filter(|s| s.config != zero.config && s.success.n > 0)
        {
            let a = d.plan.describe(&d.plan.configs[s.config]);
            let _ = writeln!(
                w,
                "- {a} N: success {} (without perturbation: {}), ends split {} (without: {}). {} {}\n",
                pct(&s.success),
                pct(&zero.success),
                pct(&s.split),
                pct(&zero.split),
                phrase(
                    cmp(&s.success, &zero.success),
                    "Success rises: the perturbation is not cancelled out, and does not prevent the task.",
                    "Success falls: the perturbation hinders the task.",
                    "Success is not resolved apart from no perturbation (consistent with \"cancelled out by the CBF\").",
                ),
                phrase(
                    cmp(&s.split, &zero.split),
                    "The swarm ends split more often: it \"shreds\".",
                    "The swarm ends split less often: it does not shred.",
                    "The split rate is not resolved apart: no shredding is shown.",
                )
            );
        }
        let best = d
            .stats
            .iter()
            .filter(|s| s.success.n > 0)
            .max_by(|a, b| a.success.rate().total_cmp(&b.success.rate()));
        if let Some(best) = best {
            let a = d.plan.describe(&d.plan.configs[best.config]);
            let _ = writeln!(
                w,
                "- The best amplitude ({a}, {}) against the paper's method `cbf-cos` ({}): {}\n",
                pct(&best.success),
                pct(&cos.success),
                phrase(
                    cmp(&cos.success, &best.success),
                    "the phase shift does better than any perturbation tried.",
                    "a plain random perturbation does better than the phase shift.",
                    "not resolved apart: on these numbers, random perturbation is as good as the phase shift.",
                )
            );
        }
        let safe = d
            .stats
            .iter()
            .map(|s| s.min_pair_distance)
            .fold(f64::INFINITY, f64::min);
        let relaxed: usize = d.stats.iter().map(|s| s.qp_relaxed_runs).sum();
        let runs: usize = d.stats.iter().map(|s| s.success.n).sum();
        let _ = writeln!(
            w,
            "- Safety: the smallest pair distance over all `cbf-perturb` runs is {}; the QP \
             had to be relaxed (its constraints could not all be met) in {relaxed} of the {runs} runs. The \
             perturbation enters û, before the QP, so the CBF still filters it; the paper's remark that \
             perturbing u (after the QP) breaks the safe distance is not what this baseline tests.\n",
            shortfall(safe, rs)
        );
    }

    // ---- Timing.
    let _ = writeln!(w, "## Timing\n");
    let _ = writeln!(
        w,
        "| sweep | runs | steps per run | robots | wall-clock time of the runs | sessions | threads |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|");
    for d in done {
        let steps = d
            .records
            .iter()
            .filter_map(|r| r.metrics.as_ref())
            .map(|m| m.steps)
            .max()
            .unwrap_or(0);
        let mut robots: Vec<String> = d.stats.iter().map(|s| s.labels[2].clone()).collect();
        robots.dedup();
        let t = &d.timing;
        let time = if t.runs == d.outcome.shard_runs {
            format!("{:.1} s", t.seconds)
        } else {
            format!(
                "{:.1} s for {} of the runs (the others: before `timing.json`)",
                t.seconds, t.runs
            )
        };
        let _ = writeln!(
            w,
            "| {} | {} | {steps} | {} | {time} | {} | {} |",
            d.name,
            d.outcome.shard_runs,
            robots.join(", "),
            t.sessions,
            t.threads
        );
    }
    let mt = &methods.timing;
    let how = if mt.sessions <= 1 && mt.runs == methods.outcome.shard_runs {
        format!(
            "took {:.1} s of wall-clock time on {} threads",
            mt.seconds, mt.threads
        )
    } else {
        format!(
            "took {:.1} s of wall-clock time for {} of its runs, over {} sessions (so not one uninterrupted \
             measurement)",
            mt.seconds, mt.runs, mt.sessions
        )
    };
    let _ = writeln!(
        w,
        "\nBenchmark: the `methods` sweep — {} runs of {} steps with {} robots — {how}; this session took \
         {total:.1} s for the whole study ({} runs run now). Times are wall-clock on this machine, shared with \
         whatever else ran on it.\n",
        methods.outcome.shard_runs,
        base.steps(),
        base.robots.len(),
        done.iter().map(|d| d.outcome.ran).sum::<u64>()
    );
    let _ = writeln!(w, "## Files\n");
    let _ = writeln!(
        w,
        "One directory per sweep (`methods/`, `phase-shift/`, …), each with `runs.csv` (one row per run), \
         `summary.csv` (one row per configuration), `plots/`, `sweep.resolved.toml` and `configs/`. Repeat any \
         run alone: `phaseswarm run SWEEP/configs/config-NNNN.toml --seed SEED --out DIR` with the row's `config` \
         and `seed`."
    );
    r
}
