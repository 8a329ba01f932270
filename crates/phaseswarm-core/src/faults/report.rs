//! What the fault models did in a run: [`FaultReport`], from [`crate::sim::Simulation::fault_report`]
//! (the fault columns of `summary.json` and `runs.csv`; each model fills its own fields,
//! [`super::FaultModel::report`]), what they counted on the way ([`FaultTally`]), and the
//! failure cause a diagnosis names.

use crate::diagnosis::FailureMode;
use serde::{Deserialize, Serialize};

/// What the fault models did in a run (the fault columns of `summary.json` and `runs.csv`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FaultReport {
    /// Robots that failed during the run.
    pub robots_failed: usize,
    /// When the first robot failed (s), if one did.
    pub first_failure_time: Option<f64>,
    /// When the leader failed (s), if it did.
    pub leader_failed_time: Option<f64>,
    /// Phase messages due at a receiver (from a neighbour within r_v, sent `delay` periods
    /// before, by a robot still running), summed over receivers and steps.
    pub messages_due: u64,
    /// Of those, the lost ones.
    pub messages_lost: u64,
    /// `messages_lost / messages_due` (`None` when none was due).
    pub message_loss_fraction: Option<f64>,
    /// Largest age of a phase in use (periods; 0 when phases are observed directly).
    pub phase_age_max: u64,
    /// Mean age of the phases in use (periods; `None` when none was known).
    pub phase_age_mean: Option<f64>,
    /// Share of sensed neighbours whose phase was unknown (timed out, never heard from, or
    /// failed); `None` when no neighbour was sensed.
    pub phase_unknown_fraction: Option<f64>,
    /// When a follower took over from the failed leader (s; robust methods,
    /// [`crate::takeover`]); `None` when nobody did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub takeover_time: Option<f64>,
    /// The robot that took over from the failed leader.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub new_leader: Option<usize>,
    /// Running robots that the stopped ones physically cut off from the target at the end: no
    /// path leads their centre into the target circle keeping r_s from every stopped robot and
    /// r_so from every obstacle ([`crate::diagnosis::cut_off`], a certified count); `None` when
    /// no robot stopped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robots_cut_off: Option<usize>,
}

/// What the fault models counted in one decide stage (per thread, then summed over the run).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FaultTally {
    /// Phase messages due at a receiver.
    pub due: u64,
    /// Of those, the lost ones.
    pub lost: u64,
    /// Sensed neighbours whose phase was known.
    pub known: u64,
    /// Sensed neighbours whose phase was unknown.
    pub unknown: u64,
    /// Sum of the ages of the phases in use (periods).
    pub(crate) age_sum: u64,
    /// Largest age of a phase in use (periods).
    pub(crate) age_max: u64,
}

impl FaultTally {
    /// Add another tally in.
    pub fn add(&mut self, o: &FaultTally) {
        self.due += o.due;
        self.lost += o.lost;
        self.known += o.known;
        self.unknown += o.unknown;
        self.age_sum += o.age_sum;
        self.age_max = self.age_max.max(o.age_max);
    }
}

/// The record columns of the phases in use, whichever models made them unknown or late
/// (filled at the end of a run from the [`FaultTally`]).
pub const PHASE_COLUMNS: &[&str] = &["phase_age_mean", "phase_unknown_fraction"];

/// Fill the [`PHASE_COLUMNS`] of `out` from the run's tally.
pub(crate) fn phase_columns(t: &FaultTally, out: &mut FaultReport) {
    out.phase_age_mean = ratio(t.age_sum, t.known);
    out.phase_unknown_fraction = ratio(t.unknown, t.known + t.unknown);
}

/// `a / b`, `None` when `b` is 0.
pub(crate) fn ratio(a: u64, b: u64) -> Option<f64> {
    (b > 0).then(|| a as f64 / b as f64)
}

/// The fault behind a failed run, in words, when there is one: a failed leader
/// (`leader failed at 30.0 s`), failed robots (`3 robots failed, the first at 30.0 s`), or phases
/// mostly unknown (`phases unknown for 62 % of sensed neighbours`, when at least
/// [`UNKNOWN_CAUSE`] of them were). `None` for a run that reached the target.
pub fn failure_cause(mode: FailureMode, r: &FaultReport) -> Option<String> {
    if mode == FailureMode::Reached {
        return None;
    }
    if let Some(t) = r.leader_failed_time {
        if let (Some(tt), Some(j)) = (r.takeover_time, r.new_leader) {
            return Some(format!(
                "leader failed at {t:.1} s (robot {j} took over at {tt:.2} s)"
            ));
        }
        return Some(format!("leader failed at {t:.1} s"));
    }
    if let (n @ 1.., Some(t)) = (r.robots_failed, r.first_failure_time) {
        let s = if n == 1 { "robot" } else { "robots" };
        let failed = format!("{n} {s} failed, the first at {t:.1} s");
        return Some(match r.robots_cut_off {
            Some(k @ 1..) => {
                let s = if k == 1 { "robot" } else { "robots" };
                format!("{failed}; {k} running {s} cut off from the target by stopped ones")
            }
            _ => failed,
        });
    }
    if let Some(u) = r.phase_unknown_fraction.filter(|&u| u >= UNKNOWN_CAUSE) {
        return Some(format!(
            "phases unknown for {:.0} % of sensed neighbours",
            100.0 * u
        ));
    }
    None
}

/// Share of unknown neighbour phases from which [`failure_cause`] names them.
pub const UNKNOWN_CAUSE: f64 = 0.25;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn causes_in_order() {
        let mut r = FaultReport {
            phase_unknown_fraction: Some(0.5),
            ..FaultReport::default()
        };
        assert_eq!(failure_cause(FailureMode::Reached, &r), None);
        let m = FailureMode::StalledOther;
        assert_eq!(
            failure_cause(m, &r).as_deref(),
            Some("phases unknown for 50 % of sensed neighbours")
        );
        r.robots_failed = 3;
        r.first_failure_time = Some(30.0);
        assert_eq!(
            failure_cause(m, &r).as_deref(),
            Some("3 robots failed, the first at 30.0 s")
        );
        r.leader_failed_time = Some(30.0);
        assert_eq!(
            failure_cause(m, &r).as_deref(),
            Some("leader failed at 30.0 s")
        );
        assert_eq!(failure_cause(m, &FaultReport::default()), None);
    }
}
