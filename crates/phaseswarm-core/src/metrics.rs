//! Swarm measures, computed every step, and the run summary.

use crate::geometry::Vec2;
use crate::record::SeriesRow;
use serde::{Deserialize, Serialize};

/// Mean speed below which the swarm counts as stopped (m/s).
pub const STALL_SPEED: f64 = 0.01;
/// How long the swarm must stay stopped, outside the target, to count as stalled (s).
pub const STALL_WINDOW: f64 = 5.0;

/// A value and the time it was reached.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Extremum {
    /// The value.
    pub value: f64,
    /// When it was first reached (s).
    pub t: f64,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum Termination {
    /// Ran for the whole duration.
    Completed,
    /// Ended early, its outcome decided (`Scenario::stop_when_decided`): the swarm arrived and
    /// stayed, confirmed at the arrive-and-stay check ([`crate::diagnosis`]). The metrics cover
    /// the steps up to it; the verdict is the one the whole duration would give.
    Decided {
        /// Time (s) of the arrive-and-stay check, the last step simulated.
        t: f64,
    },
    /// A robot's state became non-finite; the run stopped there.
    NonFinite {
        /// Time (s) of the first non-finite state.
        t: f64,
        /// The robot.
        robot: usize,
    },
}

impl Termination {
    /// How the run ended, as `summary.json` and `runs.csv` write it (`ended`): `duration`,
    /// `decided` or `non-finite`.
    pub fn ended(&self) -> &'static str {
        match self {
            Termination::Completed => "duration",
            Termination::Decided { .. } => "decided",
            Termination::NonFinite { .. } => "non-finite",
        }
    }
}

/// The `termination` of `summary.json`: `completed`, `decided at t = 61.4 s (arrived and
/// stayed)`, or `non-finite state of robot 3 at t = 0.84 s`.
impl std::fmt::Display for Termination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Termination::Completed => f.write_str("completed"),
            Termination::Decided { t } => write!(f, "decided at t = {t} s (arrived and stayed)"),
            Termination::NonFinite { t, robot } => {
                write!(f, "non-finite state of robot {robot} at t = {t} s")
            }
        }
    }
}

/// The numbers a run produces (the measured part of `summary.json`). Every measure is taken over
/// the steps simulated (`steps`): the whole duration, or up to where the run ended
/// ([`Termination`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Smallest centre-to-centre distance over all pairs and all steps.
    pub min_pair_distance: Extremum,
    /// Smallest centre-to-surface distance from a robot to an obstacle over all steps.
    pub min_obstacle_clearance: Extremum,
    /// First time the swarm centre is within the target radius, if ever.
    pub success_time: Option<f64>,
    /// Start of the first window of [`STALL_WINDOW`] s in which the mean speed stays below
    /// [`STALL_SPEED`] while the centre is outside the target, if any.
    pub stall_time: Option<f64>,
    /// Centre-to-target distance at the end.
    pub final_center_distance: f64,
    /// Number of robot-steps whose QP was relaxed.
    pub qp_relaxed_count: u64,
    /// Largest relaxation t* over the run.
    pub max_relaxation: f64,
    /// Robot-steps whose input was at the input limit (`[faults.input_limit]`; 0 without).
    #[serde(default)]
    pub input_limited_count: u64,
    /// Robot-steps whose QP was relaxed because of the input limit (its rows alone were
    /// feasible).
    #[serde(default)]
    pub limit_relaxed_count: u64,
    /// Control steps simulated.
    pub steps: usize,
    /// How the run ended.
    pub termination: Termination,
}

/// Accumulates [`RunMetrics`] step by step.
#[derive(Debug, Clone)]
pub(crate) struct MetricsAccumulator {
    target_radius: f64,
    stall_window_steps: usize,
    slow_since: Option<(usize, f64)>,
    /// The metrics so far.
    pub metrics: RunMetrics,
}

impl MetricsAccumulator {
    /// A fresh accumulator for a run with control period `tc`.
    pub fn new(target_radius: f64, tc: f64) -> Self {
        let inf = Extremum {
            value: f64::INFINITY,
            t: 0.0,
        };
        MetricsAccumulator {
            target_radius,
            stall_window_steps: (STALL_WINDOW / tc).round() as usize,
            slow_since: None,
            metrics: RunMetrics {
                min_pair_distance: inf,
                min_obstacle_clearance: inf,
                success_time: None,
                stall_time: None,
                final_center_distance: f64::NAN,
                qp_relaxed_count: 0,
                max_relaxation: 0.0,
                input_limited_count: 0,
                limit_relaxed_count: 0,
                steps: 0,
                termination: Termination::Completed,
            },
        }
    }

    /// Fold in the measures of step `step`.
    pub fn observe(&mut self, step: usize, row: &SeriesRow) {
        let m = &mut self.metrics;
        if row.min_pair_distance < m.min_pair_distance.value {
            m.min_pair_distance = Extremum {
                value: row.min_pair_distance,
                t: row.t,
            };
        }
        if row.min_obstacle_clearance < m.min_obstacle_clearance.value {
            m.min_obstacle_clearance = Extremum {
                value: row.min_obstacle_clearance,
                t: row.t,
            };
        }
        let inside = row.center_distance <= self.target_radius;
        if inside && m.success_time.is_none() {
            m.success_time = Some(row.t);
        }
        if row.mean_speed < STALL_SPEED && !inside {
            let (since_step, since_t) = *self.slow_since.get_or_insert((step, row.t));
            if m.stall_time.is_none() && step - since_step >= self.stall_window_steps {
                m.stall_time = Some(since_t);
            }
        } else {
            self.slow_since = None;
        }
        m.final_center_distance = row.center_distance;
    }

    /// Count one QP outcome (the tests' reference for [`MetricsAccumulator::observe_decisions`]).
    #[cfg(test)]
    pub(crate) fn observe_qp(&mut self, relaxed: bool, relaxation: f64) {
        if relaxed {
            self.metrics.qp_relaxed_count += 1;
            self.metrics.max_relaxation = self.metrics.max_relaxation.max(relaxation);
        }
    }
}

impl MetricsAccumulator {
    /// Count what the input limit did to one robot's decision (the tests' reference for
    /// [`MetricsAccumulator::observe_decisions`]).
    #[cfg(test)]
    pub(crate) fn observe_limit(&mut self, at_limit: bool, limit_relaxed: bool) {
        self.metrics.input_limited_count += u64::from(at_limit);
        self.metrics.limit_relaxed_count += u64::from(limit_relaxed);
    }

    /// Fold in one step's [`DecisionTally`]: the same counts and maximum as
    /// [`MetricsAccumulator::observe_qp`] and [`MetricsAccumulator::observe_limit`] on every
    /// decision of the step, in any order.
    pub(crate) fn observe_decisions(&mut self, tally: &DecisionTally) {
        let m = &mut self.metrics;
        m.qp_relaxed_count += tally.relaxed;
        if tally.relaxed > 0 {
            m.max_relaxation = m.max_relaxation.max(tally.max_relaxation);
        }
        m.input_limited_count += tally.at_limit;
        m.limit_relaxed_count += tally.limit_relaxed;
    }
}

/// What a set of decisions did with the QP and the input limit: counts, and the largest
/// relaxation of a relaxed QP.
///
/// Counts are integer sums and the maximum is `f64::max`, which ignores NaN; both come out the
/// same whatever the grouping or order of the decisions, so the decide stage tallies each
/// thread's robots on its own and the tallies are merged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DecisionTally {
    /// Decisions whose QP was relaxed (infeasible).
    pub relaxed: u64,
    /// The largest relaxation among them (−∞ when there is none).
    pub max_relaxation: f64,
    /// Decisions whose input the limit `u_max` clipped.
    pub at_limit: u64,
    /// Decisions where the limit had to give way.
    pub limit_relaxed: u64,
}

impl Default for DecisionTally {
    fn default() -> Self {
        DecisionTally {
            relaxed: 0,
            max_relaxation: f64::NEG_INFINITY,
            at_limit: 0,
            limit_relaxed: 0,
        }
    }
}

impl DecisionTally {
    /// Count one decision.
    #[inline]
    pub fn note(&mut self, relaxed: bool, relaxation: f64, at_limit: bool, limit_relaxed: bool) {
        if relaxed {
            self.relaxed += 1;
            self.max_relaxation = self.max_relaxation.max(relaxation);
        }
        self.at_limit += u64::from(at_limit);
        self.limit_relaxed += u64::from(limit_relaxed);
    }

    /// Both tallies together.
    pub fn merge(&mut self, other: &DecisionTally) {
        self.relaxed += other.relaxed;
        self.max_relaxation = self.max_relaxation.max(other.max_relaxation);
        self.at_limit += other.at_limit;
        self.limit_relaxed += other.limit_relaxed;
    }
}

/// The swarm centre: the mean position.
pub fn center(positions: &[Vec2]) -> Vec2 {
    let mut c = Vec2::ZERO;
    for x in positions {
        c += *x;
    }
    c / positions.len() as f64
}

/// Smallest pairwise distance (brute force; `inf` for fewer than two robots).
pub fn min_pair_distance(positions: &[Vec2]) -> f64 {
    let mut best = f64::INFINITY;
    for (i, a) in positions.iter().enumerate() {
        for b in &positions[i + 1..] {
            best = best.min((*a - *b).norm_sq());
        }
    }
    best.sqrt()
}

/// Smallest pairwise distance, exact, in about O(N): brute force for small swarms, otherwise a
/// grid whose cell doubles until some pair lies within one cell side (then the closest pair is
/// among the candidate pairs).
pub(crate) fn min_pair_distance_grid(positions: &[Vec2]) -> f64 {
    let n = positions.len();
    if n < 64 {
        return min_pair_distance(positions);
    }
    let (mut lo, mut hi) = (positions[0], positions[0]);
    for p in positions {
        lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    let area = ((hi.x - lo.x) * (hi.y - lo.y)).max(1e-12);
    let mut r = (area / n as f64).sqrt().max(1e-9);
    let mut grid = crate::neighbors::NeighborGrid::new();
    loop {
        grid.rebuild(positions, r);
        let mut best = f64::INFINITY;
        for (i, x) in positions.iter().enumerate() {
            grid.for_each_candidate(*x, |j| {
                if j > i {
                    best = best.min((positions[j] - *x).norm_sq());
                }
            });
        }
        if best <= r * r {
            return best.sqrt();
        }
        r *= 2.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, speed: f64, dist: f64) -> SeriesRow {
        SeriesRow {
            t,
            min_pair_distance: 1.0,
            min_obstacle_clearance: 1.0,
            center_distance: dist,
            mean_speed: speed,
            followers_ahead: 0,
        }
    }

    #[test]
    fn stall_needs_a_full_window_outside_the_target() {
        let tc = 0.02;
        let mut acc = MetricsAccumulator::new(2.0, tc);
        // Slow for 4.98 s, then moving, then slow from t = 10 s for 5 s.
        for k in 0..2000 {
            let t = k as f64 * tc;
            let slow = !(4.98..10.0).contains(&t);
            acc.observe(k, &row(t, if slow { 0.001 } else { 0.1 }, 5.0));
        }
        assert_eq!(acc.metrics.stall_time, Some(10.0));
        assert_eq!(acc.metrics.success_time, None);
        // Slow inside the target is not a stall.
        let mut acc = MetricsAccumulator::new(2.0, tc);
        for k in 0..1000 {
            acc.observe(k, &row(k as f64 * tc, 0.0, 1.0));
        }
        assert_eq!(
            (acc.metrics.stall_time, acc.metrics.success_time),
            (None, Some(0.0))
        );
    }

    /// Tallies of the decisions in groups, merged in any order, fold in exactly what counting
    /// every decision in order does (NaN relaxations included, and a step with no relaxed QP).
    #[test]
    fn merged_decision_tallies_are_the_per_decision_counts() {
        let mut st = 11u64;
        let mut next = || {
            st = st
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            st >> 33
        };
        for trial in 0..200 {
            let n = (next() % 300) as usize;
            let rate = next() % 4; // 0: no relaxed QP at all
            let ds: Vec<(bool, f64, bool, bool)> = (0..n)
                .map(|_| {
                    let relaxed = rate > 0 && next() % (4 * rate) == 0;
                    let relaxation = match next() % 10 {
                        0 => f64::NAN,
                        1 => 0.0,
                        k => k as f64 * 1e-3 + next() as f64 * 1e-12,
                    };
                    (relaxed, relaxation, next() % 3 == 0, next() % 7 == 0)
                })
                .collect();
            let start = (next() % 3) as f64 * 0.004;
            let mut serial = MetricsAccumulator::new(1.0, 0.02);
            serial.metrics.max_relaxation = start;
            let mut grouped = serial.clone();
            for &(r, t, a, l) in &ds {
                serial.observe_qp(r, t);
                serial.observe_limit(a, l);
            }
            // Groups of random sizes, tallied on their own, merged last group first.
            let mut tallies = Vec::new();
            let mut rest = &ds[..];
            while !rest.is_empty() {
                let take = (1 + next() as usize % 64).min(rest.len());
                let mut t = DecisionTally::default();
                for &(r, x, a, l) in &rest[..take] {
                    t.note(r, x, a, l);
                }
                tallies.push(t);
                rest = &rest[take..];
            }
            let mut total = DecisionTally::default();
            for t in tallies.iter().rev() {
                total.merge(t);
            }
            grouped.observe_decisions(&total);
            let (a, b) = (&serial.metrics, &grouped.metrics);
            assert_eq!(
                (
                    a.qp_relaxed_count,
                    a.input_limited_count,
                    a.limit_relaxed_count
                ),
                (
                    b.qp_relaxed_count,
                    b.input_limited_count,
                    b.limit_relaxed_count
                ),
                "trial {trial}"
            );
            assert_eq!(
                a.max_relaxation.to_bits(),
                b.max_relaxation.to_bits(),
                "trial {trial}"
            );
        }
    }

    #[test]
    fn pair_distance_and_center() {
        let xs = [
            Vec2::new(0.0, 0.0),
            Vec2::new(3.0, 4.0),
            Vec2::new(0.0, 1.0),
        ];
        assert_eq!(min_pair_distance(&xs), 1.0);
        assert_eq!(center(&xs), Vec2::new(1.0, 5.0 / 3.0));
        assert_eq!(min_pair_distance(&xs[..1]), f64::INFINITY);
    }

    #[test]
    fn grid_min_pair_matches_brute_force() {
        let mut st = 3u64;
        let mut next = || {
            st = st
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (st >> 11) as f64 / (1u64 << 53) as f64
        };
        for (n, side) in [(100usize, 10.0), (500, 1000.0), (300, 1.0)] {
            let xs: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(next() * side, next() * side * 3.0))
                .collect();
            assert_eq!(min_pair_distance_grid(&xs), min_pair_distance(&xs), "n={n}");
        }
    }
}
