//! Actuation error (`[faults.actuation]`): the plant a robot's input drives is not the model
//! its controller uses.
//!
//! - **Disturbance**: every period, every running robot's held input gets `d = (d_x, d_y)`,
//!   each component uniform in `[−D, D]` (`disturbance = D`, N), drawn from a counter-based hash
//!   of (seed, step, robot, channel); a failed robot's motors are off and get none.
//! - **Mass and damping**: robot `i`'s true `m'_i = s_m,i · m` and `η'_i = s_η,i · η`, with
//!   `m`, `η` the values the controller uses (Table 1). `mass_scale` and `damping_scale` are
//!   either one value (every robot the same) or a range `[lo, hi]`, and then each robot's scale
//!   is drawn once, uniform in the range, from a hash of (seed, robot, channel). Default 1.
//! - Each robot is integrated exactly over the period (zero-order hold, or the scenario's
//!   integrator) with its own `m'`, `η'` and the input `u + d`.
//!
//! The controller knows only the bounds (mission data): `D`, `[s_m⁻, s_m⁺]`, `[s_η⁻, s_η⁺]`.
//! With `margin = true` it lowers every CBF row by [`ActuationBounds::row_margin`] (derivation
//! in `docs/faults.md`): then every input the margined row admits keeps the row's CBF condition
//! under the true plant, for every disturbance and scales within the bounds.
//!
//! The draws are independent of thread count and evaluation order (counter-based), and of the
//! order robots are decided in; off (no disturbance, both scales 1) draws nothing.

use super::model::{FaultModel, RunSetup};
use super::value::{boolean, non_negative, unknown_key};
use super::{FaultKey, FaultKind, FaultValue};
use crate::config::Integrator;
use crate::dynamics::Discretization;
use crate::geometry::Vec2;
use crate::hash::splitmix64 as mix;
use crate::params::ModelParams;
use crate::qp::HalfPlane;
use serde::{Deserialize, Serialize};

/// A salt that keeps these draws apart from every other use of the seed.
const SALT: u64 = 0x6163_7475_6174_696f;
/// Channels of the per-robot draws.
const MASS: u64 = 0;
const DAMPING: u64 = 1;
/// Channels of the per-step disturbance (x, y).
const DIST_X: u64 = 2;
const DIST_Y: u64 = 3;

/// The largest scale accepted (and `1/MAX_SCALE` the smallest).
pub(crate) const MAX_SCALE: f64 = 100.0;

/// Actuation error (`[faults.actuation]`); [`Default`] is off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Actuation {
    /// `D` (N): each component of the disturbance added to the input is uniform in `[−D, D]`.
    pub disturbance: f64,
    /// `[s_m⁻, s_m⁺]`: the true mass over the model's, per robot uniform in the range (one value:
    /// `lo = hi`).
    pub mass_scale: [f64; 2],
    /// `[s_η⁻, s_η⁺]`: the true damping over the model's, likewise.
    pub damping_scale: [f64; 2],
    /// The robust CBF margin for these bounds.
    pub margin: bool,
}

impl Default for Actuation {
    fn default() -> Self {
        Actuation {
            disturbance: 0.0,
            mass_scale: [1.0, 1.0],
            damping_scale: [1.0, 1.0],
            margin: false,
        }
    }
}

/// A scale from a fault value: a number `s` (`[s, s]`) or a list `[lo, hi]`.
fn scale(value: &FaultValue) -> Result<[f64; 2], String> {
    let r = match value {
        FaultValue::Number(x) => [*x, *x],
        FaultValue::List(xs) if xs.len() == 2 => [xs[0], xs[1]],
        FaultValue::List(xs) => {
            return Err(format!(
                "expected a number or a range [lo, hi], got a list of {} numbers",
                xs.len()
            ));
        }
        FaultValue::Text(t) => {
            // `--set faults.actuation.mass_scale=[0.9,1.1]` arrives as text.
            let inner = t.trim().strip_prefix('[').and_then(|t| t.strip_suffix(']'));
            let parts: Option<Vec<f64>> = inner.and_then(|t| {
                t.split(',')
                    .map(|x| x.trim().parse::<f64>())
                    .collect::<Result<Vec<_>, _>>()
                    .ok()
            });
            match parts.as_deref() {
                Some([lo, hi]) => [*lo, *hi],
                _ => {
                    return Err(format!(
                        "expected a number or a range [lo, hi], got {}",
                        value.describe()
                    ));
                }
            }
        }
        v => {
            return Err(format!(
                "expected a number or a range [lo, hi], got {}",
                v.describe()
            ));
        }
    };
    check_scale(r)?;
    Ok(r)
}

fn check_scale(r: [f64; 2]) -> Result<(), String> {
    let ok = |x: f64| x.is_finite() && (1.0 / MAX_SCALE..=MAX_SCALE).contains(&x);
    if !(ok(r[0]) && ok(r[1])) {
        return Err(format!(
            "scales must be numbers from {} to {MAX_SCALE}, got [{}, {}]",
            1.0 / MAX_SCALE,
            r[0],
            r[1]
        ));
    }
    if r[0] > r[1] {
        return Err(format!(
            "a range [lo, hi] needs lo <= hi, got [{}, {}]",
            r[0], r[1]
        ));
    }
    Ok(())
}

impl Actuation {
    /// Whether the plant differs from the model (a disturbance or a scale other than 1).
    pub fn is_on(&self) -> bool {
        self.disturbance > 0.0 || self.mass_scale != [1.0, 1.0] || self.damping_scale != [1.0, 1.0]
    }

    /// The bounds the robust margin assumes (`None` when off or without `margin`).
    pub(crate) fn margin_bounds(&self) -> Option<ActuationBounds> {
        (self.margin && self.is_on()).then_some(ActuationBounds {
            disturbance: self.disturbance,
            mass: self.mass_scale,
            damping: self.damping_scale,
        })
    }

    /// Check every value; the error is (key, reason).
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.disturbance.is_finite() && self.disturbance >= 0.0) {
            return Err((
                "disturbance",
                format!("must be a finite number >= 0, got {}", self.disturbance),
            ));
        }
        check_scale(self.mass_scale).map_err(|r| ("mass_scale", r))?;
        check_scale(self.damping_scale).map_err(|r| ("damping_scale", r))?;
        Ok(())
    }

    /// Robot `robot`'s true (mass, damping) scales in a run seeded `seed`.
    pub fn scales(&self, seed: u64, robot: usize) -> (f64, f64) {
        let pick = |r: [f64; 2], channel: u64| {
            if r[0] == r[1] {
                r[0]
            } else {
                r[0] + (r[1] - r[0]) * uniform01(seed, 0, robot, channel)
            }
        };
        (
            pick(self.mass_scale, MASS),
            pick(self.damping_scale, DAMPING),
        )
    }

    /// The disturbance on robot `robot`'s input in step `step`.
    pub(crate) fn disturbance_at(&self, seed: u64, step: usize, robot: usize) -> Vec2 {
        let d = self.disturbance;
        if d == 0.0 {
            return Vec2::ZERO;
        }
        let u = |c: u64| uniform01(seed, step as u64 + 1, robot, c);
        Vec2::new(d * (2.0 * u(DIST_X) - 1.0), d * (2.0 * u(DIST_Y) - 1.0))
    }
}

/// A uniform draw in `[0, 1)` for (seed, counter, robot, channel).
#[inline]
fn uniform01(seed: u64, counter: u64, robot: usize, channel: u64) -> f64 {
    let h = mix(seed ^ SALT)
        ^ mix(counter.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x11)
        ^ mix((robot as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F) ^ 0x12);
    (mix(h.wrapping_add(channel)) >> 11) as f64 / (1u64 << 53) as f64
}

/// The bounds of the actuation error a controller makes its CBF rows robust to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuationBounds {
    /// `D` (N), per component of the disturbance.
    pub disturbance: f64,
    /// `[s_m⁻, s_m⁺]`.
    pub mass: [f64; 2],
    /// `[s_η⁻, s_η⁺]`.
    pub damping: [f64; 2],
}

impl ActuationBounds {
    /// The amount to lower the offset `row.b` of a row `a·u ≤ b` whose `a = c e` (`c = ‖a‖`,
    /// `e` a unit vector; the CBF condition reads `c e·(model acceleration + η v/m)·m ≤ b`, as every
    /// pair and obstacle row here does), for a robot with velocity `v` and model damping `η`:
    /// ```text
    ///   max over (s_m, s_η) ∈ {s_m⁻, s_m⁺} × {s_η⁻, s_η⁺} of [(1 − s_m) b + c η (s_m − s_η) e·v]
    ///     + c D ‖e‖₁.
    /// ```
    /// Then `a·u ≤ b − margin` implies `a·u_eff ≤ b` for the effective input
    /// `u_eff = (u + d)/s_m + η (1 − s_η/s_m) v` that drives the model to the true plant's
    /// acceleration, for every admissible `d`, `s_m`, `s_η` (exactly: the margin is the supremum).
    pub fn row_margin(&self, row: &HalfPlane, v: Vec2, eta: f64) -> f64 {
        let c = row.a.norm();
        if c == 0.0 || !c.is_finite() {
            return 0.0;
        }
        let e = row.a / c;
        let ev = e.dot(v);
        let mut worst = f64::NEG_INFINITY;
        for s_m in self.mass {
            for s_eta in self.damping {
                worst = worst.max((1.0 - s_m) * row.b + c * eta * (s_m - s_eta) * ev);
            }
        }
        worst + c * self.disturbance * (e.x.abs() + e.y.abs())
    }

    /// A stopped (failed) neighbour coasts under its own true `m'`, `η'` (no input, no
    /// disturbance), which the model's pair row takes as `u_j = 0`. The amount to lower the
    /// full-share row `a·u ≤ b` (`a = c n`, `n` towards the neighbour) so it covers that:
    /// `c η sup (s_η/s_m − 1) n·v_j` over the scale ranges and over `n·v_j ∈ [lo, hi]` (the
    /// neighbour's velocity along `n`, an interval under sensing noise).
    pub fn stopped_neighbor_margin(&self, c: f64, eta: f64, nv_j: [f64; 2]) -> f64 {
        let k_hi = self.damping[1] / self.mass[0] - 1.0;
        let k_lo = self.damping[0] / self.mass[1] - 1.0;
        let g = |x: f64| (k_hi * x).max(k_lo * x);
        c * eta * g(nv_j[0]).max(g(nv_j[1]))
    }

    /// A bound on `‖u_eff‖` for an input with `‖u‖ ≤ u_norm` of a robot with speed `speed`:
    /// `(u_norm + √2 D)/s_m⁻ + η max|1 − s_η/s_m| speed` (what the noise margin's input bound
    /// `U` must cover when both margins are on).
    pub fn effective_input_bound(&self, u_norm: f64, speed: f64, eta: f64) -> f64 {
        let ratio = (1.0 - self.damping[0] / self.mass[1])
            .abs()
            .max((1.0 - self.damping[1] / self.mass[0]).abs());
        (u_norm + std::f64::consts::SQRT_2 * self.disturbance) / self.mass[0] + eta * ratio * speed
    }
}

/// The true plant of a run with actuation error: each robot's own discretization and the
/// disturbance, applied where robots are integrated.
#[derive(Debug, Clone)]
pub struct Plant {
    actuation: Actuation,
    seed: u64,
    /// Each robot's discretization of Eq. (1) with its true `m'`, `η'`; empty when both scales
    /// are 1 (every robot uses the model's).
    robots: Vec<Discretization>,
}

impl Plant {
    /// The plant of `n` robots under `actuation` (`None` when off: the model is the plant).
    pub fn new(
        actuation: &Actuation,
        seed: u64,
        n: usize,
        params: &ModelParams,
        integrator: Integrator,
    ) -> Option<Plant> {
        if !actuation.is_on() {
            return None;
        }
        let scaled = actuation.mass_scale != [1.0, 1.0] || actuation.damping_scale != [1.0, 1.0];
        let robots = if scaled {
            (0..n)
                .map(|i| {
                    let (s_m, s_eta) = actuation.scales(seed, i);
                    let p = ModelParams {
                        mass: params.mass * s_m,
                        damping: params.damping * s_eta,
                        ..*params
                    };
                    Discretization::new(&p, integrator)
                })
                .collect()
        } else {
            Vec::new()
        };
        Some(Plant {
            actuation: *actuation,
            seed,
            robots,
        })
    }

    /// Robot `robot`'s state after step `step` with the decided input `input`, from `x`, `v`;
    /// `model` is the model's discretization (used when the scales are 1). `motors_off`: a
    /// failed robot applies no input, so no disturbance either.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &self,
        model: &Discretization,
        step: usize,
        robot: usize,
        x: Vec2,
        v: Vec2,
        mut input: Vec2,
        motors_off: bool,
    ) -> (Vec2, Vec2) {
        let disc = self.robots.get(robot).unwrap_or(model);
        if !motors_off {
            self.actuation.actuate(self, step, robot, &mut input);
        }
        disc.step(x, v, input)
    }
}

impl FaultModel for Actuation {
    const TABLE: &'static str = "actuation";
    const KEYS: &'static [FaultKey] = &[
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
    ];
    /// The true plant (each robot's discretization).
    type State = Plant;

    fn is_on(&self) -> bool {
        Actuation::is_on(self)
    }

    fn set(&mut self, key: &str, value: &FaultValue) -> Result<(), String> {
        match key {
            "disturbance" => self.disturbance = non_negative(value)?,
            "mass_scale" => self.mass_scale = scale(value)?,
            "damping_scale" => self.damping_scale = scale(value)?,
            "margin" => self.margin = boolean(value)?,
            _ => return Err(unknown_key(key, Self::KEYS)),
        }
        Ok(())
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        Actuation::check(self)
    }

    fn start(&self, run: &RunSetup<'_>) -> Option<Plant> {
        Plant::new(self, run.seed, run.robots, run.params, run.integrator)
    }

    /// The disturbance of (step, robot) added to the input.
    #[inline]
    fn actuate(&self, plant: &Plant, step: usize, robot: usize, input: &mut Vec2) {
        *input += self.disturbance_at(plant.seed, step, robot);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_parse_and_check() {
        let mut a = Actuation::default();
        assert!(!a.is_on() && a.margin_bounds().is_none());
        a.set("disturbance", &FaultValue::Number(0.5)).unwrap();
        a.set("mass_scale", &FaultValue::List(vec![0.9, 1.1]))
            .unwrap();
        a.set("damping_scale", &FaultValue::Number(1.2)).unwrap();
        a.set("margin", &FaultValue::Bool(true)).unwrap();
        assert_eq!(a.mass_scale, [0.9, 1.1]);
        assert_eq!(a.damping_scale, [1.2, 1.2]);
        assert!(a.is_on() && a.margin_bounds().is_some());
        a.set("mass_scale", &FaultValue::parse("[0.95, 1.05]"))
            .unwrap();
        assert_eq!(a.mass_scale, [0.95, 1.05]);
        for bad in [
            FaultValue::List(vec![1.1, 0.9]),
            FaultValue::List(vec![1.0]),
            FaultValue::Number(0.0),
            FaultValue::Number(f64::NAN),
            FaultValue::Text("heavy".into()),
            FaultValue::parse("[1, x]"),
        ] {
            assert!(a.set("mass_scale", &bad).is_err(), "{bad:?}");
        }
        assert!(a.set("disturbance", &FaultValue::Number(-1.0)).is_err());
        assert!(a.set("margin", &FaultValue::Number(1.0)).is_err());
        a.check().unwrap();
        a.disturbance = f64::INFINITY;
        assert_eq!(a.check().unwrap_err().0, "disturbance");
    }

    /// Draws stay within the bounds, cover them, and depend only on (seed, step, robot).
    #[test]
    fn draws_are_bounded_and_keyed() {
        let a = Actuation {
            disturbance: 0.5,
            mass_scale: [0.9, 1.1],
            damping_scale: [0.8, 1.0],
            margin: false,
        };
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..2000 {
            let (s_m, s_e) = a.scales(7, i);
            assert!((0.9..=1.1).contains(&s_m) && (0.8..=1.0).contains(&s_e));
            let d = a.disturbance_at(7, i * 3, i % 17);
            assert!(d.x.abs() <= 0.5 && d.y.abs() <= 0.5);
            lo = lo.min(d.x);
            hi = hi.max(d.x);
            assert_eq!(d, a.disturbance_at(7, i * 3, i % 17));
        }
        assert!(lo < -0.49 && hi > 0.49);
        assert_ne!(a.disturbance_at(7, 1, 2), a.disturbance_at(8, 1, 2));
        assert_ne!(a.disturbance_at(7, 1, 2), a.disturbance_at(7, 2, 2));
        assert_ne!(a.scales(7, 1), a.scales(7, 2));
    }
}
