//! Robot failures (`[faults.failures]`): chosen or random robots fail at a time, or at random
//! exponential times, and either stop or vanish.
//!
//! # Who fails, and when
//! The candidates are the listed `robots`, or `count` followers chosen at random (the `count`
//! followers with the smallest counter-based hash of (seed, robot): seeded, independent of
//! thread count), or — with `rate` and neither `count` nor `robots` — every follower; with
//! `leader = true` the leader is a candidate too. With `time`, every candidate fails at the
//! control step `round(time / Tc)`; with `rate` (per robot per second), candidate `j` fails at
//! `round(t_j / Tc)` with `t_j = −ln(1 − U_j)/rate` exponential, `U_j` a hash of (seed, j).
//! A failure after the end of the run does not happen.
//!
//! # What a failed robot does
//! From its failure step on, a failed robot's controller is off: its decision is `u = 0`,
//! `φ̇ = 0` (its phase freezes), QP tag `failed` (written as `qp = failed` in
//! `trajectories.csv`), and it sends no phase messages.
//!
//! * `stop`: the robot's motors are off and it **coasts to rest** under its own viscous damping
//!   η (Eq. 1 with u = 0: the speed decays as `e^{−ηt/m}`, time constant 0.05 s with Table 1),
//!   and stays there. No braking input is applied on purpose: with `u_j = 0` exactly, a healthy
//!   neighbour that takes the **whole** pair constraint (share 1 instead of Eq. 13's ½:
//!   `(Tc/m) n·u_i ≤ L_f h + γ h`) satisfies the pair condition
//!   `L_f h + L_g h (u_j − u_i) + γ h ≥ 0` exactly, while the stopped robot still moves — any
//!   braking input `u_j ≠ 0` would break that guarantee. Other robots know a robot failed from
//!   its beacon: the failure is flagged in their observation like its role is (not subject to
//!   message loss); they avoid it with the full share, leave it out of the phase coupling and
//!   the phase force (its phase is unknown) and keep it in the spacing force. A stopped robot
//!   still counts in the minimum pair distance (it is a physical obstacle).
//! * `vanish`: the robot is removed: from every other robot's observation (sensing, forces,
//!   CBF rows, messages), from the swarm measures (centre, speed, pair distances, clearance,
//!   components) from its failure step on. Its rows in `trajectories.csv` keep the position
//!   where it vanished, velocity 0, input 0 and `qp = failed`.
//!
//! # Success with failed robots
//! The swarm centre of the success rule (and of the diagnosis) is the mean position of the
//! robots still **running** (neither stopped nor vanished); `summary.json` says so in
//! `success_rule` (`all-robots` without failures, `running-robots` with them). A run in which
//! every robot failed has no centre and does not succeed.
//!
//! As a [`FaultModel`]: `begin_step` puts a robot that vanishes at rest, `observe` removes
//! vanished neighbours and flags failed ones, `decision` switches a failed robot's controller
//! off, `presence` keeps failed robots out of the swarm measures, `report` fills the failure
//! columns. (The takeover of a failed leader, [`crate::takeover`], runs in the simulation.)

use super::model::{DecisionOverride, FaultModel, Presence, ReportEnd, RunSetup, Seen, StepStart};
use super::value::{boolean, choice, non_negative, unknown_key, whole};
use super::{FaultKey, FaultKind, FaultReport, FaultValue};
use crate::config::named_choices;
use crate::geometry::Vec2;
use crate::hash::unit_draw;
use crate::observation::PHASE_UNKNOWN;
use crate::validation::MAX_ROBOTS;
use serde::{Deserialize, Serialize};

/// How a robot fails.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailureKind {
    /// Motors off: it coasts to rest and stays, a still obstacle.
    #[default]
    Stop,
    /// Removed from the world.
    Vanish,
}

named_choices!(FailureKind { Stop => "stop", Vanish => "vanish" });

/// The `[faults.failures]` table.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FailureFaults {
    /// `stop` or `vanish`.
    pub mode: FailureKind,
    /// When the chosen robots fail (s); exclusive with `rate`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    /// This many followers fail, chosen at random (seeded); exclusive with `robots`.
    pub count: usize,
    /// These robots fail (indices; not the leader: use `leader`).
    pub robots: Vec<usize>,
    /// The leader fails too.
    pub leader: bool,
    /// Per robot per second: random exponential failure times instead of `time`.
    pub rate: f64,
    /// Whether a follower takes over from a failed leader ([`crate::takeover`]): absent means
    /// on under `cbf-rhr`, `cbf-yield` and `cbf-robust`; the paper's methods never take over
    /// (`true` with one of them is an error).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub takeover: Option<bool>,
}

/// Never.
pub(crate) const NEVER: usize = usize::MAX;

/// Hash channel of the random choice of robots.
const CHANNEL_CHOICE: u64 = 0x6661_696c_2d77_686f; // "fail-who"
/// Hash channel of the random failure times.
const CHANNEL_TIME: u64 = 0x6661_696c_2d77_686e; // "fail-whn"

impl FailureFaults {
    /// Whether any robot can fail.
    pub fn is_active(&self) -> bool {
        self.count > 0 || !self.robots.is_empty() || self.leader || self.rate > 0.0
    }

    /// Check the values on their own; the error names the key and the reason.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if let Some(t) = self.time.filter(|t| !(t.is_finite() && *t >= 0.0)) {
            return Err(("time", format!("must be a finite time ≥ 0 s, got {t}")));
        }
        if !(self.rate.is_finite() && self.rate >= 0.0) {
            return Err((
                "rate",
                format!("must be a finite rate ≥ 0 per second, got {}", self.rate),
            ));
        }
        if self.time.is_some() && self.rate > 0.0 {
            return Err(("rate", "`time` and `rate` are exclusive: set one".into()));
        }
        if self.count > 0 && !self.robots.is_empty() {
            return Err((
                "robots",
                "`count` and `robots` are exclusive: set one".into(),
            ));
        }
        if self.is_active() && self.time.is_none() && self.rate <= 0.0 {
            return Err((
                "time",
                "robots are set to fail: give `time` (s) or `rate` (per robot per second)".into(),
            ));
        }
        Ok(())
    }

    /// Check against a swarm of `n` robots with leader `leader` (indices and count); the error
    /// names the key.
    pub(crate) fn check_swarm(&self, n: usize, leader: usize) -> Result<(), (String, String)> {
        self.check().map_err(|(k, r)| (k.to_string(), r))?;
        if self.count > n.saturating_sub(1) {
            return Err((
                "count".into(),
                format!(
                    "{} followers cannot fail: the swarm has {}",
                    self.count,
                    n - 1
                ),
            ));
        }
        for (k, &j) in self.robots.iter().enumerate() {
            let key = format!("robots[{k}]");
            if j >= n {
                return Err((
                    key,
                    format!("no robot {j}: the swarm has {n} (0 to {})", n - 1),
                ));
            }
            if j == leader {
                return Err((key, format!("robot {j} is the leader: use `leader = true`")));
            }
            if self.robots[..k].contains(&j) {
                return Err((key, format!("robot {j} is listed twice")));
            }
        }
        Ok(())
    }

    /// The failure step of every robot ([`NEVER`] for those that do not fail) in a swarm of `n`
    /// robots with leader `leader`, control period `tc` and seed `seed`. Assumes
    /// [`FailureFaults::check_swarm`] passed.
    pub(crate) fn schedule(&self, seed: u64, n: usize, leader: usize, tc: f64) -> Vec<usize> {
        let mut candidates: Vec<usize> = if !self.robots.is_empty() {
            self.robots.clone()
        } else if self.count > 0 {
            let mut followers: Vec<(f64, usize)> = (0..n)
                .filter(|&j| j != leader)
                .map(|j| (choice_key(seed, j), j))
                .collect();
            followers.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            followers.truncate(self.count);
            followers.into_iter().map(|(_, j)| j).collect()
        } else if self.rate > 0.0 {
            (0..n).filter(|&j| j != leader).collect()
        } else {
            Vec::new()
        };
        if self.leader {
            candidates.push(leader);
        }
        let mut steps = vec![NEVER; n];
        for j in candidates {
            let t = match self.time {
                Some(t) => t,
                None => {
                    let u = unit_draw(seed, CHANNEL_TIME, j as u64, 0, 0);
                    -(1.0 - u).ln() / self.rate
                }
            };
            let k = (t / tc).round();
            steps[j] = if k < usize::MAX as f64 {
                k as usize
            } else {
                NEVER
            };
        }
        steps
    }
}

/// The key that orders followers for the random choice of `count` of them.
fn choice_key(seed: u64, j: usize) -> f64 {
    unit_draw(seed, CHANNEL_CHOICE, j as u64, 0, 0)
}

impl FaultModel for FailureFaults {
    const TABLE: &'static str = "failures";
    const KEYS: &'static [FaultKey] = &[
        FaultKey {
            key: "failures.mode",
            kind: FaultKind::Name(&FailureKind::NAMES),
            unit: "-",
            meaning: "stop (coasts to rest, a still obstacle) or vanish (removed)",
        },
        FaultKey {
            key: "failures.time",
            kind: FaultKind::NonNegative,
            unit: "s",
            meaning: "when the chosen robots fail (exclusive with rate)",
        },
        FaultKey {
            key: "failures.count",
            kind: FaultKind::Whole,
            unit: "-",
            meaning: "this many followers fail, chosen at random (seeded)",
        },
        FaultKey {
            key: "failures.robots",
            kind: FaultKind::Indices,
            unit: "-",
            meaning: "these robots fail (indices, not the leader; exclusive with count)",
        },
        FaultKey {
            key: "failures.leader",
            kind: FaultKind::Bool,
            unit: "-",
            meaning: "the leader fails too",
        },
        FaultKey {
            key: "failures.takeover",
            kind: FaultKind::Bool,
            unit: "-",
            meaning: "a follower takes over from a failed leader (default: on under the robust methods only)",
        },
        FaultKey {
            key: "failures.rate",
            kind: FaultKind::NonNegative,
            unit: "1/s",
            meaning: "per robot: random exponential failure times instead of time",
        },
    ];
    const COLUMNS: &'static [&'static str] = &[
        "robots_failed",
        "first_failure_time",
        "leader_failed_time",
        "robots_cut_off",
    ];
    type State = FailureState;

    fn is_on(&self) -> bool {
        self.is_active()
    }

    /// Exclusions (`time`/`rate`, `count`/`robots`) are checked by `check`.
    fn set(&mut self, key: &str, value: &FaultValue) -> Result<(), String> {
        match (key, value) {
            ("mode", v) => self.mode = choice(v, &FailureKind::NAMES, FailureKind::from_name)?,
            ("time", v) => self.time = Some(non_negative(v)?),
            ("rate", v) => self.rate = non_negative(v)?,
            ("count", v) => self.count = whole(v, MAX_ROBOTS)?,
            ("robots", FaultValue::List(xs)) => {
                self.robots = xs
                    .iter()
                    .map(|x| whole(&FaultValue::Number(*x), MAX_ROBOTS))
                    .collect::<Result<_, _>>()?
            }
            ("robots", FaultValue::Number(x)) => {
                self.robots = vec![whole(&FaultValue::Number(*x), MAX_ROBOTS)?]
            }
            ("robots", v) => {
                return Err(format!(
                    "expected a list of robot indices, got {}",
                    v.describe()
                ));
            }
            ("leader", v) => self.leader = boolean(v)?,
            ("takeover", v) => self.takeover = Some(boolean(v)?),
            _ => return Err(unknown_key(key, Self::KEYS)),
        }
        Ok(())
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        FailureFaults::check(self)
    }

    fn start(&self, run: &RunSetup<'_>) -> Option<FailureState> {
        let tc = run.params.control_period;
        self.is_active().then(|| FailureState {
            kind: self.mode,
            fail_step: self.schedule(run.seed, run.robots, run.leader, tc),
            leader: run.leader,
        })
    }

    /// A robot that vanishes now is put at rest (with `u = 0` it then stays where it vanished).
    fn begin_step(&self, st: &mut FailureState, s: &mut StepStart<'_>) {
        if st.kind == FailureKind::Vanish {
            for (v, &k) in s.velocities.iter_mut().zip(&st.fail_step) {
                if k == s.step {
                    *v = Vec2::ZERO;
                }
            }
        }
    }

    /// A vanished robot observes nothing; vanished neighbours are removed, failed ones flagged
    /// (`failed`) with an unknown phase; a vanished leader's heading is not received.
    fn observe(&self, st: &FailureState, seen: &mut Seen<'_>) {
        let step = seen.at.step;
        let obs = &mut *seen.observation;
        if st.vanished(seen.robot, step) {
            obs.clear();
            seen.neighbors.clear();
            return;
        }
        let mut keep = 0;
        for k in 0..seen.neighbors.len() {
            let j = seen.neighbors[k].1 as usize;
            let failed = st.failed(j, step);
            if failed && st.kind == FailureKind::Vanish {
                continue;
            }
            let mut nb = obs.neighbors[k];
            if failed {
                nb.phase = PHASE_UNKNOWN;
            }
            obs.neighbors[keep] = nb;
            seen.neighbors[keep] = seen.neighbors[k];
            obs.failed.push(failed);
            keep += 1;
        }
        obs.neighbors.truncate(keep);
        seen.neighbors.truncate(keep);
        if st.vanished(seen.at.leader, step) {
            obs.leader_heading = None;
        }
    }

    fn decision(&self, st: &FailureState, step: usize, robot: usize) -> DecisionOverride {
        if st.failed(robot, step) {
            DecisionOverride::ControllerOff
        } else {
            DecisionOverride::Keep
        }
    }

    fn presence(&self, st: &FailureState, step: usize, robot: usize) -> Presence {
        if !st.failed(robot, step) {
            Presence::Running
        } else if st.kind == FailureKind::Vanish {
            Presence::Gone
        } else {
            Presence::Stopped
        }
    }

    fn report(&self, st: &FailureState, end: &ReportEnd<'_>, out: &mut FaultReport) {
        let steps = end.steps;
        let failed: Vec<usize> = st
            .fail_step
            .iter()
            .copied()
            .filter(|&k| k <= steps)
            .collect();
        let time = |k: usize| k as f64 * end.control_period;
        out.robots_failed = failed.len();
        out.first_failure_time = failed.iter().min().map(|&k| time(k));
        out.leader_failed_time = st
            .fail_step
            .get(st.leader)
            .filter(|&&k| k <= steps)
            .map(|&k| time(k));
    }
}

/// The failures of a run: each robot's failure step.
#[derive(Debug, Clone)]
pub struct FailureState {
    kind: FailureKind,
    /// Each robot's failure step ([`NEVER`]).
    fail_step: Vec<usize>,
    /// The scenario's leader.
    leader: usize,
}

impl FailureState {
    /// Whether robot `j` has failed by `step`.
    #[inline]
    pub fn failed(&self, j: usize, step: usize) -> bool {
        self.fail_step.get(j).is_some_and(|&k| step >= k)
    }

    /// Whether robot `j` has vanished by `step`.
    #[inline]
    pub fn vanished(&self, j: usize, step: usize) -> bool {
        self.kind == FailureKind::Vanish && self.failed(j, step)
    }

    /// How robots fail.
    pub fn kind(&self) -> FailureKind {
        self.kind
    }

    /// Each robot's failure step ([`NEVER`] for those that do not fail).
    pub(crate) fn fail_steps(&self) -> &[usize] {
        &self.fail_step
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_key() {
        let f = FailureFaults {
            count: 2,
            ..Default::default()
        };
        assert_eq!(f.check().unwrap_err().0, "time");
        let f = FailureFaults {
            time: Some(1.0),
            rate: 0.1,
            ..f
        };
        assert_eq!(f.check().unwrap_err().0, "rate");
        let f = FailureFaults {
            time: Some(1.0),
            count: 1,
            robots: vec![3],
            ..Default::default()
        };
        assert_eq!(f.check().unwrap_err().0, "robots");
        let f = FailureFaults {
            time: Some(1.0),
            robots: vec![3, 0],
            ..Default::default()
        };
        assert_eq!(f.check_swarm(5, 0).unwrap_err().0, "robots[1]");
        assert_eq!(f.check_swarm(3, 1).unwrap_err().0, "robots[0]");
        assert!(f.check_swarm(5, 4).is_ok());
        assert!(!FailureFaults::default().is_active());
        assert!(FailureFaults::default().check().is_ok());
    }

    #[test]
    fn the_setter_takes_every_key_and_names_bad_values() {
        use crate::faults::{FaultValue as V, Faults};
        let mut f = Faults::default();
        f.set("failures.mode", V::Text("vanish".into())).unwrap();
        f.set("failures.time", V::Number(30.0)).unwrap();
        f.set("failures.robots", V::List(vec![3.0, 5.0])).unwrap();
        f.set("failures.leader", V::Bool(true)).unwrap();
        f.set("messages.loss", V::Number(0.25)).unwrap();
        f.set("messages.delay", V::Number(4.0)).unwrap();
        f.set("messages.predict", V::Bool(true)).unwrap();
        assert_eq!(f.failures.mode, FailureKind::Vanish);
        assert_eq!(
            (f.failures.time, &f.failures.robots[..]),
            (Some(30.0), &[3, 5][..])
        );
        assert!(f.failures.leader && f.messages.predict == Some(true));
        assert_eq!((f.messages.loss, f.messages.delay), (0.25, 4));
        assert!(!f.is_off());
        f.validate().unwrap();
        for (key, value, reason) in [
            (
                "failures.mode",
                V::Text("melt".into()),
                "expected \"stop\" or \"vanish\"",
            ),
            ("failures.count", V::Number(1.5), "must be an integer"),
            ("failures.robots", V::List(vec![-1.0]), "must be an integer"),
            ("failures.leader", V::Number(1.0), "expected true or false"),
            ("failures.time", V::Number(f64::NAN), "finite number"),
            ("messages.loss", V::Number(2.0), "must be in [0, 1]"),
            (
                "messages.timeout",
                V::Text("long".into()),
                "expected an integer",
            ),
        ] {
            let e = f.set(key, value).unwrap_err();
            assert_eq!(e.key, format!("faults.{key}"));
            assert!(e.reason.contains(reason), "{key}: {}", e.reason);
        }
    }

    #[test]
    fn schedule_is_seeded_and_exact() {
        let f = FailureFaults {
            time: Some(30.0),
            count: 3,
            leader: true,
            ..Default::default()
        };
        let a = f.schedule(7, 20, 0, 0.02);
        assert_eq!(a, f.schedule(7, 20, 0, 0.02));
        assert_eq!(a.iter().filter(|&&k| k == 1500).count(), 4);
        assert_eq!(a[0], 1500);
        assert_ne!(a, f.schedule(8, 20, 0, 0.02));
        let r = FailureFaults {
            rate: 0.05,
            ..Default::default()
        };
        let s = r.schedule(7, 20, 0, 0.02);
        assert_eq!(s[0], NEVER);
        assert!(s[1..].iter().all(|&k| k != NEVER));
        // Mean of the exponential times ≈ 1/rate = 20 s (19 draws: loose bounds).
        let mean = s[1..].iter().map(|&k| k as f64 * 0.02).sum::<f64>() / 19.0;
        assert!((5.0..60.0).contains(&mean), "{mean}");
    }
}
