//! `STUDY.md` of `phaseswarm study faults`: each fault model of docs/faults.md (sensing noise
//! with and without the robust margin, lost and late phase messages, failed followers, a failed
//! leader, input limits) against every method of the sweep files, on the held-out layouts of
//! `study robust`: arrival, failure modes, safety — and, for each level, whether safety is
//! guaranteed, only observed, or broken.
//!
//! As in `study robust`, nothing here names a method: the methods are read from the
//! configurations. What the theory guarantees is stated per fault model ([`guarantee`]), from
//! the settings of a configuration; what was observed is counted.

use super::robust::{config_row_head, config_table_head, methods, pool, split_label};
use super::tables::{Done, figures, metres, pct};
use phaseswarm_runs::sweep::file::Scalar;
use phaseswarm_runs::sweep::records::RunRecord;
use phaseswarm_runs::sweep::summary::ConfigStats;
use std::fmt::Write as _;
use std::path::Path;

/// The tolerance of the safety counts: a run violates r_s when its smallest pair distance is
/// below r_s − 1e-6 (and r_so likewise).
const TOL: f64 = 1e-6;

/// Safety of one configuration's runs, counted on the exact values.
#[derive(Debug, Clone, Copy)]
struct Safety {
    /// Runs that started.
    n: usize,
    /// Runs whose smallest pair distance is below r_s − 1e-6.
    below_rs: usize,
    /// Runs whose smallest obstacle clearance is below r_so − 1e-6.
    below_rso: usize,
    /// Runs that did either.
    broken: usize,
    /// Smallest pair distance over the runs.
    min_pair: f64,
    /// Smallest obstacle clearance over the runs.
    min_clearance: f64,
    /// Runs with a step the proof does not cover (a relaxed QP).
    uncovered: usize,
}

fn safety(records: &[&RunRecord], r_s: f64, r_so: f64) -> Safety {
    let mut s = Safety {
        n: 0,
        below_rs: 0,
        below_rso: 0,
        broken: 0,
        min_pair: f64::INFINITY,
        min_clearance: f64::INFINITY,
        uncovered: 0,
    };
    for m in records.iter().filter_map(|r| r.metrics.as_ref()) {
        s.n += 1;
        let (pair, obstacle) = (
            m.min_pair_distance < r_s - TOL,
            m.min_obstacle_clearance < r_so - TOL,
        );
        s.below_rs += usize::from(pair);
        s.below_rso += usize::from(obstacle);
        s.broken += usize::from(pair || obstacle);
        s.uncovered += usize::from(m.qp_relaxed_count > 0);
        s.min_pair = s.min_pair.min(m.min_pair_distance);
        s.min_clearance = s.min_clearance.min(m.min_obstacle_clearance);
    }
    s
}

/// The value of `setting` in configuration `s` of sweep `d`, as a number (a count counts).
fn number(d: &Done, s: &ConfigStats, setting: &str) -> Option<f64> {
    match d
        .plan
        .sweep
        .value(&d.plan.configs[s.config].combo, setting)?
    {
        Scalar::Number(x) => Some(*x),
        Scalar::Count(n) => Some(*n as f64),
        _ => None,
    }
}

/// The label of `setting` in configuration `s` of sweep `d` (empty when unset).
fn text(d: &Done, s: &ConfigStats, setting: &str) -> String {
    d.plan
        .sweep
        .value(&d.plan.configs[s.config].combo, setting)
        .map(|v| v.label())
        .unwrap_or_default()
}

/// How strongly safety (h ≥ 0 for every pair and obstacle) is backed in configuration `s`:
/// `Some(what the proof rests on)` when docs/faults.md proves, at this level, the property the
/// fault-free method has (each robot's input satisfies its true CBF rows at every sampling
/// instant where its QP is solved), `None` when only runs can tell. The rule reads the
/// configuration's settings, so a new level of a known fault model is classified without
/// touching this function.
fn guarantee(d: &Done, s: &ConfigStats) -> Option<&'static str> {
    let noise = number(d, s, "noise").unwrap_or(0.0);
    let margin = matches!(text(d, s, "faults.noise.margin").as_str(), "true" | "1");
    if noise > 0.0 {
        return margin.then_some(
            "robust margin: the noisy rows imply the true ones at solved QPs with ‖u‖ ≤ U (docs/faults.md); relaxed QPs are not covered",
        );
    }
    let u_max = number(d, s, "faults.input_limit.u_max").unwrap_or(f64::INFINITY);
    if u_max.is_finite() {
        return Some(
            "the limited QP keeps every row where it is solved; a QP the limit relaxes keeps none (counted)",
        );
    }
    let failures = number(d, s, "faults.failures.count").unwrap_or(0.0) > 0.0
        || text(d, s, "faults.failures.leader") == "true";
    if failures {
        return Some(if text(d, s, "faults.failures.mode") == "vanish" {
            "a vanished robot is in no row; the others keep the method's own property"
        } else {
            "a stopped robot has u = 0, and its neighbour takes the whole pair row, which then holds exactly"
        });
    }
    let messages = number(d, s, "faults.messages.loss").unwrap_or(0.0) > 0.0
        || number(d, s, "faults.messages.delay").unwrap_or(0.0) > 0.0;
    Some(if messages {
        "as without faults: the CBF rows use no phase, so messages cannot touch them"
    } else {
        "no fault at this level: the method's own property"
    })
}

/// How far below its bound the worst distance fell: µm for the numerical misses of a CBF in
/// discrete time, mm or cm for real ones.
fn depth(m: f64) -> String {
    if m < 1e-3 {
        format!("{:.1} µm", m * 1e6)
    } else if m < 0.1 {
        format!("{:.1} mm", m * 1e3)
    } else {
        format!("{:.1} cm", m * 1e2)
    }
}

/// The one-word verdict of a configuration: guaranteed (a proof covers this level and every
/// step of every run: no run had a relaxed QP, and none broke r_s or r_so), observed (none broke
/// them, but no proof covers this level or some run had a step outside it), or broken.
fn verdict(guaranteed: Option<&str>, s: &Safety) -> &'static str {
    match (s.broken, guaranteed, s.uncovered) {
        (0, Some(_), 0) => "guaranteed",
        (0, _, _) => "observed",
        _ => "broken",
    }
}

/// Settings of a sweep in configuration order (the method left out).
fn settings(d: &Done) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for s in &d.stats {
        let (_, set) = split_label(d, s);
        if !out.contains(&set) {
            out.push(set);
        }
    }
    out
}

fn find<'a>(d: &'a Done, method: &str, setting: &str) -> Option<&'a ConfigStats> {
    d.stats.iter().find(|s| {
        let (m, set) = split_label(d, s);
        m == method && set == setting
    })
}

/// The overview: arrive-and-stay rate by setting and method, every sweep.
fn overview(w: &mut String, done: &[Done], methods: &[String]) {
    let _ = writeln!(w, "## Arrive-and-stay rate by fault level and method\n");
    let _ = write!(w, "| fault level |");
    for m in methods {
        let _ = write!(w, " `{m}` |");
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|{}", "---|".repeat(methods.len()));
    for d in done {
        for set in settings(d) {
            let _ = write!(w, "| {set} |");
            for m in methods {
                let cell = find(d, m, &set).map_or_else(|| "—".into(), |s| pct(&s.arrived));
                let _ = write!(w, " {cell} |");
            }
            let _ = writeln!(w);
        }
    }
    let _ = writeln!(w);
}

/// The safety overview: for each setting and method, the runs that broke r_s or r_so and the
/// verdict.
fn safety_overview(w: &mut String, done: &[Done], methods: &[String], r_s: f64, r_so: f64) {
    let _ = writeln!(
        w,
        "## Safety by fault level: guaranteed, observed, broken\n\n\
         Each cell: runs whose smallest pair distance fell below r_s − 1e-6 = {r_s} m − 1 µm or whose \
         smallest obstacle clearance fell below r_so − 1e-6, out of the runs, then the verdict. \
         **guaranteed**: docs/faults.md proves at this level what the fault-free method has — every \
         robot's input satisfies its true CBF rows at each sampling instant where its QP is solved — \
         no run had a relaxed QP (a step the proof does not cover), and no run broke r_s or r_so; \
         **observed**: no run broke them, but no proof covers this level or some run had relaxed \
         QPs (their number of runs in brackets); **broken**: some run broke it, by as much as the cell says (a miss of a few µm is the \
         discrete-time step of a CBF that holds in continuous time; centimetres are a real loss of \
         safety). The column `proof` says what the proof rests on.\n"
    );
    let _ = write!(w, "| fault level | proof |");
    for m in methods {
        let _ = write!(w, " `{m}` |");
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|---|{}", "---|".repeat(methods.len()));
    for d in done {
        for set in settings(d) {
            let proof = methods
                .iter()
                .find_map(|m| find(d, m, &set))
                .and_then(|s| guarantee(d, s))
                .unwrap_or("none");
            let _ = write!(w, "| {set} | {proof} |");
            for m in methods {
                let cell = find(d, m, &set).map_or_else(
                    || "—".into(),
                    |s| {
                        let safe = safety(&d.records_of(s.config), r_s, r_so);
                        let v = verdict(guarantee(d, s), &safe);
                        let worst = (r_s - safe.min_pair).max(r_so - safe.min_clearance);
                        let uncovered = if safe.uncovered > 0 {
                            format!(" ({} runs with relaxed QPs)", safe.uncovered)
                        } else {
                            String::new()
                        };
                        if safe.broken > 0 {
                            format!(
                                "{}/{} {v}, {} below{uncovered}",
                                safe.broken,
                                safe.n,
                                depth(worst)
                            )
                        } else {
                            format!("0/{} {v}{uncovered}", safe.n)
                        }
                    },
                );
                let _ = write!(w, " {cell} |");
            }
            let _ = writeln!(w);
        }
    }
    let _ = writeln!(w);
}

/// One sweep: every configuration with its rates, failure modes and safety.
/// Runs whose stopped robots cut a running robot off from the target (`robots_cut_off` ≥ 1),
/// and the arrive-and-stay rate with them counted apart; `None` when no run had a robot stop.
fn cut_off(records: &[&RunRecord]) -> Option<String> {
    let faults: Vec<_> = records
        .iter()
        .filter_map(|r| r.metrics.as_ref())
        .filter_map(|m| {
            Some((
                m.arrived_and_stayed,
                m.faults.as_ref()?.report.robots_cut_off?,
            ))
        })
        .collect();
    if faults.is_empty() {
        return None;
    }
    let cut = faults.iter().filter(|(_, c)| *c > 0).count();
    let rest: Vec<bool> = faults
        .iter()
        .filter(|(_, c)| *c == 0)
        .map(|(a, _)| *a)
        .collect();
    let arrived = rest.iter().filter(|&&a| a).count();
    let rate = if rest.is_empty() {
        "–".to_string()
    } else {
        let share = 100.0 * arrived as f64 / rest.len() as f64;
        format!("{arrived}/{} = {share:.1} %", rest.len())
    };
    Some(format!("{cut} · {rate}"))
}

fn sweep_section(w: &mut String, d: &Done, dir: &Path, r_s: f64, r_so: f64) {
    let _ = writeln!(
        w,
        "## `{}`: {}\n",
        d.name,
        d.plan.sweep.description.as_deref().unwrap_or("")
    );
    let cuts: Vec<Option<String>> = d
        .stats
        .iter()
        .map(|s| cut_off(&d.records_of(s.config)))
        .collect();
    let with_cuts = cuts.iter().any(Option::is_some);
    let mut columns = vec![
        "min pair distance",
        "runs below r_s",
        "min obstacle clearance",
        "runs below r_so",
        "relaxed QPs (runs)",
    ];
    if with_cuts {
        columns.push("runs with a robot cut off · arrive and stay without them");
    }
    config_table_head(w, "fault level", &columns);
    for (s, cut) in d.stats.iter().zip(&cuts) {
        config_row_head(w, d, s);
        let safe = safety(&d.records_of(s.config), r_s, r_so);
        let _ = write!(
            w,
            " {} | {}/{} | {} | {}/{} | {} ({}) |",
            metres(safe.min_pair),
            safe.below_rs,
            safe.n,
            metres(safe.min_clearance),
            safe.below_rso,
            safe.n,
            s.qp_relaxed_count,
            s.qp_relaxed_runs
        );
        if with_cuts {
            let _ = write!(w, " {} |", cut.as_deref().unwrap_or("–"));
        }
        let _ = writeln!(w);
    }
    if with_cuts {
        let _ = writeln!(
            w,
            "\nA robot is *cut off* when the stopped robots leave it no free path to the target \
             (`robots_cut_off`, a certified count: docs/faults.md); no controller could bring \
             it there, so those runs are counted apart here and kept in the rates above."
        );
    }
    let _ = writeln!(w);
    figures(w, d, dir);
}

/// The headline: for each sweep, the arrive-and-stay rate of every method pooled at the
/// sweep's worst level against its fault-free level, and the safety counts.
fn headline(w: &mut String, done: &[Done], methods: &[String], r_s: f64, r_so: f64) {
    let _ = writeln!(w, "## Headline\n");
    for d in done {
        let sets = settings(d);
        let (Some(first), Some(last)) = (sets.first(), sets.last()) else {
            continue;
        };
        let rate = |set: &str| {
            pool(
                methods
                    .iter()
                    .filter_map(|m| find(d, m, set))
                    .map(|s| &s.arrived),
            )
        };
        let mut broken = 0;
        let mut n = 0;
        for s in &d.stats {
            let safe = safety(&d.records_of(s.config), r_s, r_so);
            broken += safe.broken;
            n += safe.n;
        }
        // "noise: noise = 0, …" reads "at noise = 0, …".
        let prefix = format!("{}: ", d.name);
        let level = |s: &str| s.strip_prefix(&prefix).unwrap_or(s).to_string();
        let _ = writeln!(
            w,
            "- `{}`: every method pooled, arrive and stay {} at {} and {} at {}; runs that broke r_s or r_so: {broken}/{n}.",
            d.name,
            pct(&rate(first)),
            level(first),
            pct(&rate(last)),
            level(last),
        );
    }
    let _ = writeln!(w);
}

/// Write the report of the `faults` study.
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
    let (r_s, r_so) = (p.safety_distance, p.obstacle_safety_distance);
    let mut r = String::new();
    let w = &mut r;
    let _ = writeln!(
        w,
        "# phaseswarm study `faults`: what noise, lost and late messages, failed robots and input limits do to safety and arrival\n"
    );
    let _ = writeln!(
        w,
        "Produced by `phaseswarm study faults{}` (phaseswarm {}, {jobs} threads). Methods: {}. Every run is \
         the built-in narrow passage (20 robots, gap 2.5 m, leader at {} m/s, {} s, Table 1 parameters) \
         with start positions jittered by ±0.1 m, seeds 1000 + r for replicate r in every configuration \
         (the held-out layouts of `study robust`), and one fault model at one level; the fault models \
         and their parameters are in docs/faults.md. **Arrive and stay** and the failure modes are those \
         of `study robust` (docs/failure-modes.md); rates are k/n with 95% Wilson intervals.\n",
        super::tables::flags(replicates, done),
        env!("CARGO_PKG_VERSION"),
        methods
            .iter()
            .map(|m| format!("`{m}`"))
            .collect::<Vec<_>>()
            .join(", "),
        base.cruise_speed,
        base.duration,
    );
    super::tables::span_note(w, done);
    headline(w, done, &methods, r_s, r_so);
    overview(w, done, &methods);
    safety_overview(w, done, &methods, r_s, r_so);
    for d in done {
        sweep_section(w, d, dir, r_s, r_so);
    }
    super::tables::timing_section(w, done, total);
    let _ = writeln!(
        w,
        "## Files\n\nOne directory per fault model (`noise/`, `loss/`, …), each with `runs.csv` (one row per \
         run), `summary.csv` (one row per configuration), `plots/`, `sweep.resolved.toml` and `configs/`. \
         Repeat any run alone: `phaseswarm run SWEEP/configs/config-NNNN.toml --seed SEED --out DIR` with \
         the row's `config` and `seed`."
    );
    r
}
