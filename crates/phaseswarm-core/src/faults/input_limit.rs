//! Input limits (`[faults.input_limit]`): `‖u‖ ≤ u_max` (an inscribed polygon) or
//! `|u_x|, |u_y| ≤ u_max`, enforced inside every robot's QP ([`crate::qp::solve_limited`]). A
//! [`super::FaultModel`] with no hook in the step: the controller solves in the limit set
//! ([`InputLimitConfig::limit_set`]).

use super::model::{FaultModel, RunSetup};
use super::value::{choice, unknown_key};
use super::{FaultKey, FaultKind, FaultValue};
use crate::config::named_choices;
use crate::qp::{DISC_SIDES, InputLimit, LimitSet, MAX_DISC_SIDES, MAX_MAGNITUDE};
use crate::validation::ValidationError;
use serde::{Deserialize, Serialize};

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

named_choices!(LimitShape { Disc => "disc", Box => "box" });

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

impl FaultModel for InputLimitConfig {
    const TABLE: &'static str = "input_limit";
    const KEYS: &'static [FaultKey] = &[
        FaultKey {
            key: "input_limit.u_max",
            kind: FaultKind::PositiveOrInf,
            unit: "N",
            meaning: "input bound; inf: no limit",
        },
        FaultKey {
            key: "input_limit.shape",
            kind: FaultKind::Name(&LimitShape::NAMES),
            unit: "-",
            meaning: "disc (inscribed polygon) or box",
        },
        FaultKey {
            key: "input_limit.sides",
            kind: FaultKind::Count,
            unit: "-",
            meaning: "sides of the disc's inscribed polygon",
        },
    ];
    type State = ();

    fn is_on(&self) -> bool {
        InputLimitConfig::is_on(self)
    }

    fn set(&mut self, key: &str, value: &FaultValue) -> Result<(), String> {
        match (key, value) {
            ("u_max", FaultValue::Number(x)) => {
                check_u_max(*x)?;
                self.u_max = *x;
            }
            ("u_max", v) => {
                return Err(format!(
                    "expected a number > 0 (or inf), got {}",
                    v.describe()
                ));
            }
            ("shape", v) => self.shape = choice(v, &LimitShape::NAMES, LimitShape::from_name)?,
            ("sides", FaultValue::Number(x)) => self.sides = check_sides(*x)?,
            ("sides", v) => return Err(format!("expected an integer, got {}", v.describe())),
            _ => return Err(unknown_key(key, Self::KEYS)),
        }
        Ok(())
    }

    /// The values one by one (the shape as a whole: [`InputLimitConfig::limit_set`]).
    fn check(&self) -> Result<(), (&'static str, String)> {
        check_u_max(self.u_max).map_err(|r| ("u_max", r))?;
        check_sides(self.sides as f64).map_err(|r| ("sides", r))?;
        Ok(())
    }

    /// No state: the limit acts inside the controller.
    fn start(&self, _run: &RunSetup<'_>) -> Option<()> {
        None
    }
}

fn check_u_max(x: f64) -> Result<(), String> {
    if x == f64::INFINITY || (1.0 / MAX_MAGNITUDE..=MAX_MAGNITUDE).contains(&x) {
        Ok(())
    } else {
        Err(format!(
            "must be a number > 0 (at most {MAX_MAGNITUDE:e}; inf: no limit), got {x}"
        ))
    }
}

fn check_sides(x: f64) -> Result<usize, String> {
    if x.fract() == 0.0 && (3.0..=MAX_DISC_SIDES as f64).contains(&x) {
        Ok(x as usize)
    } else {
        Err(format!(
            "must be an integer from 3 to {MAX_DISC_SIDES}, got {x}"
        ))
    }
}
