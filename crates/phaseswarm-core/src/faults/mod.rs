//! Faults of real robots, all off by default: the `[faults]` table of a scenario.
//!
//! Every model is a [`FaultModel`] ([`model`]): its values, its part of the table (keys, setter,
//! checks), its report columns and its hooks in the step, in a file of its own:
//!
//! - [`Noise`] (`[faults.noise]`, [`noise`]): sensing noise on what each robot observes, uniform
//!   or Gaussian, drawn from a counter-based hash; optionally the robust CBF margin.
//! - [`InputLimitConfig`] (`[faults.input_limit]`, [`input_limit`]): a disc or box bound on the
//!   input, enforced inside every robot's QP.
//! - [`MessageFaults`] (`[faults.messages]`, [`messages`]): the neighbours' phases arrive as
//!   messages, lost with a probability and late by a number of periods, unknown after a timeout.
//! - [`FailureFaults`] (`[faults.failures]`, [`failures`]): robots (the leader included) stop or
//!   vanish at a time or at random times.
//! - [`Actuation`] (`[faults.actuation]`, [`actuation`]): a disturbance on every input and true
//!   mass and damping other than the model's; optionally the robust CBF margin.
//! - `profile = "field"` ([`profile`]): one documented set of all of them; keys set explicitly
//!   override it, whatever their order.
//!
//! What the models did in a run is a [`FaultReport`] ([`report`]). Every key is set through one
//! function, [`Faults::set`], by its path below `faults` (`noise.position`): the scenario reader,
//! `--set faults.noise.position=0.02` and sweep axes named `faults.noise.position` all go
//! through it, and it hands the key to its model's [`FaultModel::set`]. With everything off a
//! run is bit-identical to one without this module (no random number is drawn).

pub mod actuation;
pub mod failures;
pub mod input_limit;
pub mod messages;
pub mod model;
pub mod noise;
pub mod profile;
pub mod report;
pub mod value;

pub use actuation::{Actuation, ActuationBounds};
pub use failures::{FailureFaults, FailureKind};
pub use input_limit::{InputLimitConfig, LimitShape};
pub use messages::MessageFaults;
pub use model::{
    DecisionOverride, FaultModel, Presence, ReportEnd, RunSetup, Seen, StepFacts, StepStart,
};
pub use noise::{Noise, NoiseBounds, NoiseModel};
pub use profile::Profile;
pub use report::{FaultReport, FaultTally};
pub use value::{FaultKey, FaultKind, FaultValue};

use crate::validation::ValidationError;
use serde::{Deserialize, Serialize};
use value::{concat_keys, quoted_choices};

/// Every fault model of a run (`[faults]`); [`Default`] is all off.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Faults {
    /// Sensing noise (`[faults.noise]`).
    pub noise: Noise,
    /// Input limits (`[faults.input_limit]`).
    pub input_limit: InputLimitConfig,
    /// Phase messages (`[faults.messages]`).
    pub messages: MessageFaults,
    /// Robot failures (`[faults.failures]`).
    pub failures: FailureFaults,
    /// Actuation error (`[faults.actuation]`).
    #[serde(skip_serializing_if = "actuation_is_default")]
    pub actuation: Actuation,
    /// The profile the values started from and the keys set explicitly, in order, replayed over
    /// a profile set later (so a profile and explicit keys give the same faults in any order).
    /// Not part of the comparison nor of the serialized form: only the values count, and a
    /// written scenario holds the values a profile resolved to.
    #[serde(skip)]
    pub explicit: ExplicitKeys,
}

fn actuation_is_default(a: &Actuation) -> bool {
    *a == Actuation::default()
}

/// The profile and the keys set explicitly through [`Faults::set`] (equal to any other: only
/// the values count).
#[derive(Debug, Clone, Default)]
pub struct ExplicitKeys {
    profile: Option<Profile>,
    keys: Vec<(String, FaultValue)>,
}

impl PartialEq for ExplicitKeys {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The keys of `[faults]` itself.
const TOP: &[FaultKey] = &[FaultKey {
    key: "profile",
    kind: FaultKind::Name(&Profile::NAMES),
    unit: "-",
    meaning: "start from a documented set of fault values (explicit keys override it)",
}];

/// Every key, by model in the order of [`Faults`]'s fields, then those of `[faults]` itself.
const ALL_KEYS: [FaultKey;
    Noise::KEYS.len()
        + InputLimitConfig::KEYS.len()
        + MessageFaults::KEYS.len()
        + FailureFaults::KEYS.len()
        + Actuation::KEYS.len()
        + TOP.len()] = concat_keys(&[
    Noise::KEYS,
    InputLimitConfig::KEYS,
    MessageFaults::KEYS,
    FailureFaults::KEYS,
    Actuation::KEYS,
    TOP,
]);

/// [`FaultModel::set`] of `model` when `table` is its table; the error names the key path.
fn set_in<M: FaultModel>(
    m: &mut M,
    table: &str,
    key: &str,
    v: &FaultValue,
) -> Option<Result<(), String>> {
    (table == M::TABLE).then(|| m.set(key, v))
}

/// [`FaultModel::check`] of `model`; the error names the key path (`faults.noise.position`).
fn check_in<M: FaultModel>(m: &M) -> Result<(), ValidationError> {
    m.check()
        .map_err(|(k, r)| ValidationError::new(format!("faults.{}.{k}", M::TABLE), r))
}

impl Faults {
    /// Every key [`Faults::set`] takes, by sub-table (each model's [`FaultModel::KEYS`]).
    pub const KEYS: &'static [FaultKey] = &ALL_KEYS;

    /// The sub-tables of `[faults]`.
    pub const TABLES: &'static [&'static str] = &[
        Noise::TABLE,
        InputLimitConfig::TABLE,
        MessageFaults::TABLE,
        FailureFaults::TABLE,
        Actuation::TABLE,
    ];

    /// The keys of `[faults]` itself (not in a sub-table).
    pub const TOP_KEYS: &'static [&'static str] = &["profile"];

    /// The entry of `key` (a path below `faults`).
    pub fn key_info(key: &str) -> Option<&'static FaultKey> {
        Self::KEYS.iter().find(|k| k.key == key)
    }

    /// The keys of sub-table `table`, e.g. `["model", "position", …]` for `noise`.
    pub fn keys_of(table: &str) -> Vec<&'static str> {
        Self::KEYS
            .iter()
            .filter_map(|k| k.key.strip_prefix(table)?.strip_prefix('.'))
            .collect()
    }

    /// Whether every fault is off (then a run is exactly a run without faults).
    pub fn is_off(&self) -> bool {
        !self.noise.is_on()
            && !self.input_limit.is_on()
            && !self.messages.is_active()
            && !self.failures.is_active()
            && !self.actuation.is_on()
    }

    /// Whether this is the default (nothing written in a file).
    pub fn is_default(&self) -> bool {
        *self == Faults::default()
    }

    /// Set `key` (a path below `faults`, e.g. `noise.position`) to `value`, checking its type
    /// and range; the error's key is the full path (`faults.noise.position`).
    ///
    /// `profile` resets every value to the profile's and then applies again every key set
    /// explicitly so far; a key set after a profile applies over it. So the result does not
    /// depend on whether the profile comes first. (Over a profile, an explicit `failures.time`
    /// clears the profile's `failures.rate`, an explicit `failures.robots` its `count`, and an
    /// explicit `failures.count = 0` its `rate` unless `failures.rate` is set explicitly too.)
    pub fn set(&mut self, key: &str, value: FaultValue) -> Result<(), ValidationError> {
        if key == "profile" {
            let profile = match &value {
                FaultValue::Text(s) => Profile::from_name(s),
                _ => None,
            }
            .ok_or_else(|| {
                let names = quoted_choices(&Profile::NAMES);
                let reason = format!("expected {names}, got {}", value.describe());
                ValidationError::new("faults.profile", reason)
            })?;
            let keys = self.explicit.keys.clone();
            *self = profile.faults();
            self.explicit.keys = keys.clone();
            for (k, v) in &keys {
                self.set_value(k, v.clone())?;
            }
            return Ok(());
        }
        self.set_value(key, value.clone())?;
        self.explicit.keys.push((key.to_string(), value));
        Ok(())
    }

    /// The profile set through [`Faults::set`], if any.
    pub fn profile(&self) -> Option<Profile> {
        self.explicit.profile
    }

    /// [`Faults::set`] of one key below `faults` (not `profile`), without recording it.
    fn set_value(&mut self, key: &str, value: FaultValue) -> Result<(), ValidationError> {
        let path = format!("faults.{key}");
        let known = Self::key_info(key).and_then(|_| key.split_once('.'));
        let Some((table, k)) = known else {
            let known: Vec<String> = Self::KEYS
                .iter()
                .map(|k| format!("faults.{}", k.key))
                .collect();
            let reason = format!("unknown fault key `{key}` (known: {})", known.join(", "));
            return Err(ValidationError::new(&path, reason));
        };
        if table == FailureFaults::TABLE
            && self.explicit.profile.is_some_and(|p| p != Profile::None)
        {
            let rate_explicit = self.explicit.keys.iter().any(|(k, _)| k == "failures.rate");
            match k {
                "time" => self.failures.rate = 0.0,
                "robots" => self.failures.count = 0,
                // `count = 0` over a profile means no failures, not every follower at the
                // profile's rate (unless a rate is given explicitly too).
                "count" if value == FaultValue::Number(0.0) && !rate_explicit => {
                    self.failures.rate = 0.0
                }
                _ => {}
            }
        }
        let v = &value;
        set_in(&mut self.noise, table, k, v)
            .or_else(|| set_in(&mut self.input_limit, table, k, v))
            .or_else(|| set_in(&mut self.messages, table, k, v))
            .or_else(|| set_in(&mut self.failures, table, k, v))
            .or_else(|| set_in(&mut self.actuation, table, k, v))
            .expect("every table of `KEYS` is a model's")
            .map_err(|reason| ValidationError::new(&path, reason))
    }

    /// Check every value (a `Faults` built in Rust may hold anything); the error names the key
    /// path, e.g. `faults.noise.position`.
    pub fn validate(&self) -> Result<(), ValidationError> {
        check_in(&self.noise)?;
        check_in(&self.input_limit)?;
        self.input_limit.limit_set()?;
        check_in(&self.messages)?;
        check_in(&self.failures)?;
        check_in(&self.actuation)
    }

    /// The checks that need the swarm: `faults.failures` against `n` robots with leader
    /// `leader` (indices, count).
    pub(crate) fn validate_swarm(&self, n: usize, leader: usize) -> Result<(), ValidationError> {
        self.failures
            .check_swarm(n, leader)
            .map_err(|(k, r)| ValidationError::new(format!("faults.failures.{k}"), r))
    }
}

#[cfg(test)]
mod tests;
