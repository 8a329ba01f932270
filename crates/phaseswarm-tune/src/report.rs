//! The outputs of a tune: `tune.csv` (every evaluation), `best.toml` (the chosen parameters as a
//! scenario file), `TUNE.md` (convergence plot, held-out table, chosen values next to the base
//! ones) and `plots/convergence.{png,svg}`.

use crate::engine::{Evaluation, Tune, TuneResult};
use crate::objective::{ObjectiveKind, Value};
use phaseswarm_runs::atomic::write_atomic;
use phaseswarm_runs::sweep::records::{cell, num};
use phaseswarm_runs::{Context, Result, bad};
use phaseswarm_viz::convergence::{ConvergenceChart, ConvergenceSeries, convergence_figure};
use std::fmt::Write as _;
use std::path::Path;

/// The chosen parameters as a scenario file.
pub const BEST: &str = "best.toml";

/// Every evaluation's row.
pub const CSV: &str = "tune.csv";

/// The report.
pub const REPORT: &str = "TUNE.md";

/// Best-so-far values of a list of evaluations.
pub fn best_so_far(tune: &Tune, evals: &[Evaluation]) -> Vec<f64> {
    let o = &tune.file.objective;
    let mut best: Option<f64> = None;
    evals
        .iter()
        .map(|e| {
            let v = e.value.value;
            let b = match best {
                Some(b) if !o.better(v, b) => b,
                _ => v,
            };
            best = Some(b);
            b
        })
        .collect()
}

/// The text of `tune.csv`.
pub fn csv(tune: &Tune, r: &TuneResult) -> String {
    let mut o = String::from("optimizer,index,phase,first_seed,layouts");
    for p in &tune.file.search {
        o.push(',');
        o.push_str(&p.name);
    }
    o.push_str(
        ",objective,objective_lo,objective_hi,best_so_far,successes,success_rate,success_lo,success_hi,could_not_start,violations,dir\n",
    );
    let bests = [best_so_far(tune, &r.cma), best_so_far(tune, &r.random)];
    let rows = r
        .cma
        .iter()
        .zip(&bests[0])
        .map(|(e, b)| (e, Some(*b)))
        .chain(r.random.iter().zip(&bests[1]).map(|(e, b)| (e, Some(*b))))
        .chain(r.reevaluated.iter().map(|e| (e, None)))
        .chain(r.held_out.iter().map(|e| (e, None)));
    for (e, best) in rows {
        let s = e.value.success();
        let _ = write!(
            o,
            "{},{},{},{},{}",
            e.optimizer.map_or("base", |x| x.name()),
            e.index,
            e.phase.name(),
            e.seeds.first,
            e.seeds.count
        );
        for v in &e.values {
            let _ = write!(o, ",{}", num(*v));
        }
        let _ = writeln!(
            o,
            ",{},{},{},{},{},{},{},{},{},{},{}",
            num(e.value.value),
            num(e.value.lo),
            num(e.value.hi),
            best.map(num).unwrap_or_default(),
            e.value.successes,
            num(s.rate()),
            num(s.lo),
            num(s.hi),
            e.value.errors,
            e.value.violations,
            cell(&e.dir)
        );
    }
    o
}

/// The text of `best.toml`, checked to load back as the chosen configuration.
pub fn best_toml(tune: &Tune, r: &TuneResult) -> Result<String> {
    let c = &r.cma[r.chosen];
    let mut header = String::new();
    if let Some(w) = warning(tune, r) {
        let _ = writeln!(header, "WARNING: {w}");
    }
    let _ = writeln!(
        header,
        "Tuned parameters of tune \"{}\" (phaseswarm {}): CMA-ES candidate {} of {}.",
        tune.file.name,
        env!("CARGO_PKG_VERSION"),
        c.index,
        r.cma.len()
    );
    for (p, v) in tune.file.search.iter().zip(&c.values) {
        let _ = writeln!(header, "  {} = {}", p.name, short(*v));
    }
    let held = &r.held_out[1].value;
    let _ = writeln!(
        header,
        "Held-out ({} layouts): success {}; {} of {} runs below r_s or r_so by more than 1e-6 m.",
        held.n,
        fmt_success(held),
        held.violations,
        held.n
    );
    let _ = write!(
        header,
        "Not the paper's Table 1: a separate, tuned configuration. A layout: \
         phaseswarm run best.toml --seed SEED --out DIR"
    );
    // A name of its own, so that its runs are not mistaken for the base scenario's.
    let mut spec = r.chosen_spec.clone();
    spec.base.name = format!("{}-tuned-{}", spec.base.name, tune.file.name);
    let text = phaseswarm_runs::sweep::scene::configuration_file(&spec, &header);
    let back = phaseswarm_scenario::parse_spec(&text, BEST)
        .map_err(|e| bad(format!("the written {BEST} does not read back: {e}")))?;
    if back.base != spec.base || back.jitter != spec.jitter {
        return Err(bad(format!(
            "the written {BEST} reads back as a different scenario"
        )));
    }
    for (p, v) in tune.file.search.iter().zip(&c.values) {
        if crate::engine::setting_value(&back, &p.name) != Some(*v) {
            return Err(bad(format!(
                "the written {BEST} does not hold {} = {v}",
                p.name
            )));
        }
    }
    Ok(text)
}

/// A value for people: 6 significant digits (`0.4`, not `0.39999999999999997`); files that are
/// read back keep every digit.
pub fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (5 - v.abs().log10().floor() as i32).clamp(0, 17) as usize;
    let t = format!("{v:.digits$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

/// The lines `phaseswarm tune` prints below its first: each held-out evaluation, the chosen
/// parameters and the [`warning`], if any.
pub fn summary_lines(tune: &Tune, r: &TuneResult) -> Vec<String> {
    let mut lines: Vec<String> = r
        .held_out
        .iter()
        .map(|e| {
            let v = &e.value;
            format!(
                "  held-out {}: objective {:.4} [{:.4}, {:.4}], success {}, {} of {} runs below r_s or r_so (failed runs)",
                e.label(),
                v.value,
                v.lo,
                v.hi,
                v.success(),
                v.violations,
                v.n
            )
        })
        .collect();
    let c = &r.cma[r.chosen];
    let chosen: Vec<String> = tune
        .file
        .search
        .iter()
        .zip(&c.values)
        .map(|(p, v)| format!("{} = {}", p.name, short(*v)))
        .collect();
    lines.push(format!("  chosen ({}): {}", c.label(), chosen.join(", ")));
    if let Some(w) = warning(tune, r) {
        lines.push(format!("  warning: {w}"));
    }
    lines
}

/// Why the chosen parameters should not be used as they are, if so: they do worse than the base
/// parameters on the held-out layouts, or some of their held-out runs violate safety.
pub fn warning(tune: &Tune, r: &TuneResult) -> Option<String> {
    let (base, tuned) = (&r.held_out[0].value, &r.held_out[1].value);
    let mut w = Vec::new();
    if !tune.file.objective.better(tuned.value, base.value) {
        w.push(format!(
            "not better than {} on the held-out layouts ({} against {})",
            base_name(tune, r),
            fmt_value(tune, tuned),
            fmt_value(tune, base)
        ));
    }
    if tuned.violations > 0 {
        w.push(format!(
            "not safe: {} of {} held-out runs come below r_s or r_so by more than 1e-6 m",
            tuned.violations, tuned.n
        ));
    }
    (!w.is_empty()).then(|| format!("the tuned parameters are {}.", w.join("; and ")))
}

fn fmt_value(tune: &Tune, v: &Value) -> String {
    match tune.file.objective.kind {
        ObjectiveKind::Success => format!(
            "{}/{} = {:.1} % [{:.1}, {:.1}]",
            v.successes,
            v.n,
            100.0 * v.value,
            100.0 * v.lo,
            100.0 * v.hi
        ),
        _ => format!("{:.4} [{:.4}, {:.4}]", v.value, v.lo, v.hi),
    }
}

fn fmt_success(v: &Value) -> String {
    let s = v.success();
    format!(
        "{}/{} = {:.1} % [{:.1}, {:.1}]",
        s.k,
        s.n,
        100.0 * s.rate(),
        100.0 * s.lo,
        100.0 * s.hi
    )
}

/// Compare two held-out evaluations in words.
fn compare(tune: &Tune, a: &Evaluation, b: &Evaluation, a_name: &str, b_name: &str) -> String {
    let o = &tune.file.objective;
    let (x, y) = (&a.value, &b.value);
    let disjoint = x.lo > y.hi || y.lo > x.hi;
    if x.value == y.value {
        format!("{a_name} and {b_name} score the same on the held-out layouts.")
    } else if o.better(x.value, y.value) {
        if disjoint {
            format!(
                "{a_name} beats {b_name} on the held-out layouts (the 95 % intervals do not overlap)."
            )
        } else {
            format!(
                "{a_name} is ahead of {b_name} on the held-out layouts, but the 95 % intervals overlap: it does not clearly beat {b_name}."
            )
        }
    } else if disjoint {
        format!(
            "{a_name} does **not** beat {b_name}: {b_name} is better on the held-out layouts (the 95 % intervals do not overlap)."
        )
    } else {
        format!(
            "{a_name} does **not** beat {b_name} on the held-out layouts: {b_name} is ahead, within overlapping 95 % intervals."
        )
    }
}

/// How the base parameters are called: "Table 1" when every searched setting is a model
/// parameter at its Table 1 default.
pub fn base_name(tune: &Tune, r: &TuneResult) -> &'static str {
    let table1 =
        tune.file.search.iter().zip(&r.base_values).all(|(p, v)| {
            phaseswarm_core::ModelParams::info(&p.name).is_some_and(|i| i.default == *v)
        });
    if table1 {
        "Table 1"
    } else {
        "the base parameters"
    }
}

/// "The best 3 candidates of each optimizer are", or what the budget left of them.
fn reevaluated_words(best: u64, re: &[Evaluation]) -> String {
    let per = |o: crate::engine::Optimizer| re.iter().filter(|e| e.optimizer == Some(o)).count();
    let (c, r) = (
        per(crate::engine::Optimizer::Cma),
        per(crate::engine::Optimizer::Random),
    );
    let n = |k: usize| {
        if k == 1 {
            "The best candidate".to_string()
        } else {
            format!("The best {k} candidates")
        }
    };
    if c as u64 == best && (r == 0 || r as u64 == best) {
        format!("{} of each optimizer are", n(best as usize))
    } else if r == 0 || r == c {
        format!(
            "{} of each optimizer ({best} asked; the budget gave no more distinct ones) {}",
            n(c),
            if c == 1 { "is" } else { "are" }
        )
    } else {
        format!(
            "{} of CMA-ES and {} of random search are",
            n(c),
            n(r).to_lowercase()
        )
    }
}

/// The text of `TUNE.md`.
pub fn report(tune: &Tune, r: &TuneResult, plot: Option<&str>) -> String {
    let f = &tune.file;
    let mut o = String::new();
    let _ = writeln!(o, "# Tune `{}`\n", f.name);
    if let Some(d) = &f.description {
        let _ = writeln!(o, "{d}\n");
    }
    let _ = writeln!(
        o,
        "Objective: {} ({}), success criterion `{}`. Method and fixed settings: {}.\n",
        f.objective.describe(),
        if f.objective.maximize() {
            "higher is better"
        } else {
            "lower is better"
        },
        f.objective.criterion.name(),
        if f.fixed.is_empty() {
            "those of the base scenario".to_string()
        } else {
            f.fixed
                .iter()
                .map(|s| format!("{} = {}", s.name, s.value.label()))
                .collect::<Vec<_>>()
                .join(", ")
        }
    );
    let _ = writeln!(
        o,
        "CMA-ES (population {}, initial step {} on the unit box, seed {}) {}: {} evaluation{} each, every one on the same {} training layouts (seeds {}–{}: common random numbers). \
         {} re-evaluated on {} further layouts (seeds {}–{}) and the best there is chosen. \
         The choices and the base parameters are then compared on {} held-out layouts (seeds {}–{}), never used before. \
         {} runs in all.\n",
        f.population(),
        f.sigma,
        f.seed,
        if r.random.is_empty() {
            "alone (no baseline)"
        } else {
            "and uniform random search in the same box (same budget, same seeds)"
        },
        r.cma.len(),
        if r.cma.len() == 1 { "" } else { "s" },
        f.training.count,
        f.training.first,
        f.training.last(),
        reevaluated_words(f.reevaluate_best, &r.reevaluated),
        f.reevaluate.count,
        f.reevaluate.first,
        f.reevaluate.last(),
        f.held_out.count,
        f.held_out.first,
        f.held_out.last(),
        r.runs.0
    );
    let _ = writeln!(o, "## Held-out result\n");
    if let Some(w) = warning(tune, r) {
        let _ = writeln!(o, "**Warning: {w}**\n");
    }
    let _ = writeln!(
        o,
        "| parameters | objective (95 % interval) | success rate [95 % Wilson] | violated r_s or r_so | could not start |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|");
    for e in &r.held_out {
        let name = match e.optimizer {
            None => format!("base: {}", base_name(tune, r)),
            Some(crate::engine::Optimizer::Cma) => format!("{} (CMA-ES's choice)", e.label()),
            Some(crate::engine::Optimizer::Random) => {
                format!("{} (random search's choice)", e.label())
            }
        };
        let _ = writeln!(
            o,
            "| {name} | {} | {} | {} | {} |",
            fmt_value(tune, &e.value),
            fmt_success(&e.value),
            e.value.violations,
            e.value.errors
        );
    }
    let _ = writeln!(
        o,
        "\nA run that comes below r_s or r_so by more than 1e-6 m counts as a failed run in the objective and the success rate, whatever it reached.\n"
    );
    let base = &r.held_out[0];
    let tuned = &r.held_out[1];
    let _ = writeln!(
        o,
        "- {}",
        compare(tune, tuned, base, "CMA-ES's choice", base_name(tune, r))
    );
    if let Some(rnd) = r.held_out.get(2) {
        let _ = writeln!(
            o,
            "- {}",
            compare(
                tune,
                tuned,
                rnd,
                "CMA-ES's choice",
                "random search's choice"
            )
        );
    }
    o.push('\n');
    let _ = writeln!(o, "## Chosen values\n");
    let _ = write!(
        o,
        "| setting | base ({}) | CMA-ES's choice |",
        base_name(tune, r)
    );
    let rc = r.random_chosen.map(|i| &r.random[i]);
    if rc.is_some() {
        o.push_str(" random search's choice |");
    }
    o.push_str(" bounds | scale |\n|---|---|---|");
    if rc.is_some() {
        o.push_str("---|");
    }
    o.push_str("---|---|\n");
    for (i, p) in f.search.iter().enumerate() {
        let _ = write!(
            o,
            "| `{}` | {} | {:.4} |",
            p.name, r.base_values[i], r.cma[r.chosen].values[i]
        );
        if let Some(e) = rc {
            let _ = write!(o, " {:.4} |", e.values[i]);
        }
        let _ = writeln!(o, " [{}, {}] | {} |", p.min, p.max, p.scale.name());
    }
    let _ = writeln!(
        o,
        "\n`best.toml` holds CMA-ES's choice as a scenario file (`phaseswarm run best.toml --seed S --out DIR`); {} stays the default everywhere.\n",
        base_name(tune, r)
    );
    let _ = writeln!(o, "## Convergence\n");
    if let Some(p) = plot {
        let _ = writeln!(o, "![best-so-far objective vs evaluations]({p})\n");
    }
    let _ = writeln!(
        o,
        "Training objective of the best candidate so far (on the {} training layouts):\n",
        f.training.count
    );
    let bc = best_so_far(tune, &r.cma);
    let br = best_so_far(tune, &r.random);
    let marks: Vec<usize> = [1usize, 5, 10, 20, 30, 40, 50, 60, 80, 100]
        .into_iter()
        .filter(|&m| m < r.cma.len())
        .chain(std::iter::once(r.cma.len()))
        .collect();
    let _ = write!(o, "| evaluations | CMA-ES |");
    if !br.is_empty() {
        o.push_str(" random search |");
    }
    o.push_str("\n|---|---|");
    if !br.is_empty() {
        o.push_str("---|");
    }
    o.push('\n');
    for m in marks {
        let _ = write!(o, "| {m} | {:.4} |", bc[m - 1]);
        if !br.is_empty() {
            let _ = write!(o, " {:.4} |", br[m - 1]);
        }
        o.push('\n');
    }
    if !r.reevaluated.is_empty() {
        let _ = writeln!(o, "\n## Re-evaluation of the best candidates\n");
        let _ = writeln!(
            o,
            "| candidate | training | violated (training) | re-evaluation | violated (re-evaluation) |\n|---|---|---|---|---|"
        );
        for e in &r.reevaluated {
            let train = match e.optimizer {
                Some(crate::engine::Optimizer::Cma) => &r.cma[e.index as usize],
                _ => &r.random[e.index as usize],
            };
            let _ = writeln!(
                o,
                "| {} | {} | {}/{} | {} | {}/{} |",
                e.label(),
                fmt_value(tune, &train.value),
                train.value.violations,
                train.value.n,
                fmt_value(tune, &e.value),
                e.value.violations,
                e.value.n
            );
        }
        let _ = writeln!(
            o,
            "\nThe training value of the best candidate is biased upwards (it is the maximum of many noisy estimates); the re-evaluation and held-out values are not."
        );
    }
    let _ = writeln!(
        o,
        "\nFiles: `tune.csv` (every evaluation), `best.toml`, `evals/`, `reevaluate/`, `held-out/` (one sweep directory per evaluation, each with its `runs.csv`)."
    );
    o
}

/// Write `plots/convergence.{png,svg}`; returns the PNG path relative to `out`.
pub fn plot(tune: &Tune, r: &TuneResult, out: &Path) -> Result<String> {
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let series = |name: &str, evals: &[Evaluation]| ConvergenceSeries {
        label: name.to_string(),
        values: evals.iter().map(|e| e.value.value).collect(),
        best: best_so_far(tune, evals),
    };
    let mut s = vec![series("CMA-ES", &r.cma)];
    if !r.random.is_empty() {
        s.push(series("random search", &r.random));
    }
    let mut refs = Vec::new();
    let base = &r.held_out[0];
    refs.push((
        format!(
            "{}, held-out ({} layouts)",
            base_name(tune, r),
            base.value.n
        ),
        base.value.value,
    ));
    let subtitle = format!(
        "points: each evaluation on the {} training layouts; lines: best so far; dashed: the base parameters on the held-out layouts",
        tune.file.training.count
    );
    let y = match tune.file.objective.kind {
        ObjectiveKind::Success => "success rate (training layouts)".to_string(),
        _ => tune.file.objective.describe(),
    };
    convergence_figure(
        &dir.join("convergence"),
        &ConvergenceChart {
            title: &format!("tune {}: best so far", tune.file.name),
            subtitle: &subtitle,
            x_desc: "evaluations",
            y_desc: &y,
            series: &s,
            refs: &refs,
        },
    )
    .map_err(|e| bad(format!("{e}")))?;
    Ok("plots/convergence.png".into())
}

/// Write every output of a finished tune into `out`.
pub fn write_all(tune: &Tune, r: &TuneResult, out: &Path) -> Result<()> {
    let best = best_toml(tune, r)?;
    write_atomic(&out.join(CSV), csv(tune, r).as_bytes())?;
    write_atomic(&out.join(BEST), best.as_bytes())?;
    let p = plot(tune, r, out)?;
    write_atomic(&out.join(REPORT), report(tune, r, Some(&p)).as_bytes())?;
    Ok(())
}
