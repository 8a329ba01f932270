//! Per-configuration statistics (`summary.csv`) from the rows of `runs.csv`.

use super::plan::Plan;
use super::records::{RunRecord, Status, cell, num};
use crate::stats::{Proportion, median};
use phaseswarm_core::diagnosis::FailureMode;

/// Quantile `p` ∈ [0, 1] of sorted `values` by linear interpolation between order statistics
/// (Hyndman & Fan type 7, the default of R, NumPy and pandas); NaN when empty.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The line of one configuration's rates in the summaries `phaseswarm sweep`, `merge` and
/// `study` print, with the arrive-and-stay rate first when `arrive_first` (the headline of the
/// `robust` and `faults` studies: reaching the target alone can be a passing visit).
pub fn config_line(plan: &Plan, s: &ConfigStats, arrive_first: bool) -> String {
    let c = &plan.configs[s.config];
    let mut line = if s.success.n == 0 {
        format!("  [{}] {}: no run could start", s.config, plan.describe(c))
    } else if arrive_first {
        format!(
            "  [{}] {}: arrived and stayed {}, reached the target {}",
            s.config,
            plan.describe(c),
            s.arrived,
            s.success
        )
    } else {
        format!(
            "  [{}] {}: reached the target {}",
            s.config,
            plan.describe(c),
            s.success
        )
    };
    if s.deadlock.n > 0 {
        line.push_str(&format!(", deadlocked {}", s.deadlock));
    }
    if s.below_rs.k > 0 {
        line.push_str(&format!(", below r_s {}", s.below_rs));
    }
    if s.errors > 0 {
        line.push_str(&format!(", {} runs could not start", s.errors));
    }
    line
}

/// Statistics of one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigStats {
    /// Configuration index.
    pub config: usize,
    /// Its cells (method, jitter, robots, other axes).
    pub labels: Vec<String>,
    /// Runs recorded.
    pub runs: usize,
    /// Runs that could not start.
    pub errors: usize,
    /// Runs stopped on a non-finite state.
    pub non_finite: usize,
    /// Runs that ended once they had arrived and stayed (`ended = decided`, `stop_when_decided`).
    pub decided: usize,
    /// Mean simulated span of the runs that started (s): the span their measures cover.
    pub simulated_s_mean: f64,
    /// Runs whose swarm centre reached the target, of the runs that started.
    pub success: Proportion,
    /// Runs that stalled at some time (a 5 s window below 0.01 m/s outside the target, see
    /// `docs/terms.md`), of the runs that started — whether or not they reached the target later.
    pub stall: Proportion,
    /// Runs that deadlocked (stalled and never reached the target), of the runs that started.
    pub deadlock: Proportion,
    /// Runs whose closest pair came below r_s − 1e-6 m (they violate the safety distance), of
    /// the runs that started.
    pub below_rs: Proportion,
    /// Runs that ended in more than one group, of the runs that started.
    pub split: Proportion,
    /// Median success time (s), NaN without successes.
    pub success_time_median: f64,
    /// First quartile (s).
    pub success_time_q1: f64,
    /// Third quartile (s).
    pub success_time_q3: f64,
    /// Smallest pair distance over all runs (m).
    pub min_pair_distance: f64,
    /// Smallest obstacle clearance over all runs (m).
    pub min_obstacle_clearance: f64,
    /// Relaxed QPs over all runs (robot-steps).
    pub qp_relaxed_count: u64,
    /// Runs with at least one relaxed QP.
    pub qp_relaxed_runs: usize,
    /// Runs that arrived and stayed, of the runs that started.
    pub arrived: Proportion,
    /// Runs of each failure mode (in the order of [`FailureMode::ALL`]), of the runs that started.
    pub modes: [Proportion; 6],
    /// Robot-steps at the input limit over all runs (runs with `[faults.input_limit]`).
    pub input_limited_count: u64,
    /// Robot-steps whose QP was relaxed because of the input limit, over all runs.
    pub limit_relaxed_count: u64,
    /// What phase messages and failures did, over the runs that started with them.
    pub faults: FaultStats,
    /// The flow through the gate, over the runs that started with one.
    pub gate: GateStats,
}

/// The columns of `summary.csv` after the fault blocks in a sweep with a gate
/// ([`super::records::GATE_TAIL`]): over the configuration's runs that started, a number cell
/// empty when no run defines it.
pub const SUMMARY_GATE_TAIL: [&str; 5] = [
    "gate_crossed_mean",
    "gate_flow_median",
    "gate_speed_median",
    "gate_bound_median",
    "gate_efficiency_median",
];

/// The flow through the gate in a configuration's runs (the [`SUMMARY_GATE_TAIL`] columns).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateStats {
    /// Mean robots crossed per run.
    pub crossed_mean: f64,
    /// Median steady flow (robots/s) over the runs that define it.
    pub flow_median: f64,
    /// Median speed through the gate (m/s).
    pub speed_median: f64,
    /// Median lane bound (robots/s).
    pub bound_median: f64,
    /// Median of each run's flow over its bound.
    pub efficiency_median: f64,
}

impl GateStats {
    fn of(runs: &[&super::records::Metrics]) -> GateStats {
        let g: Vec<_> = runs.iter().filter_map(|m| m.gate).collect();
        let med = |f: &dyn Fn(&super::records::GateCells) -> Option<f64>| {
            let mut v: Vec<f64> = g.iter().filter_map(f).collect();
            median(&mut v)
        };
        GateStats {
            crossed_mean: g.iter().map(|x| x.crossed as f64).sum::<f64>() / g.len() as f64,
            flow_median: med(&|x| x.flow),
            speed_median: med(&|x| x.speed),
            bound_median: med(&|x| x.bound),
            efficiency_median: med(&|x| x.efficiency()),
        }
    }
}

/// The columns after [`SUMMARY_TAIL`] in a sweep with fault columns
/// ([`super::records::FAULT_TAIL`]): the sums over the configuration's runs.
pub const SUMMARY_FAULT_TAIL: [&str; 2] = ["input_limited_count", "limit_relaxed_count"];

/// What the fault models did in a configuration's runs (the [`SUMMARY_MESSAGE_FAILURE_TAIL`] columns).
#[derive(Debug, Clone, PartialEq)]
pub struct FaultStats {
    /// The success rule of its runs (`all-robots`, `running-robots`), empty without faults.
    pub success_rule: String,
    /// Mean robots failed per run.
    pub robots_failed_mean: f64,
    /// Lost phase messages over all runs, of those due.
    pub message_loss_fraction: f64,
    /// Largest phase age in any run (periods).
    pub phase_age_max: f64,
    /// Mean over runs of the mean phase age (periods).
    pub phase_age_mean: f64,
    /// Mean over runs of the share of unknown neighbour phases.
    pub phase_unknown_fraction: f64,
    /// Runs that ended with a running robot cut off from the target by stopped ones
    /// (`robots_cut_off` ≥ 1: no free path exists, so no controller could have arrived).
    pub cut_off_runs: f64,
}

impl FaultStats {
    fn of(runs: &[&super::records::Metrics]) -> FaultStats {
        let f: Vec<_> = runs.iter().filter_map(|m| m.faults.as_ref()).collect();
        let Some(first) = f.first() else {
            return FaultStats {
                success_rule: String::new(),
                robots_failed_mean: f64::NAN,
                message_loss_fraction: f64::NAN,
                phase_age_max: f64::NAN,
                phase_age_mean: f64::NAN,
                phase_unknown_fraction: f64::NAN,
                cut_off_runs: f64::NAN,
            };
        };
        let mean = |v: Vec<f64>| v.iter().sum::<f64>() / v.len() as f64;
        let (due, lost) = f.iter().fold((0u64, 0u64), |(d, l), x| {
            (d + x.report.messages_due, l + x.report.messages_lost)
        });
        FaultStats {
            success_rule: first.success_rule.clone(),
            robots_failed_mean: mean(f.iter().map(|x| x.report.robots_failed as f64).collect()),
            message_loss_fraction: lost as f64 / due as f64,
            phase_age_max: f
                .iter()
                .map(|x| x.report.phase_age_max as f64)
                .fold(0.0, f64::max),
            phase_age_mean: mean(f.iter().filter_map(|x| x.report.phase_age_mean).collect()),
            phase_unknown_fraction: mean(
                f.iter()
                    .filter_map(|x| x.report.phase_unknown_fraction)
                    .collect(),
            ),
            cut_off_runs: f
                .iter()
                .filter(|x| x.report.robots_cut_off.is_some_and(|k| k > 0))
                .count() as f64,
        }
    }
}

/// The columns of `summary.csv` after [`SUMMARY_TAIL`] (and [`SUMMARY_FAULT_TAIL`]) in a sweep
/// with phase messages or failures (docs/faults.md); an empty number cell: not defined (no message was due, no phase known).
pub const SUMMARY_MESSAGE_FAILURE_TAIL: [&str; 7] = [
    "success_rule",
    "robots_failed_mean",
    "message_loss_fraction",
    "phase_age_max",
    "phase_age_mean",
    "phase_unknown_fraction",
    "cut_off_runs",
];

/// The `summary.csv` column stem of a failure mode: `mode_leader_encircled`.
#[cfg(test)]
fn mode_column(m: FailureMode) -> String {
    format!("mode_{}", m.name().replace('-', "_"))
}

/// The columns of `summary.csv` after the configuration's cells.
pub const SUMMARY_TAIL: [&str; 60] = [
    "runs",
    "errors",
    "non_finite",
    "decided",
    "simulated_s_mean",
    "started",
    "successes",
    "success_rate",
    "success_lo",
    "success_hi",
    "stalls",
    "stall_rate",
    "stall_lo",
    "stall_hi",
    "split_runs",
    "split_rate",
    "split_lo",
    "split_hi",
    "success_time_median",
    "success_time_q1",
    "success_time_q3",
    "success_time_iqr",
    "min_pair_distance",
    "min_obstacle_clearance",
    "qp_relaxed_count",
    "qp_relaxed_runs",
    "deadlocks",
    "deadlock_rate",
    "deadlock_lo",
    "deadlock_hi",
    "below_rs_runs",
    "below_rs_rate",
    "arrived",
    "arrived_rate",
    "arrived_lo",
    "arrived_hi",
    "mode_reached",
    "mode_reached_rate",
    "mode_reached_lo",
    "mode_reached_hi",
    "mode_leader_encircled",
    "mode_leader_encircled_rate",
    "mode_leader_encircled_lo",
    "mode_leader_encircled_hi",
    "mode_jammed_at_gap",
    "mode_jammed_at_gap_rate",
    "mode_jammed_at_gap_lo",
    "mode_jammed_at_gap_hi",
    "mode_split",
    "mode_split_rate",
    "mode_split_lo",
    "mode_split_hi",
    "mode_stalled_other",
    "mode_stalled_other_rate",
    "mode_stalled_other_lo",
    "mode_stalled_other_hi",
    "mode_timeout_moving",
    "mode_timeout_moving_rate",
    "mode_timeout_moving_lo",
    "mode_timeout_moving_hi",
];

/// Tolerance under r_s before a run counts as violating it: the CBF holds at the sampling
/// instants, so robots sliding past each other at contact dip inside r_s by ~1e-7 m between them.
pub const R_S_TOLERANCE: f64 = 1e-6;

/// Statistics of every configuration of `plan` from `records` (any order).
pub fn summarize<'a>(
    plan: &Plan,
    records: impl Iterator<Item = &'a RunRecord>,
) -> Vec<ConfigStats> {
    let mut by_config: Vec<Vec<&RunRecord>> = vec![Vec::new(); plan.configs.len()];
    for r in records {
        if let Some(v) = by_config.get_mut(r.config) {
            v.push(r);
        }
    }
    plan.configs
        .iter()
        .zip(by_config)
        .map(|(c, rs)| {
            let started: Vec<_> = rs.iter().filter_map(|r| r.metrics.as_ref()).collect();
            let n = started.len();
            let count = |f: &dyn Fn(&super::records::Metrics) -> bool| {
                started.iter().filter(|m| f(m)).count()
            };
            let mut times: Vec<f64> = started.iter().filter_map(|m| m.success_time).collect();
            let r_s = c
                .spec
                .as_ref()
                .map_or(f64::NAN, |s| s.base.params.safety_distance);
            let med = median(&mut times);
            ConfigStats {
                config: c.combo.index,
                labels: c.labels.clone(),
                runs: rs.len(),
                errors: rs.iter().filter(|r| r.status == Status::Error).count(),
                non_finite: rs.iter().filter(|r| r.status == Status::NonFinite).count(),
                decided: count(&|m| m.ended == "decided"),
                simulated_s_mean: started.iter().map(|m| m.simulated_s).sum::<f64>() / n as f64,
                success: Proportion::wilson(count(&|m| m.success_time.is_some()), n),
                stall: Proportion::wilson(count(&|m| m.stall_time.is_some()), n),
                deadlock: Proportion::wilson(
                    count(&|m| m.stall_time.is_some() && m.success_time.is_none()),
                    n,
                ),
                below_rs: Proportion::wilson(
                    count(&|m| m.min_pair_distance < r_s - R_S_TOLERANCE),
                    n,
                ),
                split: Proportion::wilson(count(&|m| m.final_components > 1), n),
                success_time_median: med,
                success_time_q1: quantile(&times, 0.25),
                success_time_q3: quantile(&times, 0.75),
                min_pair_distance: started
                    .iter()
                    .map(|m| m.min_pair_distance)
                    .fold(f64::INFINITY, f64::min),
                min_obstacle_clearance: started
                    .iter()
                    .map(|m| m.min_obstacle_clearance)
                    .fold(f64::INFINITY, f64::min),
                qp_relaxed_count: started.iter().map(|m| m.qp_relaxed_count).sum(),
                qp_relaxed_runs: count(&|m| m.qp_relaxed_count > 0),
                arrived: Proportion::wilson(count(&|m| m.arrived_and_stayed), n),
                modes: FailureMode::ALL
                    .map(|mode| Proportion::wilson(count(&|m| m.failure_mode == mode.name()), n)),
                input_limited_count: started.iter().filter_map(|m| m.input_limited_count).sum(),
                limit_relaxed_count: started.iter().filter_map(|m| m.limit_relaxed_count).sum(),
                faults: FaultStats::of(&started),
                gate: GateStats::of(&started),
            }
        })
        .collect()
}

/// The text of `summary.csv`.
pub fn summary_csv(plan: &Plan, stats: &[ConfigStats]) -> String {
    let mut cols: Vec<&str> = vec!["config"];
    cols.extend(plan.columns.iter().map(String::as_str));
    cols.extend(SUMMARY_TAIL);
    if plan.fault_columns.limit {
        cols.extend(SUMMARY_FAULT_TAIL);
    }
    if plan.fault_columns.messages_failures {
        cols.extend(SUMMARY_MESSAGE_FAILURE_TAIL);
    }
    if plan.fault_columns.gate {
        cols.extend(SUMMARY_GATE_TAIL);
    }
    let mut out = cols.join(",");
    out.push('\n');
    let rate = |p: &Proportion| -> [String; 3] {
        if p.n == 0 {
            [String::new(), String::new(), String::new()]
        } else {
            [num(p.rate()), num(p.lo), num(p.hi)]
        }
    };
    for s in stats {
        let mut cells: Vec<String> = vec![s.config.to_string()];
        cells.extend(s.labels.iter().map(|l| cell(l).into_owned()));
        cells.push(s.runs.to_string());
        cells.push(s.errors.to_string());
        cells.push(s.non_finite.to_string());
        cells.push(s.decided.to_string());
        cells.push(num(s.simulated_s_mean));
        cells.push(s.success.n.to_string());
        cells.push(s.success.k.to_string());
        cells.extend(rate(&s.success));
        cells.push(s.stall.k.to_string());
        cells.extend(rate(&s.stall));
        cells.push(s.split.k.to_string());
        cells.extend(rate(&s.split));
        cells.push(num(s.success_time_median));
        cells.push(num(s.success_time_q1));
        cells.push(num(s.success_time_q3));
        cells.push(num(s.success_time_q3 - s.success_time_q1));
        cells.push(num(s.min_pair_distance));
        cells.push(num(s.min_obstacle_clearance));
        cells.push(s.qp_relaxed_count.to_string());
        cells.push(s.qp_relaxed_runs.to_string());
        cells.push(s.deadlock.k.to_string());
        cells.extend(rate(&s.deadlock));
        cells.push(s.below_rs.k.to_string());
        cells.push(rate(&s.below_rs)[0].clone());
        for p in std::iter::once(&s.arrived).chain(&s.modes) {
            cells.push(p.k.to_string());
            cells.extend(rate(p));
        }
        if plan.fault_columns.limit {
            cells.push(s.input_limited_count.to_string());
            cells.push(s.limit_relaxed_count.to_string());
        }
        if plan.fault_columns.messages_failures {
            let f = &s.faults;
            cells.push(cell(&f.success_rule).into_owned());
            cells.extend(
                [
                    f.robots_failed_mean,
                    f.message_loss_fraction,
                    f.phase_age_max,
                    f.phase_age_mean,
                    f.phase_unknown_fraction,
                    f.cut_off_runs,
                ]
                .map(num),
            );
        }
        if plan.fault_columns.gate {
            let g = &s.gate;
            cells.extend(
                [
                    g.crossed_mean,
                    g.flow_median,
                    g.speed_median,
                    g.bound_median,
                    g.efficiency_median,
                ]
                .map(num),
            );
        }
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_columns_follow_the_modes() {
        let at = SUMMARY_TAIL
            .iter()
            .position(|c| *c == "mode_reached")
            .unwrap();
        for (k, m) in FailureMode::ALL.into_iter().enumerate() {
            let stem = mode_column(m);
            assert_eq!(SUMMARY_TAIL[at + 4 * k], stem);
            assert_eq!(SUMMARY_TAIL[at + 4 * k + 1], format!("{stem}_rate"));
            assert_eq!(SUMMARY_TAIL[at + 4 * k + 3], format!("{stem}_hi"));
        }
        assert_eq!(at + 4 * FailureMode::ALL.len(), SUMMARY_TAIL.len());
    }

    #[test]
    fn quantiles_interpolate_like_numpy() {
        // numpy.quantile([1, 2, 3, 4], [0.25, 0.5, 0.75]) = [1.75, 2.5, 3.25]
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(
            (quantile(&v, 0.25), quantile(&v, 0.5), quantile(&v, 0.75)),
            (1.75, 2.5, 3.25)
        );
        assert_eq!(quantile(&[7.0], 0.25), 7.0);
        assert!(quantile(&[], 0.5).is_nan());
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
    }
}
