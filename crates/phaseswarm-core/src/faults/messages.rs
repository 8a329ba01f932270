//! Phase messages (`[faults.messages]`): the phases `ⁱφ_j` a robot uses in Eq. (8), (9) and
//! (16) arrive as messages that can be lost and are late.
//!
//! # The model
//! Every control step `s`, every robot `j` broadcasts its phase `φ_j(s)`. The message `j → i`
//! sent at step `s` is **lost** with probability `loss`, decided by a counter-based hash of
//! (seed, s, i, j) ([`is_lost`]), so it does not depend on thread count or evaluation order; a
//! message that is not lost is **delivered** `delay` control periods later, at step `s + delay`.
//! At step `k`, robot `i` uses, for each neighbour `j` it senses within r_v, the **newest**
//! message from `j` delivered by then: the one sent at
//! `σ = max{ s ≤ k − delay : the message sent at s is not lost }`; its **age** is `k − σ` periods
//! (at least `delay`). When no message was delivered within the last `timeout` periods
//! (`k − σ > timeout`, or `j` was never heard from, as in the first `delay` steps), `j`'s phase is
//! **unknown** ([`crate::observation::PHASE_UNKNOWN`]).
//!
//! The receiver keeps no state per pair: "the newest delivered message" is a function of the
//! hash sequence, so it is found by walking back from `k − delay` over at most
//! `timeout − delay + 1` sending steps (on average `1/(1 − loss)` of them). What it needs is each
//! robot's phase history over the last `timeout + 1` steps ([`PhaseHistory`], `delay + 1` steps
//! when nothing is lost): memory O(N · (timeout + 1)), no per-pair state.
//!
//! Range: a message reaches every robot (the radio reaches at least r_v, the robots move little
//! within `timeout` periods); only neighbours `i` senses within r_v *now* are looked up, so a
//! neighbour that left r_v and came back is known again from its newest delivered message.
//!
//! Eq. (16) under `cbf-cos`: the message carries the leader's phase `φ_l(σ)`; the shift
//! `c|θ_li|` is geometry, perceived now, and added on reception.
//!
//! What the controller does with an unknown phase: the neighbour is left out of the phase
//! coupling sum of Eq. (8) (the mean is over the neighbours whose phase is known; none known:
//! `φ̇_i = Ω_i`) and out of the phase force of Eq. (9) (and of its queued form in the robust
//! methods). It stays in the spacing force (Eq. 4) and in the CBF rows: avoidance never depends
//! on messages.
//!
//! **Prediction** (`predict = true`, off by default; not in the paper): the receiver advances a
//! received phase by its sender's natural frequency over the message's age,
//! `ⁱφ_j = φ_j(σ) + Ω_j · Tc · (k − σ)` (Eq. 10's `Ω_j`, known from `j`'s role), instead of using
//! it as it came. Without it a late phase lags by about `Ω · Tc · age` (0.008 rad per period
//! with Table 1) for *every* neighbour alike, and Eq. (9) normalizes `F`: once that common lag
//! exceeds the phase differences across the swarm (a few thousandths of a radian under `cbf`),
//! the phase force points away from the neighbours instead of up the gradient.
//!
//! A robot that has failed ([`super::failures`]) sends nothing from its failure step on.
//!
//! Off (`loss = 0`, `delay = 0`): the phases are observed directly, as before: no history, no
//! hash is drawn, every output is bit-identical.
//!
//! As a [`FaultModel`]: `begin_step` records the phases, `observe` rewrites each neighbour's
//! phase from its newest delivered message, `report` fills the message columns.

use super::failures::NEVER;
use super::model::{FaultModel, ReportEnd, RunSetup, Seen, StepStart};
use super::report::ratio;
use super::value::{boolean, unknown_key, whole};
use super::{FaultKey, FaultKind, FaultReport, FaultValue};
use crate::config::Role;
use crate::hash::unit_draw;
use crate::observation::PHASE_UNKNOWN;
use crate::oscillator;
use serde::{Deserialize, Serialize};

/// Default `timeout` (control periods): 1 s at Tc = 0.02 s.
pub(crate) const DEFAULT_TIMEOUT: usize = 50;

/// The `[faults.messages]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MessageFaults {
    /// Probability that a message `j → i` is lost, per ordered pair and step, in [0, 1].
    pub loss: f64,
    /// Control periods between sending and receiving.
    pub delay: usize,
    /// A received phase older than this many periods counts as unknown.
    pub timeout: usize,
    /// Advance a received phase by the sender's natural frequency over its age (module docs):
    /// `Some(true)`/`Some(false)` as set; `None` (the default): the method's default — on for
    /// the robust methods, off for the paper's ([`MessageFaults::predicts`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predict: Option<bool>,
}

impl Default for MessageFaults {
    fn default() -> Self {
        MessageFaults {
            loss: 0.0,
            delay: 0,
            timeout: DEFAULT_TIMEOUT,
            predict: None,
        }
    }
}

/// The largest `delay` or `timeout` accepted (control periods).
pub(crate) const MAX_PERIODS: usize = 100_000;

impl MessageFaults {
    /// Whether messages differ from direct observation (`loss > 0` or `delay > 0`).
    pub fn is_active(&self) -> bool {
        self.loss > 0.0 || self.delay > 0
    }

    /// Check the values; the error names the key (`loss`, `delay`, `timeout`) and the reason.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.loss.is_finite() && (0.0..=1.0).contains(&self.loss)) {
            return Err(("loss", format!("must be in [0, 1], got {}", self.loss)));
        }
        for (key, v) in [("delay", self.delay), ("timeout", self.timeout)] {
            if v > MAX_PERIODS {
                return Err((
                    key,
                    format!("must be at most {MAX_PERIODS} periods, got {v}"),
                ));
            }
        }
        Ok(())
    }

    /// Whether received phases are advanced by their sender's natural frequency under `method`:
    /// as set, or by default for the robust methods (`cbf-rhr`, `cbf-yield`, `cbf-robust`) and not
    /// for the paper's, whose Eq. (8)–(9) use a phase as it is received.
    pub fn predicts(&self, method: crate::methods::Method) -> bool {
        self.predict
            .unwrap_or(!method.is_paper_method() && method.uses_cbf())
    }

    /// Steps of phase history the receivers need: `timeout + 1` when messages can be lost (the
    /// newest delivered message may be that old), `delay + 1` otherwise.
    pub(crate) fn history_len(&self) -> usize {
        if self.loss > 0.0 {
            self.timeout.max(self.delay) + 1
        } else {
            self.delay + 1
        }
    }

    /// The step the newest message from `sender` that `receiver` has at step `now` was sent
    /// at, or `None` when `sender`'s phase is unknown (nothing delivered within `timeout`).
    /// `sends_before`: the sender sends only at steps `< sends_before` (its failure step).
    pub(crate) fn newest_delivered(
        &self,
        seed: u64,
        now: usize,
        receiver: usize,
        sender: usize,
        sends_before: usize,
    ) -> Option<usize> {
        let newest = now.checked_sub(self.delay)?;
        let oldest = now.saturating_sub(self.timeout);
        let mut s = newest.min(sends_before.checked_sub(1)?);
        loop {
            if s < oldest {
                return None;
            }
            if !is_lost(seed, s, receiver, sender, self.loss) {
                return Some(s);
            }
            s = s.checked_sub(1)?;
        }
    }
}

/// Whether the message `sender → receiver` sent at step `sent` is lost: a uniform draw from a
/// counter-based hash of (seed, step, receiver, sender) below `loss`. No draw for `loss` 0 or 1.
pub fn is_lost(seed: u64, sent: usize, receiver: usize, sender: usize, loss: f64) -> bool {
    if loss <= 0.0 {
        return false;
    }
    if loss >= 1.0 {
        return true;
    }
    unit_draw(
        seed,
        CHANNEL_LOSS,
        sent as u64,
        receiver as u64,
        sender as u64,
    ) < loss
}

/// Hash channel of message loss.
const CHANNEL_LOSS: u64 = 0x6d65_7373_6167_6573; // "messages"

impl FaultModel for MessageFaults {
    const TABLE: &'static str = "messages";
    const KEYS: &'static [FaultKey] = &[
        FaultKey {
            key: "messages.loss",
            kind: FaultKind::Probability,
            unit: "-",
            meaning: "probability that a phase message j→i is lost, per ordered pair and step",
        },
        FaultKey {
            key: "messages.delay",
            kind: FaultKind::Whole,
            unit: "periods",
            meaning: "control periods between sending and receiving a phase message",
        },
        FaultKey {
            key: "messages.timeout",
            kind: FaultKind::Whole,
            unit: "periods",
            meaning: "a received phase older than this is unknown (default 50)",
        },
        FaultKey {
            key: "messages.predict",
            kind: FaultKind::Bool,
            unit: "-",
            meaning: "advance a received phase by the sender's natural frequency over its age",
        },
    ];
    const COLUMNS: &'static [&'static str] = &[
        "messages_due",
        "messages_lost",
        "message_loss_fraction",
        "phase_age_max",
    ];
    /// Every robot's recent phases.
    type State = PhaseHistory;

    fn is_on(&self) -> bool {
        self.is_active()
    }

    fn set(&mut self, key: &str, value: &FaultValue) -> Result<(), String> {
        match key {
            "loss" => match value {
                FaultValue::Number(x) if (0.0..=1.0).contains(x) => self.loss = *x,
                FaultValue::Number(x) => return Err(format!("must be in [0, 1], got {x}")),
                v => return Err(format!("expected a probability, got {}", v.describe())),
            },
            "delay" => self.delay = whole(value, MAX_PERIODS)?,
            "timeout" => self.timeout = whole(value, MAX_PERIODS)?,
            "predict" => self.predict = Some(boolean(value)?),
            _ => return Err(unknown_key(key, Self::KEYS)),
        }
        Ok(())
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        MessageFaults::check(self)
    }

    fn start(&self, run: &RunSetup<'_>) -> Option<PhaseHistory> {
        self.is_active()
            .then(|| PhaseHistory::new(self.history_len(), run.robots))
    }

    fn begin_step(&self, history: &mut PhaseHistory, s: &mut StepStart<'_>) {
        history.push(s.step, s.phases);
    }

    /// Each neighbour that has not failed gets the phase of its newest delivered message
    /// (unknown when none is within `timeout`); counts the messages due and lost, and the ages.
    fn observe(&self, history: &PhaseHistory, seen: &mut Seen<'_>) {
        let at = seen.at;
        let (step, i) = (at.step, seen.robot);
        let tally = &mut *seen.tally;
        for (nb, &(_, j)) in seen
            .observation
            .neighbors
            .iter_mut()
            .zip(seen.neighbors.iter())
        {
            let j = j as usize;
            let sends_before = at.fail_step.get(j).copied().unwrap_or(NEVER);
            if step >= sends_before {
                continue; // failed: its phase is unknown (`super::failures`)
            }
            if let Some(sent) = step.checked_sub(self.delay).filter(|&s| s < sends_before) {
                tally.due += 1;
                tally.lost += u64::from(is_lost(at.seed, sent, i, j, self.loss));
            }
            let Some(sent) = self.newest_delivered(at.seed, step, i, j, sends_before) else {
                nb.phase = PHASE_UNKNOWN;
                continue;
            };
            let age = (step - sent) as u64;
            let mut phase = history.get(sent, j);
            if self.predicts(at.method) {
                let role = if j == at.leader {
                    Role::Leader
                } else {
                    Role::Follower
                };
                let omega = oscillator::natural_frequency(role, at.params);
                phase += omega * (at.params.control_period * age as f64);
            }
            nb.phase = match at.phase_shift {
                Some(c) if j == at.leader => oscillator::observed_leader_phase_with(
                    phase,
                    c,
                    at.leader_heading,
                    -nb.rel_position,
                    at.numerics,
                ),
                _ => phase,
            };
            tally.age_sum += age;
            tally.age_max = tally.age_max.max(age);
        }
    }

    fn report(&self, _history: &PhaseHistory, end: &ReportEnd<'_>, out: &mut FaultReport) {
        let t = end.tally;
        out.messages_due = t.due;
        out.messages_lost = t.lost;
        out.message_loss_fraction = ratio(t.lost, t.due);
        out.phase_age_max = t.age_max;
    }
}

/// Every robot's phase over the last `len` steps, a ring buffer (row `s mod len` holds the
/// phases at step `s`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhaseHistory {
    len: usize,
    robots: usize,
    data: Vec<f64>,
}

impl PhaseHistory {
    /// A history of `len ≥ 1` steps of `robots` phases.
    pub fn new(len: usize, robots: usize) -> Self {
        let len = len.max(1);
        PhaseHistory {
            len,
            robots,
            data: vec![0.0; len * robots],
        }
    }

    /// Record the phases of step `step`.
    pub fn push(&mut self, step: usize, phases: &[f64]) {
        let row = (step % self.len) * self.robots;
        self.data[row..row + self.robots].copy_from_slice(phases);
    }

    /// Robot `j`'s phase at step `step` (which must be among the last `len` pushed).
    #[inline]
    pub fn get(&self, step: usize, j: usize) -> f64 {
        self.data[(step % self.len) * self.robots + j]
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.data.capacity() * std::mem::size_of::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_draws_nothing_and_is_inactive() {
        let m = MessageFaults::default();
        assert!(!m.is_active());
        assert_eq!(m.history_len(), 1);
        assert!(!is_lost(1, 2, 3, 4, 0.0));
        assert!(is_lost(1, 2, 3, 4, 1.0));
        // No loss: the newest message is the one sent `delay` periods ago.
        let m = MessageFaults { delay: 3, ..m };
        assert_eq!(m.newest_delivered(7, 10, 0, 1, usize::MAX), Some(7));
        assert_eq!(m.newest_delivered(7, 2, 0, 1, usize::MAX), None);
        // A sender that stopped at step 5 was last heard at 4, unknown once 4 is too old.
        assert_eq!(m.newest_delivered(7, 10, 0, 1, 5), Some(4));
        assert_eq!(m.newest_delivered(7, 60, 0, 1, 5), None);
    }

    #[test]
    fn newest_delivered_walks_the_hash_sequence() {
        let m = MessageFaults {
            loss: 0.5,
            delay: 2,
            timeout: 8,
            predict: None,
        };
        let mut unknown = 0;
        for now in 0..400 {
            let got = m.newest_delivered(11, now, 3, 5, usize::MAX);
            // Independent: scan every sending step from the newest possible one.
            let mut want = None;
            for s in (0..=now).rev() {
                if s + m.delay <= now && now - s <= m.timeout && !is_lost(11, s, 3, 5, 0.5) {
                    want = Some(s);
                    break;
                }
            }
            assert_eq!(got, want, "now {now}");
            unknown += usize::from(got.is_none());
        }
        // About 0.5^7 of the steps have no message within the window.
        assert!(unknown < 30, "{unknown}");
        assert!(MessageFaults { loss: 1.5, ..m }.check().is_err());
    }

    #[test]
    fn history_ring() {
        let mut h = PhaseHistory::new(3, 2);
        for s in 0..5 {
            h.push(s, &[s as f64, -(s as f64)]);
        }
        assert_eq!(h.get(4, 0), 4.0);
        assert_eq!(h.get(2, 1), -2.0);
    }
}
