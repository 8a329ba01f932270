//! What a tune optimizes: a score per run, averaged over an evaluation's layouts, with its 95 %
//! interval.
//!
//! | kind | per run | evaluation | better |
//! |---|---|---|---|
//! | `success` | 1 if the run succeeded, else 0 | success rate, Wilson interval | higher |
//! | `time` | time to target; a failure counts as the duration | mean, normal interval | lower |
//! | `weighted` | `w_success·[success] − w_time·t/T + w_distance·min(d_min, r_v)/r_s` | mean, normal interval | higher |
//!
//! (`t` the time to target as for `time`, `T` the duration, `d_min` the run's minimum pair
//! distance.) A run that could not start counts as the worst run: no success, time `T`,
//! distance 0. A run that violates safety — its closest pair below r_s − 1e-6 m or its closest
//! obstacle approach below r_so − 1e-6 m ([`SAFETY_TOLERANCE`]) — counts as a failed run in
//! every objective (no success, time `T`), and each evaluation reports how many runs did.
//! What "succeeded" means is the [`Criterion`]: today the swarm centre reaching the target
//! (`success_time` set); further criteria are one more variant.

use phaseswarm_runs::stats::Proportion;

/// How far below r_s or r_so a run may come and still count as safe (m): the CBF is imposed at
/// the sampling instants only, so robots sliding past each other can dip inside by far less.
pub const SAFETY_TOLERANCE: f64 = 1e-6;
use phaseswarm_runs::sweep::records::{Metrics, RunRecord};

/// When a run counts as a success.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Criterion {
    /// The swarm centre entered the target radius at some time (`success_time` is set).
    Reached,
}

impl Criterion {
    /// Every criterion.
    pub const ALL: [Criterion; 1] = [Criterion::Reached];

    /// The name in tune files.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Reached => "reached",
        }
    }

    /// The time of success, when the run succeeded.
    pub fn success_time(self, m: &Metrics) -> Option<f64> {
        match self {
            Criterion::Reached => m.success_time,
        }
    }
}

/// Whether a run with this closest pair distance and closest obstacle approach violates safety
/// distances `r_s` and `r_so` (by more than [`SAFETY_TOLERANCE`]).
pub fn violates(min_pair_distance: f64, min_obstacle_clearance: f64, r_s: f64, r_so: f64) -> bool {
    min_pair_distance < r_s - SAFETY_TOLERANCE || min_obstacle_clearance < r_so - SAFETY_TOLERANCE
}

/// The kind of objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObjectiveKind {
    /// Success rate (maximized).
    Success,
    /// Mean time to target, failures counted as the duration (minimized).
    Time,
    /// A weighted score (maximized).
    Weighted {
        /// Weight of success.
        w_success: f64,
        /// Weight of the time to target as a fraction of the duration (subtracted).
        w_time: f64,
        /// Weight of the minimum pair distance in units of r_s (capped at r_v).
        w_distance: f64,
    },
}

impl ObjectiveKind {
    /// The name in tune files.
    pub fn name(self) -> &'static str {
        match self {
            ObjectiveKind::Success => "success",
            ObjectiveKind::Time => "time",
            ObjectiveKind::Weighted { .. } => "weighted",
        }
    }
}

/// A tune's objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Objective {
    /// What is averaged.
    pub kind: ObjectiveKind,
    /// When a run succeeded.
    pub criterion: Criterion,
}

/// The scale of an evaluation's runs: what a failure costs and what distances are measured in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunScale {
    /// Simulated duration (s).
    pub duration: f64,
    /// Safety distance r_s (m).
    pub r_s: f64,
    /// Safety distance to obstacles r_so (m).
    pub r_so: f64,
    /// Visible range r_v (m).
    pub r_v: f64,
}

/// What the objective needs of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOutcome {
    /// Whether the run started (a run that could not start counts as the worst run).
    pub started: bool,
    /// When it succeeded, under the objective's [`Criterion`].
    pub success_time: Option<f64>,
    /// Its minimum pair distance (m; infinite with one robot).
    pub min_pair_distance: f64,
    /// Whether it came below r_s or r_so by more than [`SAFETY_TOLERANCE`] (a failed run).
    pub violated: bool,
}

impl RunOutcome {
    /// Whether the run counts as a success: it succeeded under the criterion and kept safety.
    pub fn succeeded(&self) -> bool {
        self.success_time.is_some() && !self.violated
    }
}

/// An evaluation's objective value with its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Value {
    /// The value.
    pub value: f64,
    /// Lower end of the interval.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Runs.
    pub n: usize,
    /// Runs that succeeded.
    pub successes: usize,
    /// Runs that could not start.
    pub errors: usize,
    /// Runs that violated safety (below r_s or r_so by more than [`SAFETY_TOLERANCE`]),
    /// counted as failed runs.
    pub violations: usize,
}

impl Value {
    /// The success rate with its Wilson interval (whatever the objective).
    pub fn success(&self) -> Proportion {
        Proportion::wilson(self.successes, self.n)
    }
}

impl Objective {
    /// Whether larger values are better.
    pub fn maximize(&self) -> bool {
        !matches!(self.kind, ObjectiveKind::Time)
    }

    /// A description for tables and plots, with the unit.
    pub fn describe(&self) -> String {
        match self.kind {
            ObjectiveKind::Success => "success rate".into(),
            ObjectiveKind::Time => {
                "mean time to target, failures counted as the duration (s)".into()
            }
            ObjectiveKind::Weighted {
                w_success,
                w_time,
                w_distance,
            } => format!(
                "score {w_success}·success − {w_time}·time/duration + {w_distance}·min(d_min, r_v)/r_s"
            ),
        }
    }

    /// What the objective reads from a run with safety distances `r_s` and `r_so` (those of
    /// the run's own configuration).
    pub fn outcome(&self, rec: &RunRecord, r_s: f64, r_so: f64) -> RunOutcome {
        match &rec.metrics {
            None => RunOutcome {
                started: false,
                success_time: None,
                min_pair_distance: 0.0,
                violated: false,
            },
            Some(m) => RunOutcome {
                started: true,
                success_time: self.criterion.success_time(m),
                min_pair_distance: m.min_pair_distance,
                violated: violates(m.min_pair_distance, m.min_obstacle_clearance, r_s, r_so),
            },
        }
    }

    /// The score of one run (see the module docs).
    pub fn run_score(&self, o: &RunOutcome, scale: RunScale) -> f64 {
        let ok = o.succeeded();
        let t = o.success_time.filter(|_| ok).unwrap_or(scale.duration);
        let success = f64::from(u8::from(ok));
        match self.kind {
            ObjectiveKind::Success => success,
            ObjectiveKind::Time => t,
            ObjectiveKind::Weighted {
                w_success,
                w_time,
                w_distance,
            } => {
                let d = if o.started {
                    o.min_pair_distance.min(scale.r_v)
                } else {
                    0.0
                };
                w_success * success - w_time * t / scale.duration + w_distance * d / scale.r_s
            }
        }
    }

    /// The value over an evaluation's runs.
    pub fn evaluate(&self, runs: &[RunOutcome], scale: RunScale) -> Value {
        let scores: Vec<f64> = runs.iter().map(|o| self.run_score(o, scale)).collect();
        let successes = runs.iter().filter(|o| o.succeeded()).count();
        let errors = runs.iter().filter(|o| !o.started).count();
        let violations = runs.iter().filter(|o| o.violated).count();
        let n = runs.len();
        let (value, lo, hi) = match self.kind {
            ObjectiveKind::Success => {
                let p = Proportion::wilson(successes, n);
                (p.rate(), p.lo, p.hi)
            }
            _ => mean_interval(&scores),
        };
        Value {
            value,
            lo,
            hi,
            n,
            successes,
            errors,
            violations,
        }
    }

    /// What the optimizer minimizes: the value, negated when larger is better, and divided
    /// by the duration for `time` (so every loss is of order 1, like the bound penalty).
    pub fn loss(&self, v: &Value, scale: RunScale) -> f64 {
        match self.kind {
            ObjectiveKind::Time => v.value / scale.duration,
            _ => -v.value,
        }
    }

    /// Whether `a` is better than `b`.
    pub fn better(&self, a: f64, b: f64) -> bool {
        if self.maximize() { a > b } else { a < b }
    }
}

/// Mean with a 95 % normal interval (1.96 standard errors; a single run has a zero-width one).
fn mean_interval(x: &[f64]) -> (f64, f64, f64) {
    let n = x.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (mean, mean, mean);
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let half = 1.96 * (var / n as f64).sqrt();
    (mean, mean - half, mean + half)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCALE: RunScale = RunScale {
        duration: 100.0,
        r_s: 0.8,
        r_so: 0.4,
        r_v: 1.5,
    };

    fn run(success_time: Option<f64>, d: f64) -> RunOutcome {
        RunOutcome {
            started: true,
            success_time,
            min_pair_distance: d,
            violated: false,
        }
    }

    #[test]
    fn objectives_match_their_definitions() {
        let runs = [
            run(Some(20.0), 0.8),
            run(Some(40.0), f64::INFINITY),
            RunOutcome {
                started: false,
                success_time: None,
                min_pair_distance: 0.0,
                violated: false,
            },
        ];
        let o = |kind| Objective {
            kind,
            criterion: Criterion::Reached,
        };
        let s = o(ObjectiveKind::Success).evaluate(&runs, SCALE);
        assert_eq!((s.value, s.successes, s.errors, s.n), (2.0 / 3.0, 2, 1, 3));
        let p = Proportion::wilson(2, 3);
        assert_eq!((s.lo, s.hi), (p.lo, p.hi));
        let t = o(ObjectiveKind::Time).evaluate(&runs, SCALE);
        assert!((t.value - 160.0 / 3.0).abs() < 1e-12);
        // Sample sd of (20, 40, 100) is 41.633; half width 1.96·sd/√3.
        let half = 1.96 * (5200.0f64 / 3.0).sqrt() / 3f64.sqrt();
        assert!((t.hi - t.value - half).abs() < 1e-9, "{t:?}");
        let w = o(ObjectiveKind::Weighted {
            w_success: 1.0,
            w_time: 0.5,
            w_distance: 2.0,
        });
        // Run 1: 1 − 0.1 + 2; run 2: 1 − 0.2 + 2·1.5/0.8; run 3 (could not start): −0.5.
        let want = (2.9 + (0.8 + 3.75) - 0.5) / 3.0;
        assert!((w.evaluate(&runs, SCALE).value - want).abs() < 1e-12);
        assert!(o(ObjectiveKind::Time).better(1.0, 2.0));
        assert!(o(ObjectiveKind::Success).better(2.0, 1.0));
        assert_eq!(o(ObjectiveKind::Time).loss(&t, SCALE), t.value / 100.0);
        assert_eq!(o(ObjectiveKind::Success).loss(&s, SCALE), -s.value);
    }

    /// A run below r_s or r_so (by more than the tolerance) is a failed run in every objective,
    /// however fast it reached the target; the evaluation counts it.
    #[test]
    fn a_violating_run_fails_in_every_objective() {
        let run_at = |d: f64, clearance: f64| RunOutcome {
            started: true,
            success_time: Some(20.0),
            min_pair_distance: d,
            violated: violates(d, clearance, 0.8, 0.4),
        };
        let o = |kind| Objective {
            kind,
            criterion: Criterion::Reached,
        };
        let sc = o(ObjectiveKind::Success);
        let safe = run_at(0.8 - 0.5e-6, 0.4 - 0.5e-6);
        let pair = run_at(0.8 - 2e-6, 0.5);
        let wall = run_at(0.9, 0.4 - 4.9e-6);
        assert!(!safe.violated && safe.succeeded());
        assert!(pair.violated && !pair.succeeded());
        assert!(wall.violated && !wall.succeeded());
        let runs = [safe, pair, wall];
        let s = sc.evaluate(&runs, SCALE);
        assert_eq!((s.successes, s.violations, s.n), (1, 2, 3));
        assert_eq!(s.value, 1.0 / 3.0);
        let t = o(ObjectiveKind::Time).evaluate(&runs, SCALE);
        assert_eq!(t.value, (20.0 + 100.0 + 100.0) / 3.0);
        let w = o(ObjectiveKind::Weighted {
            w_success: 1.0,
            w_time: 1.0,
            w_distance: 0.0,
        })
        .evaluate(&runs, SCALE);
        assert_eq!(w.value, ((1.0 - 0.2) - 1.0 - 1.0) / 3.0);
        assert_eq!(w.violations, 2);
    }
}
