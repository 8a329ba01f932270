//! STUDY.md of the `paper` study: the set-up, the three methods of Section 4, `cbf-cos` against
//! each swept setting, the `cbf-perturb` baseline, timing and files — one function a section.

use super::tables::*;
use phaseswarm_runs::sweep::file::Scalar;
use phaseswarm_runs::sweep::summary::ConfigStats;
use std::fmt::Write as _;
use std::path::Path;

/// What every section of the `paper` study's STUDY.md reads.
struct Ctx<'a> {
    done: &'a [Done],
    dir: &'a Path,
    jobs: usize,
    replicates: Option<u64>,
    total: f64,
    methods: &'a Done,
    base: phaseswarm_core::Scenario,
    p: phaseswarm_core::ModelParams,
    reps: u64,
}

impl Ctx<'_> {
    fn get(&self, n: &str) -> &Done {
        self.done
            .iter()
            .find(|d| d.name == n)
            .expect("sweep of the study")
    }

    /// The `methods` sweep's statistics of the method `name`.
    fn method(&self, name: &str) -> &ConfigStats {
        let v = Scalar::Method(phaseswarm_core::Method::from_name(name).expect("method"));
        self.methods
            .config("method", &v)
            .expect("method in the sweep")
    }
}

/// The `paper` study's STUDY.md: the set-up, the three methods, the one-axis sweeps, the
/// perturbation baseline, the timing and the files.
pub fn report(
    done: &[Done],
    dir: &Path,
    jobs: usize,
    replicates: Option<u64>,
    total: f64,
) -> String {
    let methods = done
        .iter()
        .find(|d| d.name == "methods")
        .expect("sweep of the study");
    let base = phaseswarm_core::scenario::narrow_passage();
    let c = Ctx {
        done,
        dir,
        jobs,
        replicates,
        total,
        methods,
        p: base.params,
        base,
        reps: methods.plan.sweep.replicates,
    };
    let mut r = String::new();
    intro(&mut r, &c);
    methods_section(&mut r, &c);
    one_axis_sections(&mut r, &c);
    perturbation_section(&mut r, &c);
    timing_and_files(&mut r, &c);
    r
}

/// The title, how the runs were made and the terms.
fn intro(w: &mut String, c: &Ctx<'_>) {
    let Ctx {
        jobs,
        replicates,
        base,
        p,
        reps,
        ..
    } = c;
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
        super::tables::flags(*replicates, c.done),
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
    super::tables::span_note(w, c.done);
}

/// The three methods of Section 4.
fn methods_section(w: &mut String, c: &Ctx<'_>) {
    let Ctx {
        dir, methods, p, ..
    } = c;
    let _ = writeln!(w, "## The three methods of Section 4\n");
    table(w, methods, "method");
    figures(w, methods, dir);
    let (forces, cbf, cos) = (c.method("forces"), c.method("cbf"), c.method("cbf-cos"));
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
}

/// `cbf-cos` against each swept setting.
fn one_axis_sections(w: &mut String, c: &Ctx<'_>) {
    let Ctx { dir, methods, .. } = c;
    let get = |n: &str| c.get(n);
    let cbf = c.method("cbf");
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
}

/// The `cbf-perturb` baseline.
fn perturbation_section(w: &mut String, c: &Ctx<'_>) {
    let Ctx {
        dir,
        methods,
        base,
        p,
        ..
    } = c;
    let get = |n: &str| c.get(n);
    let rs = p.safety_distance;
    let (cbf, cos) = (c.method("cbf"), c.method("cbf-cos"));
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
}

/// Wall-clock times and the files of the study directory.
fn timing_and_files(w: &mut String, c: &Ctx<'_>) {
    let Ctx {
        done,
        total,
        methods,
        base,
        ..
    } = c;
    let _ = writeln!(w, "## Timing\n");
    let _ = writeln!(
        w,
        "| sweep | runs | steps per run | steps simulated (of the durations) | robots | wall-clock time of the runs | sessions | threads |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|");
    for d in done.iter() {
        // The duration's steps (a run that ended once decided simulated fewer).
        let steps = d
            .plan
            .configs
            .iter()
            .filter_map(|c| c.spec.as_ref().ok())
            .map(|s| s.base.steps())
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
            "| {} | {} | {steps} | {} | {} | {time} | {} | {} |",
            d.name,
            d.outcome.shard_runs,
            super::tables::simulated_cell(d),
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
         whatever else ran on it. Of the `methods` sweep's steps, {} were simulated (runs end once decided \
         unless `--full-duration`).\n",
        methods.outcome.shard_runs,
        base.steps(),
        base.robots.len(),
        done.iter().map(|d| d.outcome.ran).sum::<u64>(),
        super::tables::simulated_cell(methods),
    );
    let _ = writeln!(w, "## Files\n");
    let _ = writeln!(
        w,
        "One directory per sweep (`methods/`, `phase-shift/`, …), each with `runs.csv` (one row per run), \
         `summary.csv` (one row per configuration), `plots/`, `sweep.resolved.toml` and `configs/`. Repeat any \
         run alone: `phaseswarm run SWEEP/configs/config-NNNN.toml --seed SEED --out DIR` with the row's `config` \
         and `seed`."
    );
}
