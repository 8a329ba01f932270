//! Sensing noise (`[faults.noise]`): its values ([`Noise`], [`NoiseModel`]), keys and
//! [`super::FaultModel`] (the `observe` hook), applied to one robot's [`Observation`] after
//! sensing and before deciding; optionally the robust CBF margin that keeps the true CBF rows
//! for every noise realisation within the bounds ([`crate::cbf::RobustMargin`], derived in
//! `docs/faults.md`).
//!
//!
//! - A neighbour's relative position `x_ij` and velocity `ẋ_ij` get an error per component.
//! - An obstacle's nearest surface point (relative to the robot) gets an error per component;
//!   the distance and normal the robot uses are those of the noisy point (`d̃ = ‖p̃‖`,
//!   `ñ = −p̃/d̃`, as a range sensor would give them); the curvature `1/ρ` is the true one.
//!   A robot inside an obstacle (`d ≤ 0`) keeps the true values.
//! - What is seen is chosen on the true distances (range selection uses the true `‖x_ij‖ ≤ r_v`):
//!   the sensor detects what is in range, the noise is on the measurement. So two robots see
//!   each other or neither does, as the reciprocal split of Eq. (13) needs.
//! - The order of the neighbours (the canonical order of the true observation) is kept.
//!
//! Every draw is a counter-based hash of (seed, step, observer, slot, channel) — the slot is the
//! neighbour's place in the canonical order, or the obstacle's in the observed list — so the noise
//! is independent of thread count and evaluation order, and of robot numbering (as the
//! canonical order is). Uniform: `δ (2U − 1)`; Gaussian: `σ` times a Box–Muller normal of two
//! such draws. The swarm measures (min pair distance, clearance) are taken on the true state.

use super::model::{FaultModel, RunSetup, Seen};
use super::value::{boolean, check_non_negative, choice, non_negative, unknown_key};
use super::{FaultKey, FaultKind, FaultValue};
use crate::config::named_choices;
use crate::geometry::Vec2;
use crate::hash::splitmix64 as mix;
use crate::observation::Observation;
use serde::{Deserialize, Serialize};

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

// In the documented order.
named_choices!(NoiseModel { None => "none", Uniform => "uniform", Gaussian => "gaussian" });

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
    pub(crate) fn margin_bounds(&self) -> Option<NoiseBounds> {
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

impl FaultModel for Noise {
    const TABLE: &'static str = "noise";
    const KEYS: &'static [FaultKey] = &[
        FaultKey {
            key: "noise.model",
            kind: FaultKind::Name(&NoiseModel::NAMES),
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
    ];
    type State = ();

    fn is_on(&self) -> bool {
        Noise::is_on(self)
    }

    fn set(&mut self, key: &str, value: &FaultValue) -> Result<(), String> {
        match key {
            "model" => self.model = choice(value, &NoiseModel::NAMES, NoiseModel::from_name)?,
            "position" => self.position = non_negative(value)?,
            "velocity" => self.velocity = non_negative(value)?,
            "obstacle" => self.obstacle = non_negative(value)?,
            "margin" => self.margin = boolean(value)?,
            _ => return Err(unknown_key(key, Self::KEYS)),
        }
        Ok(())
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        check_non_negative(self.position).map_err(|r| ("position", r))?;
        check_non_negative(self.velocity).map_err(|r| ("velocity", r))?;
        check_non_negative(self.obstacle).map_err(|r| ("obstacle", r))
    }

    /// Stateless: the draws are a function of (seed, step, observer, slot, channel).
    fn start(&self, _run: &RunSetup<'_>) -> Option<()> {
        Noise::is_on(self).then_some(())
    }

    fn observe(&self, _state: &(), seen: &mut Seen<'_>) {
        self.apply(seen.at.seed, seen.at.step, seen.robot, seen.observation);
    }
}

/// A salt that keeps these draws apart from every other use of the seed.
const SALT: u64 = 0x6e6f_6973_655f_7365;

/// Channels of a draw.
const POSITION: u64 = 0;
const VELOCITY: u64 = 2;
const OBSTACLE: u64 = 4;
/// Obstacle slots are counted from here, apart from neighbour slots.
const OBSTACLE_SLOTS: u64 = 1 << 40;

/// A uniform draw in `[0, 1)` for (seed, step, observer, slot, channel).
#[inline]
pub(crate) fn uniform01(seed: u64, step: usize, observer: usize, slot: u64, channel: u64) -> f64 {
    let h = mix(seed ^ SALT)
        ^ mix((step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x1)
        ^ mix((observer as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F) ^ 0x2)
        ^ mix(slot.wrapping_mul(0x1656_67B1_9E37_79F9) ^ 0x3);
    (mix(h.wrapping_add(channel)) >> 11) as f64 / (1u64 << 53) as f64
}

/// The two-component error of (slot, channel pair starting at `channel`) with scale `s`.
#[inline]
fn error(model: NoiseModel, s: f64, key: (u64, usize, usize), slot: u64, channel: u64) -> Vec2 {
    let (seed, step, observer) = key;
    let u = |c: u64| uniform01(seed, step, observer, slot, c);
    match model {
        NoiseModel::None => Vec2::ZERO,
        NoiseModel::Uniform => Vec2::new(
            s * (2.0 * u(channel) - 1.0),
            s * (2.0 * u(channel + 1) - 1.0),
        ),
        NoiseModel::Gaussian => {
            // Box–Muller: two normals from two uniforms (1 − U in (0, 1] keeps ln finite).
            let r = (-2.0 * (1.0 - u(channel)).ln()).sqrt();
            let (sin, cos) = (std::f64::consts::TAU * u(channel + 1)).sin_cos();
            Vec2::new(s * r * cos, s * r * sin)
        }
    }
}

impl Noise {
    /// Add this noise to `obs`, robot `observer`'s observation at `step` of a run seeded `seed`.
    /// Does nothing (and draws nothing) when the noise is off.
    #[inline]
    pub fn apply(&self, seed: u64, step: usize, observer: usize, obs: &mut Observation) {
        if self.is_on() {
            self.apply_on(seed, step, observer, obs);
        }
    }

    /// [`Noise::apply`] when the noise is on (out of line: a run without noise, the common
    /// case, pays only the test).
    #[inline(never)]
    fn apply_on(&self, seed: u64, step: usize, observer: usize, obs: &mut Observation) {
        let key = (seed, step, observer);
        let m = self.model;
        for (k, nb) in obs.neighbors.iter_mut().enumerate() {
            let slot = k as u64;
            if self.position > 0.0 {
                let q = nb.rel_position + error(m, self.position, key, slot, POSITION);
                // A noisy relative position of zero length has no direction: keep the true one
                // (only possible when the noise is as large as the distance).
                if q.norm_sq() > 0.0 {
                    nb.rel_position = q;
                }
            }
            if self.velocity > 0.0 {
                nb.rel_velocity += error(m, self.velocity, key, slot, VELOCITY);
            }
        }
        if self.obstacle > 0.0 {
            for (k, o) in obs.obstacles.iter_mut().enumerate() {
                let slot = OBSTACLE_SLOTS + k as u64;
                let e = error(m, self.obstacle, key, slot, OBSTACLE);
                let p = o.rel_point + e;
                let d = p.norm();
                if o.distance > 0.0 && d > 0.0 {
                    o.rel_point = p;
                    o.distance = d;
                    o.normal = -p / d;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Role;
    use crate::observation::{NeighborObs, ObstacleObs};

    fn observation() -> Observation {
        let nb = |x: f64, y: f64| NeighborObs {
            rel_position: Vec2::new(x, y),
            rel_velocity: Vec2::new(0.1, -0.2),
            phase: 0.0,
            role: Role::Follower,
        };
        Observation {
            neighbors: vec![nb(1.0, 0.0), nb(-0.5, 0.9)],
            obstacles: vec![ObstacleObs {
                rel_point: Vec2::new(0.0, -0.7),
                distance: 0.7,
                normal: Vec2::new(0.0, 1.0),
                inv_rho: 0.0,
            }],
            leader_heading: None,
            failed: Vec::new(),
        }
    }

    fn noise(model: NoiseModel) -> Noise {
        Noise {
            model,
            position: 0.05,
            velocity: 0.03,
            obstacle: 0.02,
            margin: false,
        }
    }

    #[test]
    fn off_changes_nothing() {
        let mut o = observation();
        Noise::default().apply(1, 2, 3, &mut o);
        assert_eq!(o, observation());
        let mut n = noise(NoiseModel::None);
        n.apply(1, 2, 3, &mut o);
        assert_eq!(o, observation());
        n = noise(NoiseModel::Uniform);
        n.position = 0.0;
        n.velocity = 0.0;
        n.obstacle = 0.0;
        n.apply(1, 2, 3, &mut o);
        assert_eq!(o, observation());
    }

    #[test]
    fn uniform_stays_within_bounds_and_is_deterministic() {
        let n = noise(NoiseModel::Uniform);
        let base = observation();
        let mut seen_x = (f64::INFINITY, f64::NEG_INFINITY);
        for step in 0..2000 {
            let mut o = base.clone();
            n.apply(7, step, 4, &mut o);
            let mut again = base.clone();
            n.apply(7, step, 4, &mut again);
            assert_eq!(o, again);
            for (a, b) in o.neighbors.iter().zip(&base.neighbors) {
                let e = a.rel_position - b.rel_position;
                let f = a.rel_velocity - b.rel_velocity;
                assert!(e.x.abs() <= 0.05 && e.y.abs() <= 0.05);
                assert!(f.x.abs() <= 0.03 && f.y.abs() <= 0.03);
                seen_x = (seen_x.0.min(e.x), seen_x.1.max(e.x));
            }
            let (a, b) = (o.obstacles[0], base.obstacles[0]);
            let e = a.rel_point - b.rel_point;
            assert!(e.x.abs() <= 0.02 && e.y.abs() <= 0.02);
            assert!((a.distance - a.rel_point.norm()).abs() < 1e-15);
            assert!((a.normal + a.rel_point / a.distance).norm() < 1e-15);
        }
        // The draws fill the interval.
        assert!(seen_x.0 < -0.049 && seen_x.1 > 0.049, "{seen_x:?}");
    }

    #[test]
    fn draws_differ_by_step_observer_and_slot() {
        let n = noise(NoiseModel::Uniform);
        let at = |seed, step, obs| {
            let mut o = observation();
            n.apply(seed, step, obs, &mut o);
            o
        };
        let a = at(1, 5, 3);
        assert_ne!(a, at(2, 5, 3));
        assert_ne!(a, at(1, 6, 3));
        assert_ne!(a, at(1, 5, 4));
        let e0 = a.neighbors[0].rel_position - Vec2::new(1.0, 0.0);
        let e1 = a.neighbors[1].rel_position - Vec2::new(-0.5, 0.9);
        assert_ne!(e0, e1);
    }

    #[test]
    fn gaussian_has_the_stated_sigma() {
        let n = noise(NoiseModel::Gaussian);
        let (mut sum, mut sum_sq, mut count) = (0.0, 0.0, 0.0);
        for step in 0..20_000 {
            let mut o = observation();
            n.apply(3, step, 0, &mut o);
            let e = o.neighbors[0].rel_position - Vec2::new(1.0, 0.0);
            for c in [e.x, e.y] {
                sum += c;
                sum_sq += c * c;
                count += 1.0;
            }
        }
        let mean = sum / count;
        let sd = (sum_sq / count - mean * mean).sqrt();
        assert!(mean.abs() < 0.002, "{mean}");
        assert!((sd - 0.05).abs() < 0.002, "{sd}");
    }
}
