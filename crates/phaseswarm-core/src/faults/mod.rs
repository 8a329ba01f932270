//! Faults of real robots, all off by default: the `[faults]` table of a scenario.
//!
//! - [`Noise`] (`[faults.noise]`): sensing noise on what each robot observes — every neighbour's
//!   relative position and velocity and every obstacle's nearest surface point — uniform in
//!   `±bound` per component or Gaussian with `σ` per component, drawn from a counter-based hash
//!   of (seed, step, observer, neighbour, channel) ([`noise`]); optionally the robust CBF margin
//!   that keeps the true CBF rows for every noise realisation within the bounds
//!   ([`crate::cbf::RobustMargin`], derived in `docs/faults.md`).
//! - [`InputLimitConfig`] (`[faults.input_limit]`): `‖u‖ ≤ u_max` (an inscribed polygon) or
//!   `|u_x|, |u_y| ≤ u_max`, enforced inside every robot's QP ([`crate::qp::solve_limited`]).
//! - [`MessageFaults`] (`[faults.messages]`): the neighbours' phases arrive as messages, lost
//!   with a probability and late by a number of periods, unknown after a timeout ([`messages`]).
//! - [`FailureFaults`] (`[faults.failures]`): robots (the leader included) stop or vanish at a
//!   time or at random times ([`failures`]); what the models did is a [`FaultReport`]
//!   ([`report`]).
//! - [`Actuation`] (`[faults.actuation]`): a disturbance on every input and true mass and
//!   damping other than the model's, applied where robots are integrated ([`actuation`]);
//!   optionally the robust CBF margin for these bounds ([`ActuationBounds`]).
//! - `profile = "field"`: one documented set of all of them ([`Profile`]); keys set explicitly
//!   override it, whatever their order.
//!
//! Every key is set through one function, [`Faults::set`], by its path below `faults`
//! (`noise.position`): the scenario reader, `--set faults.noise.position=0.02` and sweep axes
//! named `faults.noise.position` all go through it. With everything off a run is bit-identical
//! to one without this module (no random number is drawn).

pub mod actuation;
pub mod failures;
pub mod messages;
pub mod noise;
pub mod report;

pub use actuation::{Actuation, ActuationBounds};
pub use failures::{FailureFaults, FailureKind};
pub use messages::MessageFaults;
pub use report::FaultReport;

use crate::qp::{DISC_SIDES, InputLimit, LimitSet, MAX_DISC_SIDES, MAX_MAGNITUDE};
use crate::scenario::ValidationError;
use serde::{Deserialize, Serialize};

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

/// A named set of fault values (`faults.profile`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Profile {
    /// Every model off (the default values).
    None,
    /// A realistic field robot: uniform sensing noise ±1 cm (m, m/s) on every channel with the
    /// margin; phase messages 2 periods late, 10 % lost; a disturbance of ±0.2 N per component
    /// and mass ±5 % per robot, with the margin; one random follower stops at a random
    /// (exponential, rate 0.02 /s: mean 50 s) time.
    Field,
}

impl Profile {
    /// Every profile.
    pub const ALL: [Profile; 2] = [Profile::None, Profile::Field];
    /// The name used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Profile::None => "none",
            Profile::Field => "field",
        }
    }
    /// The profile called `s`.
    pub fn from_name(s: &str) -> Option<Profile> {
        Profile::ALL.into_iter().find(|p| p.name() == s)
    }

    /// The values of this profile (everything it does not name is off).
    pub fn faults(self) -> Faults {
        let mut f = Faults::default();
        if self == Profile::Field {
            f.noise = Noise {
                model: NoiseModel::Uniform,
                position: 0.01,
                velocity: 0.01,
                obstacle: 0.01,
                margin: true,
            };
            f.messages.delay = 2;
            f.messages.loss = 0.1;
            f.actuation = Actuation {
                disturbance: 0.2,
                mass_scale: [0.95, 1.05],
                damping_scale: [1.0, 1.0],
                margin: true,
            };
            f.failures.mode = FailureKind::Stop;
            f.failures.count = 1;
            f.failures.rate = 0.02;
        }
        f.explicit.profile = Some(self);
        f
    }
}

/// The distribution of the sensing noise.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseModel {
    /// No noise (the default).
    #[default]
    None,
    /// Each component uniform in `[−bound, bound]`.
    Uniform,
    /// Each component Gaussian with standard deviation `σ`.
    Gaussian,
}

impl NoiseModel {
    /// Every model, in the documented order.
    pub const ALL: [NoiseModel; 3] = [NoiseModel::None, NoiseModel::Uniform, NoiseModel::Gaussian];
    /// The name used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            NoiseModel::None => "none",
            NoiseModel::Uniform => "uniform",
            NoiseModel::Gaussian => "gaussian",
        }
    }
    /// The model called `s`.
    pub fn from_name(s: &str) -> Option<NoiseModel> {
        NoiseModel::ALL.into_iter().find(|m| m.name() == s)
    }
}

/// Sensing noise (`[faults.noise]`). The bounds are per component: a uniform position error
/// is at most `√2 · position` in norm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Noise {
    /// Distribution (`model`).
    pub model: NoiseModel,
    /// δ_x (uniform) or σ_x (Gaussian) on each component of an observed neighbour's relative
    /// position (m).
    pub position: f64,
    /// δ_v or σ_v on each component of an observed neighbour's relative velocity (m/s).
    pub velocity: f64,
    /// δ_o or σ_o on each component of an observed obstacle surface point (relative to the
    /// robot) (m).
    pub obstacle: f64,
    /// The robust CBF margin for these bounds (Gaussian: for the bounds
    /// [`GAUSSIAN_MARGIN_SIGMAS`]`·σ`, not a guarantee).
    pub margin: bool,
}

/// The margin under Gaussian noise is computed for the bounds `k · σ` with this `k` (a
/// component exceeds it with probability 0.27 %): safety is then not guaranteed, only likely.
pub const GAUSSIAN_MARGIN_SIGMAS: f64 = 3.0;

impl Default for Noise {
    fn default() -> Self {
        Noise {
            model: NoiseModel::None,
            position: 0.0,
            velocity: 0.0,
            obstacle: 0.0,
            margin: false,
        }
    }
}

impl Noise {
    /// Whether any noise is drawn.
    pub fn is_on(&self) -> bool {
        self.model != NoiseModel::None
            && (self.position > 0.0 || self.velocity > 0.0 || self.obstacle > 0.0)
    }

    /// The per-component bounds the robust margin assumes (`None` without noise or margin):
    /// the uniform bounds, or [`GAUSSIAN_MARGIN_SIGMAS`]` · σ`.
    pub fn margin_bounds(&self) -> Option<NoiseBounds> {
        if !(self.margin && self.is_on()) {
            return None;
        }
        let k = match self.model {
            NoiseModel::Gaussian => GAUSSIAN_MARGIN_SIGMAS,
            _ => 1.0,
        };
        Some(NoiseBounds {
            position: k * self.position,
            velocity: k * self.velocity,
            obstacle: k * self.obstacle,
        })
    }
}

/// Per-component bounds on the observation errors (m, m/s, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseBounds {
    /// On each component of a neighbour's relative position.
    pub position: f64,
    /// On each component of a neighbour's relative velocity.
    pub velocity: f64,
    /// On each component of an obstacle's surface point.
    pub obstacle: f64,
}

/// The shape of an input limit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LimitShape {
    /// `‖u‖ ≤ u_max` through the inscribed regular polygon of `sides` sides.
    #[default]
    Disc,
    /// `|u_x| ≤ u_max` and `|u_y| ≤ u_max`.
    Box,
}

impl LimitShape {
    /// Every shape.
    pub const ALL: [LimitShape; 2] = [LimitShape::Disc, LimitShape::Box];
    /// The name used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            LimitShape::Disc => "disc",
            LimitShape::Box => "box",
        }
    }
    /// The shape called `s`.
    pub fn from_name(s: &str) -> Option<LimitShape> {
        LimitShape::ALL.into_iter().find(|m| m.name() == s)
    }
}

/// An input limit (`[faults.input_limit]`); `u_max = +∞` (the default) is no limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InputLimitConfig {
    /// The bound (N); `+∞`: no limit (absent in a file).
    pub u_max: f64,
    /// Disc or box.
    pub shape: LimitShape,
    /// Sides of the disc's inscribed polygon (unused by the box).
    pub sides: usize,
}

impl Default for InputLimitConfig {
    fn default() -> Self {
        InputLimitConfig {
            u_max: f64::INFINITY,
            shape: LimitShape::Disc,
            sides: DISC_SIDES,
        }
    }
}

impl InputLimitConfig {
    /// Whether a finite limit is set.
    pub fn is_on(&self) -> bool {
        self.u_max.is_finite()
    }

    /// The QP's form of this limit.
    pub fn limit(&self) -> InputLimit {
        if !self.is_on() {
            return InputLimit::None;
        }
        match self.shape {
            LimitShape::Disc => InputLimit::Disc {
                u_max: self.u_max,
                sides: self.sides,
            },
            LimitShape::Box => InputLimit::Box { u_max: self.u_max },
        }
    }

    /// The limit set the controller solves in (`None` without a limit); an invalid limit is a
    /// validation error on `faults.input_limit`.
    pub fn limit_set(&self) -> Result<Option<LimitSet>, ValidationError> {
        if !self.is_on() {
            return Ok(None);
        }
        LimitSet::new(self.limit())
            .map(Some)
            .map_err(|e| ValidationError::new("faults.input_limit", e.to_string()))
    }

    /// The largest `‖u‖` the limit admits: `u_max` (disc), `√2 u_max` (box), `+∞` (none).
    pub fn max_norm(&self) -> f64 {
        match self.shape {
            LimitShape::Disc => self.u_max,
            LimitShape::Box => self.u_max * std::f64::consts::SQRT_2,
        }
    }
}

/// A value given to [`Faults::set`]: what a TOML value, a `--set` text or a sweep value is.
#[derive(Debug, Clone, PartialEq)]
pub enum FaultValue {
    /// A number (integers included).
    Number(f64),
    /// A text (a model or shape name).
    Text(String),
    /// `true` or `false`.
    Bool(bool),
    /// A list of numbers.
    List(Vec<f64>),
}

impl FaultValue {
    /// A command-line text as a value: `true`/`false`, a number, else the text itself.
    pub fn parse(text: &str) -> FaultValue {
        let t = text.trim();
        match t {
            "true" => FaultValue::Bool(true),
            "false" => FaultValue::Bool(false),
            _ => t
                .parse::<f64>()
                .map(FaultValue::Number)
                .unwrap_or_else(|_| FaultValue::Text(t.trim_matches('"').to_string())),
        }
    }

    /// What kind of value this is, for messages.
    pub fn describe(&self) -> String {
        match self {
            FaultValue::Number(x) => format!("the number {x}"),
            FaultValue::Text(s) => format!("the string {s:?}"),
            FaultValue::Bool(b) => format!("the boolean {b}"),
            FaultValue::List(_) => "a list".to_string(),
        }
    }
}

/// What a fault key holds, and its accepted values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// A finite number ≥ 0.
    NonNegative,
    /// A number > 0, `+∞` allowed.
    PositiveOrInf,
    /// An integer.
    Count,
    /// One of a list of names.
    Name(&'static [&'static str]),
    /// `true` or `false`.
    Bool,
    /// A probability, in [0, 1].
    Probability,
    /// An integer ≥ 0.
    Whole,
    /// A list of robot indices.
    Indices,
    /// A number > 0, or a range `[lo, hi]`.
    Scale,
}

/// One settable key: its path below `faults`, kind and meaning (the reference in
/// `docs/faults.md` lists the same).
#[derive(Debug, Clone, Copy)]
pub struct FaultKey {
    /// Path below `faults`, e.g. `noise.position`.
    pub key: &'static str,
    /// Accepted values.
    pub kind: FaultKind,
    /// Unit, or `-`.
    pub unit: &'static str,
    /// One line.
    pub meaning: &'static str,
}

const NOISE_MODELS: &[&str] = &["none", "uniform", "gaussian"];
const LIMIT_SHAPES: &[&str] = &["disc", "box"];
const FAILURE_MODES: &[&str] = &["stop", "vanish"];
const PROFILES: &[&str] = &["none", "field"];

impl Faults {
    /// Every key [`Faults::set`] takes, by sub-table.
    pub const KEYS: &'static [FaultKey] = &[
        FaultKey {
            key: "noise.model",
            kind: FaultKind::Name(NOISE_MODELS),
            unit: "-",
            meaning: "sensing noise distribution",
        },
        FaultKey {
            key: "noise.position",
            kind: FaultKind::NonNegative,
            unit: "m",
            meaning: "bound (uniform) or σ (gaussian) on each component of a neighbour's relative position",
        },
        FaultKey {
            key: "noise.velocity",
            kind: FaultKind::NonNegative,
            unit: "m/s",
            meaning: "bound or σ on each component of a neighbour's relative velocity",
        },
        FaultKey {
            key: "noise.obstacle",
            kind: FaultKind::NonNegative,
            unit: "m",
            meaning: "bound or σ on each component of an obstacle's observed surface point",
        },
        FaultKey {
            key: "noise.margin",
            kind: FaultKind::Bool,
            unit: "-",
            meaning: "robust CBF margin for the noise bounds (gaussian: 3σ)",
        },
        FaultKey {
            key: "input_limit.u_max",
            kind: FaultKind::PositiveOrInf,
            unit: "N",
            meaning: "input bound; inf: no limit",
        },
        FaultKey {
            key: "input_limit.shape",
            kind: FaultKind::Name(LIMIT_SHAPES),
            unit: "-",
            meaning: "disc (inscribed polygon) or box",
        },
        FaultKey {
            key: "input_limit.sides",
            kind: FaultKind::Count,
            unit: "-",
            meaning: "sides of the disc's inscribed polygon",
        },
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
        FaultKey {
            key: "failures.mode",
            kind: FaultKind::Name(FAILURE_MODES),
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
        FaultKey {
            key: "actuation.disturbance",
            kind: FaultKind::NonNegative,
            unit: "N",
            meaning: "bound on each component of a disturbance added to every input, uniform per period",
        },
        FaultKey {
            key: "actuation.mass_scale",
            kind: FaultKind::Scale,
            unit: "-",
            meaning: "true mass over the model's: a value, or [lo, hi] drawn per robot",
        },
        FaultKey {
            key: "actuation.damping_scale",
            kind: FaultKind::Scale,
            unit: "-",
            meaning: "true damping over the model's: a value, or [lo, hi] drawn per robot",
        },
        FaultKey {
            key: "actuation.margin",
            kind: FaultKind::Bool,
            unit: "-",
            meaning: "robust CBF margin for the actuation bounds",
        },
        FaultKey {
            key: "profile",
            kind: FaultKind::Name(PROFILES),
            unit: "-",
            meaning: "start from a documented set of fault values (explicit keys override it)",
        },
    ];

    /// The sub-tables of `[faults]`.
    pub const TABLES: &'static [&'static str] =
        &["noise", "input_limit", "messages", "failures", "actuation"];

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
                ValidationError::new(
                    "faults.profile",
                    format!(
                        "expected {}, got {}",
                        quoted_choices(PROFILES),
                        value.describe()
                    ),
                )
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
        let info = Self::key_info(key).ok_or_else(|| {
            let known: Vec<&str> = Self::KEYS.iter().map(|k| k.key).collect();
            ValidationError::new(
                &path,
                format!(
                    "unknown fault key `{key}` (known: {})",
                    known
                        .iter()
                        .map(|k| format!("faults.{k}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?;
        let sub = |r: Result<(), String>| r.map_err(|reason| ValidationError::new(&path, reason));
        if let Some(k) = key.strip_prefix("messages.") {
            return sub(self.messages.set(k, &value));
        }
        if let Some(k) = key.strip_prefix("failures.") {
            if self.explicit.profile.is_some_and(|p| p != Profile::None) {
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
            return sub(self.failures.set(k, &value));
        }
        if let Some(k) = key.strip_prefix("actuation.") {
            return sub(self.actuation.set(k, &value));
        }
        let bad = |expected: &str| {
            ValidationError::new(
                &path,
                format!("expected {expected}, got {}", value.describe()),
            )
        };
        match (info.kind, &value) {
            (FaultKind::NonNegative, FaultValue::Number(x)) => {
                check_non_negative(&path, *x)?;
                let x = *x;
                match key {
                    "noise.position" => self.noise.position = x,
                    "noise.velocity" => self.noise.velocity = x,
                    _ => self.noise.obstacle = x,
                }
            }
            (FaultKind::NonNegative, _) => return Err(bad("a finite number >= 0")),
            (FaultKind::PositiveOrInf, FaultValue::Number(x)) => {
                check_u_max(&path, *x)?;
                self.input_limit.u_max = *x;
            }
            (FaultKind::PositiveOrInf, _) => return Err(bad("a number > 0 (or inf)")),
            (FaultKind::Count, FaultValue::Number(x)) => {
                let n = check_sides(&path, *x)?;
                self.input_limit.sides = n;
            }
            (FaultKind::Count, _) => return Err(bad("an integer")),
            (FaultKind::Bool, FaultValue::Bool(b)) => self.noise.margin = *b,
            (FaultKind::Bool, _) => return Err(bad("true or false")),
            (FaultKind::Name(names), FaultValue::Text(s)) => {
                let s = s.as_str();
                if key == "noise.model"
                    && let Some(m) = NoiseModel::from_name(s)
                {
                    self.noise.model = m;
                } else if key == "input_limit.shape"
                    && let Some(m) = LimitShape::from_name(s)
                {
                    self.input_limit.shape = m;
                } else {
                    return Err(ValidationError::new(
                        &path,
                        format!("expected {}, got {s:?}", quoted_choices(names)),
                    ));
                }
            }
            (FaultKind::Name(names), _) => return Err(bad(&quoted_choices(names))),
            // Only `messages.*`, `failures.*` and `actuation.*` keys (handled above) have these
            // kinds.
            (
                FaultKind::Probability | FaultKind::Whole | FaultKind::Indices | FaultKind::Scale,
                _,
            ) => {
                return Err(bad("a key of [faults.messages] or [faults.failures]"));
            }
        }
        Ok(())
    }

    /// Check every value (a `Faults` built in Rust may hold anything); the error names the key
    /// path, e.g. `faults.noise.position`.
    pub fn validate(&self) -> Result<(), ValidationError> {
        let n = &self.noise;
        check_non_negative("faults.noise.position", n.position)?;
        check_non_negative("faults.noise.velocity", n.velocity)?;
        check_non_negative("faults.noise.obstacle", n.obstacle)?;
        let l = &self.input_limit;
        check_u_max("faults.input_limit.u_max", l.u_max)?;
        check_sides("faults.input_limit.sides", l.sides as f64)?;
        l.limit_set()?;
        self.messages
            .check()
            .map_err(|(k, r)| ValidationError::new(format!("faults.messages.{k}"), r))?;
        self.failures
            .check()
            .map_err(|(k, r)| ValidationError::new(format!("faults.failures.{k}"), r))?;
        self.actuation
            .check()
            .map_err(|(k, r)| ValidationError::new(format!("faults.actuation.{k}"), r))?;
        Ok(())
    }

    /// The checks that need the swarm: `faults.failures` against `n` robots with leader
    /// `leader` (indices, count).
    pub fn validate_swarm(&self, n: usize, leader: usize) -> Result<(), ValidationError> {
        self.failures
            .check_swarm(n, leader)
            .map_err(|(k, r)| ValidationError::new(format!("faults.failures.{k}"), r))
    }
}

/// A whole number ≥ 0 from a fault value (`key`'s reasons name what was given).
pub(crate) fn whole(value: &FaultValue, max: usize) -> Result<usize, String> {
    match value {
        FaultValue::Number(x) if x.fract() == 0.0 && (0.0..=max as f64).contains(x) => {
            Ok(*x as usize)
        }
        FaultValue::Number(x) => Err(format!("must be an integer from 0 to {max}, got {x}")),
        v => Err(format!("expected an integer, got {}", v.describe())),
    }
}

/// A finite number ≥ 0 from a fault value.
pub(crate) fn non_negative(value: &FaultValue) -> Result<f64, String> {
    match value {
        FaultValue::Number(x) if x.is_finite() && *x >= 0.0 => Ok(*x),
        FaultValue::Number(x) => Err(format!("must be a finite number >= 0, got {x}")),
        v => Err(format!(
            "expected a finite number >= 0, got {}",
            v.describe()
        )),
    }
}

/// `"a", "b" or "c"`.
pub(crate) fn quoted_choices(names: &[&str]) -> String {
    let q: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
    match q.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => q.join(""),
    }
}

fn check_non_negative(key: &str, x: f64) -> Result<(), ValidationError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(ValidationError::new(
            key,
            format!("must be a finite number >= 0, got {x}"),
        ))
    }
}

fn check_u_max(key: &str, x: f64) -> Result<(), ValidationError> {
    if x == f64::INFINITY || (1.0 / MAX_MAGNITUDE..=MAX_MAGNITUDE).contains(&x) {
        Ok(())
    } else {
        Err(ValidationError::new(
            key,
            format!("must be a number > 0 (at most {MAX_MAGNITUDE:e}; inf: no limit), got {x}"),
        ))
    }
}

fn check_sides(key: &str, x: f64) -> Result<usize, ValidationError> {
    if x.fract() == 0.0 && (3.0..=MAX_DISC_SIDES as f64).contains(&x) {
        Ok(x as usize)
    } else {
        Err(ValidationError::new(
            key,
            format!("must be an integer from 3 to {MAX_DISC_SIDES}, got {x}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_off_and_valid() {
        let f = Faults::default();
        assert!(f.is_off() && f.is_default());
        f.validate().unwrap();
        assert_eq!(f.noise.margin_bounds(), None);
        assert_eq!(f.input_limit.limit_set().unwrap(), None);
    }

    #[test]
    fn set_checks_key_type_and_range() {
        let mut f = Faults::default();
        f.set("noise.model", FaultValue::Text("gaussian".into()))
            .unwrap();
        f.set("noise.position", FaultValue::Number(0.02)).unwrap();
        f.set("noise.margin", FaultValue::Bool(true)).unwrap();
        f.set("input_limit.u_max", FaultValue::Number(20.0))
            .unwrap();
        f.set("input_limit.shape", FaultValue::parse("box"))
            .unwrap();
        f.set("input_limit.sides", FaultValue::parse("8")).unwrap();
        assert_eq!(f.noise.model, NoiseModel::Gaussian);
        assert_eq!(f.noise.position, 0.02);
        assert_eq!(
            f.noise.margin_bounds().unwrap().position,
            GAUSSIAN_MARGIN_SIGMAS * 0.02
        );
        assert_eq!(f.input_limit.limit(), InputLimit::Box { u_max: 20.0 });
        assert_eq!(f.input_limit.sides, 8);
        assert!(!f.is_off());
        f.validate().unwrap();

        let e = f
            .set("noise.model", FaultValue::Text("pink".into()))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "faults.noise.model: expected \"none\", \"uniform\" or \"gaussian\", got \"pink\""
        );
        let e = f
            .set("noise.position", FaultValue::Number(-1.0))
            .unwrap_err();
        assert_eq!(e.key, "faults.noise.position");
        let e = f.set("noise.margin", FaultValue::Number(1.0)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "faults.noise.margin: expected true or false, got the number 1"
        );
        let e = f.set("noise.colour", FaultValue::Number(1.0)).unwrap_err();
        assert!(e.to_string().starts_with(
            "faults.noise.colour: unknown fault key `noise.colour` (known: faults.noise.model,"
        ));
        assert!(f.set("input_limit.u_max", FaultValue::Number(0.0)).is_err());
        assert!(f.set("input_limit.sides", FaultValue::Number(2.0)).is_err());
        assert!(f.set("input_limit.sides", FaultValue::Number(6.5)).is_err());
        f.set("input_limit.u_max", FaultValue::parse("inf"))
            .unwrap();
        assert!(!f.input_limit.is_on());
    }

    #[test]
    fn validate_names_the_key() {
        let mut f = Faults::default();
        f.noise.velocity = f64::NAN;
        assert_eq!(f.validate().unwrap_err().key, "faults.noise.velocity");
        let mut f = Faults::default();
        f.input_limit.sides = 1;
        assert_eq!(f.validate().unwrap_err().key, "faults.input_limit.sides");
        let mut f = Faults::default();
        f.input_limit.u_max = -3.0;
        assert_eq!(f.validate().unwrap_err().key, "faults.input_limit.u_max");
    }

    #[test]
    fn keys_of_tables() {
        assert_eq!(
            Faults::keys_of("noise"),
            ["model", "position", "velocity", "obstacle", "margin"]
        );
        assert_eq!(Faults::keys_of("input_limit"), ["u_max", "shape", "sides"]);
        assert_eq!(
            Faults::keys_of("messages"),
            ["loss", "delay", "timeout", "predict"]
        );
        assert_eq!(
            Faults::keys_of("failures"),
            [
                "mode", "time", "count", "robots", "leader", "takeover", "rate"
            ]
        );
        assert_eq!(
            Faults::keys_of("actuation"),
            ["disturbance", "mass_scale", "damping_scale", "margin"]
        );
        for k in Faults::KEYS {
            match k.key.split_once('.') {
                Some((table, _)) => assert!(Faults::TABLES.contains(&table)),
                None => assert!(Faults::TOP_KEYS.contains(&k.key)),
            }
        }
    }

    /// The profile sets its documented values, explicit keys override it in either order, and
    /// a bad profile is an error naming the key.
    #[test]
    fn profile_then_explicit_keys_in_any_order() {
        let field = {
            let mut f = Faults::default();
            f.set("profile", FaultValue::parse("field")).unwrap();
            f
        };
        assert_eq!(field.noise.position, 0.01);
        assert!(field.noise.margin && field.actuation.margin);
        assert_eq!(field.actuation.disturbance, 0.2);
        assert_eq!(field.actuation.mass_scale, [0.95, 1.05]);
        assert_eq!((field.messages.delay, field.messages.loss), (2, 0.1));
        assert_eq!((field.failures.count, field.failures.rate), (1, 0.02));
        field.validate().unwrap();
        assert!(!field.is_off());
        let keys = [
            ("actuation.disturbance", FaultValue::Number(0.5)),
            ("failures.time", FaultValue::Number(30.0)),
            ("noise.margin", FaultValue::Bool(false)),
        ];
        let mut before = Faults::default();
        for (k, v) in &keys {
            before.set(k, v.clone()).unwrap();
        }
        before.set("profile", FaultValue::parse("field")).unwrap();
        let mut after = Faults::default();
        after.set("profile", FaultValue::parse("field")).unwrap();
        for (k, v) in &keys {
            after.set(k, v.clone()).unwrap();
        }
        assert_eq!(before, after);
        assert_eq!(after.actuation.disturbance, 0.5);
        assert_eq!(
            (after.failures.time, after.failures.rate),
            (Some(30.0), 0.0)
        );
        assert!(!after.noise.margin && after.actuation.margin);
        after.validate().unwrap();
        let e = after.set("profile", FaultValue::parse("lab")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "faults.profile: expected \"none\" or \"field\", got the string \"lab\""
        );
        // `failures.count = 0` over the profile: no failures, in either order.
        for order in [[0, 1], [1, 0]] {
            let mut f = Faults::default();
            let steps = [
                ("profile", FaultValue::parse("field")),
                ("failures.count", FaultValue::Number(0.0)),
            ];
            for i in order {
                f.set(steps[i].0, steps[i].1.clone()).unwrap();
            }
            assert!(!f.failures.is_active(), "{order:?}");
            f.set("failures.rate", FaultValue::Number(0.05)).unwrap();
            assert_eq!(f.failures.rate, 0.05);
            f.set("profile", FaultValue::parse("field")).unwrap();
            assert_eq!((f.failures.count, f.failures.rate), (0, 0.05));
        }
        let mut f = Faults::default();
        f.set("failures.rate", FaultValue::Number(0.05)).unwrap();
        f.set("failures.count", FaultValue::Number(0.0)).unwrap();
        f.set("profile", FaultValue::parse("field")).unwrap();
        assert_eq!((f.failures.count, f.failures.rate), (0, 0.05));
        let mut none = Faults::default();
        none.set("profile", FaultValue::parse("none")).unwrap();
        assert!(none.is_off());
    }
}
