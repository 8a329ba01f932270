//! Model parameters: Table 1 of the paper, plus the few values our reading adds.
//!
//! One source of truth: the `params!` table below declares each parameter once, with its
//! symbol (the name used in scenario files and `--set name=value`), unit, the equation it enters,
//! its default and the range it must lie in. [`ModelParams::validate`] checks the ranges,
//! [`ModelParams::set`] sets one by name, and [`ModelParams::INFO`] lists them all.

use serde::{Deserialize, Serialize};

/// What values a parameter accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Range {
    /// Strictly greater than zero.
    Positive,
    /// Greater than or equal to zero.
    NonNegative,
    /// Between zero and one, both included.
    UnitInterval,
}

impl Range {
    fn admits(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Range::Positive => v > 0.0,
                Range::NonNegative => v >= 0.0,
                Range::UnitInterval => (0.0..=1.0).contains(&v),
            }
    }
    /// Human-readable description, for error messages.
    pub fn describe(self) -> &'static str {
        match self {
            Range::Positive => "a finite number > 0",
            Range::NonNegative => "a finite number >= 0",
            Range::UnitInterval => "a number between 0 and 1",
        }
    }
}

/// Description of one parameter, from the single table.
#[derive(Debug, Clone, Copy)]
pub struct ParamInfo {
    /// Name used in scenario files, `--set` and `summary.json` (the paper's symbol).
    pub name: &'static str,
    /// Unit (SI).
    pub unit: &'static str,
    /// Where it enters the model.
    pub equation: &'static str,
    /// Default value.
    pub default: f64,
    /// Accepted values.
    pub range: Range,
    /// One-line meaning.
    pub meaning: &'static str,
}

macro_rules! params {
    ($( $(#[doc = $doc:literal])* $field:ident : $name:literal, $unit:literal, $eq:literal, $default:expr, $range:ident, $meaning:literal; )*) => {
        /// The numeric model parameters. Defaults are Table 1 of the paper (Tc from Section 4);
        /// fields marked "our reading" are choices the paper leaves open.
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct ModelParams {
            $(
                $(#[doc = $doc])*
                #[doc = ""]
                #[doc = concat!("Symbol/name `", $name, "`, unit ", $unit, ", used in ", $eq, ". ", $meaning)]
                #[serde(rename = $name)]
                pub $field: f64,
            )*
        }

        impl Default for ModelParams {
            fn default() -> Self {
                ModelParams { $( $field: $default, )* }
            }
        }

        impl ModelParams {
            /// Every parameter, in declaration order.
            pub const INFO: &'static [ParamInfo] = &[
                $( ParamInfo { name: $name, unit: $unit, equation: $eq, default: $default, range: Range::$range, meaning: $meaning }, )*
            ];

            /// The value of the parameter called `name`, if there is one.
            pub fn get(&self, name: &str) -> Option<f64> {
                match name {
                    $( $name => Some(self.$field), )*
                    _ => None,
                }
            }

            fn slot(&mut self, name: &str) -> Option<&mut f64> {
                match name {
                    $( $name => Some(&mut self.$field), )*
                    _ => None,
                }
            }
        }
    };
}

params! {
    /// Control period Tc: the input is held constant (zero-order hold) over each period.
    control_period: "tc", "s", "Eq. 1, 11", 0.02, Positive, "Control period (Section 4).";
    /// Robot mass m.
    mass: "m", "kg", "Eq. 1, 12", 1.0, Positive, "Mass of each robot.";
    /// Viscous damping η (Table 1's k_d). Raising it slows the response to a force.
    damping: "k_d", "N s/m", "Eq. 1, 12", 20.0, Positive, "Viscosity eta (Table 1 calls it k_d).";
    /// Visible range r_v: a robot senses robots and obstacles within this distance, nothing else.
    visible_range: "r_v", "m", "Eq. 4, 8, 9", 1.5, Positive, "Visible range.";
    /// Spacing force weight k_F.
    k_f: "k_f", "N", "Eq. 4", 40.0, NonNegative, "Weight of the spacing/cohesion force f^F.";
    /// Standard (desired) distance r_c between robots: f^F vanishes there.
    standard_distance: "r_c", "m", "Eq. 4", 1.0, Positive, "Standard distance between robots.";
    /// Phase-gradient force weight k_P (the magnitude of f^P, which is normalized).
    k_p: "k_p", "N", "Eq. 9", 4.0, NonNegative, "Weight of the phase-gradient force f^P.";
    /// Obstacle force weight k_O.
    k_o: "k_o", "N", "Eq. 3", 40.0, NonNegative, "Weight of the obstacle force f^O.";
    /// Distance d_o (centre to obstacle surface) below which f^O acts.
    avoid_distance: "d_o", "m", "Eq. 3", 0.5, Positive, "Avoiding distance with obstacles.";
    /// Safety distance r_s between robot centres (the CBF keeps ‖x_ij‖ ≥ r_s).
    safety_distance: "r_s", "m", "Eq. 11", 0.8, Positive, "Safety distance between robots.";
    /// Safety distance r_so from a robot centre to an obstacle surface.
    obstacle_safety_distance: "r_so", "m", "obstacle CBF (our reading of Sec. 3)", 0.4, Positive, "Safety distance with obstacles.";
    /// CBF class-K gain γ (α(h) = γ h). Larger lets robots approach the boundary faster.
    gamma: "gamma", "1/s", "Eq. 13, 15", 4.0, Positive, "CBF constraint gain.";
    /// Common natural frequency Ω_0.
    omega_0: "omega_0", "rad/s", "Eq. 10", 0.4, NonNegative, "Common natural frequency (Table 1: 'period').";
    /// Leader's natural frequency increase Ω_L: the leader runs at Ω_0 + Ω_L.
    omega_l: "omega_l", "rad/s", "Eq. 10", 0.04, NonNegative, "Leader's natural frequency increase.";
    /// Coupling gain κ of the oscillators.
    kappa: "kappa", "1/s", "Eq. 8", 11.5, NonNegative, "Coupling intensity.";
    /// Phase-shift weight c: followers observe the leader's phase as φ_l + c|θ_li|.
    phase_shift: "c", "rad/rad", "Eq. 16", 0.3, NonNegative, "Weight of the direction effect.";
    /// Look-ahead distance along the leader's path (our reading of u_trace).
    lookahead: "lookahead", "m", "u_trace (our reading of Eq. 14)", 0.5, Positive, "Look-ahead distance of the leader's path follower.";
    /// Distance to the last waypoint below which the leader slows down linearly (our reading).
    slowdown_radius: "slowdown_radius", "m", "u_trace (our reading of Eq. 14)", 1.0, Positive, "Leader slows down within this distance of the last waypoint.";
    /// Leader speed above which its direction of movement is its velocity direction (Eq. 16).
    heading_min_speed: "heading_min_speed", "m/s", "Eq. 16 (our reading)", 1e-3, NonNegative, "Below this speed the leader's last heading is kept.";
    /// Amplitude of the seeded uniform perturbation added to followers' û in `cbf-perturb`.
    perturbation: "perturbation", "N", "cbf-perturb baseline (Sec. 3.2)", 0.5, NonNegative, "Perturbation amplitude per coordinate (cbf-perturb only).";
    /// Share of a leader–follower pair's CBF budget `L_f h + γ h` the leader takes (the paper's
    /// Eq. 13 gives each robot ½); the follower takes the rest, so the pair condition still holds.
    leader_share: "leader_share", "1", "Eq. 13 split (cbf-yield, cbf-robust)", 0.8, UnitInterval, "Leader's share of each leader-follower pair constraint (paper: 0.5).";
    /// Magnitude of the lateral yield term of a follower in the leader's path.
    k_y: "k_y", "N", "yield term (cbf-yield, cbf-robust)", 8.0, NonNegative, "Weight of the yield force of followers in front of the leader.";
    /// Half-width of the corridor in front of the leader that followers clear.
    yield_width: "yield_width", "m", "yield term (cbf-yield, cbf-robust)", 1.6, Positive, "Half-width of the leader's corridor followers step out of.";
    /// Forward component of the yield direction, relative to the lateral one.
    yield_forward: "yield_forward", "1", "yield term (cbf-yield, cbf-robust)", 0.5, NonNegative, "Forward part of the yield direction (0: purely sideways).";
    /// Distance behind the leader of the point followers' phase gradient aims at.
    queue_distance: "queue_distance", "m", "queue point (cbf-yield, cbf-robust)", 1.0, NonNegative, "Followers aim the leader's phase pull at this distance behind it.";
    /// Time a robot must be held still against its nominal input before it breaks symmetry.
    deadlock_dwell: "deadlock_dwell", "s", "deadlock detection (cbf-rhr, cbf-robust)", 2.0, Positive, "Dwell time of the deadlock detector.";
    /// How long the right-hand rotation stays on once triggered.
    deadlock_hold: "deadlock_hold", "s", "right-hand rule (cbf-rhr, cbf-robust)", 3.0, Positive, "Duration of the right-hand rotation once a deadlock is detected.";
    /// Angle the nominal input is turned clockwise (to the right) in a deadlock.
    rhr_angle: "rhr_angle", "rad", "right-hand rule (cbf-rhr, cbf-robust)", 1.2, NonNegative, "Clockwise rotation of the nominal input in a deadlock.";
    /// Speed below which a robot counts as held still.
    deadlock_speed: "deadlock_speed", "m/s", "deadlock detection (cbf-rhr, cbf-robust)", 0.02, Positive, "Speed below which a robot can be in a deadlock.";
    /// A robot is blocked when the QP keeps less than this fraction of its nominal input.
    deadlock_ratio: "deadlock_ratio", "1", "deadlock detection (cbf-rhr, cbf-robust)", 0.3, UnitInterval, "Blocked when ||u*|| < ratio * ||u_hat||.";
    /// Smallest nominal input that can be blocked.
    deadlock_min_input: "deadlock_min_input", "N", "deadlock detection (cbf-rhr, cbf-robust)", 0.5, NonNegative, "Nominal inputs below this never count as blocked.";
    /// Amplitude of the dither added to the nominal input while a deadlock response is on.
    deadlock_noise: "deadlock_noise", "N", "deadlock response (cbf-rhr, cbf-robust)", 8.0, NonNegative, "Dither per coordinate on u_hat while in a deadlock.";
    /// Followers the leader wants to see; with fewer it slows down proportionally (0: off).
    leader_wait: "leader_wait", "1", "leader pace (cbf-rhr, cbf-yield, cbf-robust)", 0.0, NonNegative, "Leader slows when it sees fewer followers than this (0: off).";
    /// Fraction by which the leader's `u_trace` drops while it sees an obstacle (0: off).
    leader_obstacle_slowdown: "leader_obstacle_slowdown", "1", "leader pace (cbf-rhr, cbf-yield, cbf-robust)", 0.0, UnitInterval, "Leader slows by this fraction while an obstacle is within r_v (0: off).";
    /// Buffer added to r_s and r_so in the robust methods' rows. Their sampled-data rows keep
    /// the distances at r_s + safety_margin without it; the buffer absorbs the rare relaxed pair
    /// row (a relaxation t* costs at most (φ₂/m)·t*, 0.18 mm per N with Table 1).
    safety_margin: "safety_margin", "m", "CBF rows (cbf-rhr, cbf-yield, cbf-robust)", 1e-3, NonNegative, "Added to r_s and r_so in the robust methods' half-planes.";
    /// Weight of a lost follower's own path following (`robust::lost_guidance`), relative to the
    /// phase-gradient pull k_P it lacks (0: off).
    lost_guidance: "lost_guidance", "1", "lost followers (cbf-rhr, cbf-yield, cbf-robust)", 1.0, NonNegative, "A follower that senses neither the leader nor a phase ahead of its own follows the mission path with this times k_P (0: off).";
    /// Weight of the path following of a follower ahead of all its guides
    /// (`robust::ahead_guidance`), relative to k_P (0: off).
    ahead_guidance: "ahead_guidance", "1", "followers ahead of the leader (cbf-rhr, cbf-yield, cbf-robust)", 1.0, NonNegative, "A follower whose guides in view (the leader, higher phases) are all behind it along the mission path follows the path with this times k_P instead of turning back to them (0: off).";
    /// Weight of the detour around a stopped neighbour (`robust::detour`), relative to k_P
    /// (0: off).
    failed_detour: "failed_detour", "1", "detour around failed robots (cbf-rhr, cbf-robust)", 1.0, NonNegative, "A blocked follower touching a failed (stopped) robot goes around it, along its boundary, until past where it was blocked (this times k_P; 0: off).";
    /// Weight of a failed (stopped) neighbour in a follower's Eq. (4) spacing sum under the
    /// robust methods (1: as any neighbour, as in the paper's methods; 0: left out).
    failed_spacing: "failed_spacing", "1", "failed robots (cbf-rhr, cbf-yield, cbf-robust)", 1.0, UnitInterval, "Weight of a failed (stopped) neighbour in a follower's spacing force, Eq. (4) (1: as any neighbour; 0: left out, which helps with stopped followers and hurts with a stopped leader; docs/robust-methods.md).";
    /// Width of the noise buffer of the robust methods under the robust noise margin, as a
    /// multiple of the distance `2 ε_x + |k₁| ε_v / γ` by which a noisy pair row can demand more
    /// than the true one (0: off). The buffer is a second, softer pair row at r_s + that width:
    /// kept when it can be, relaxed before any pair row is.
    noise_buffer: "noise_buffer", "1", "noise buffer (cbf-rhr, cbf-yield, cbf-robust, with faults.noise.margin)", 0.5, NonNegative, "Width of the soft buffer pair rows at r_s + width * (2 eps_x + |k1| eps_v / gamma) under the noise margin, relaxed before any pair row (0: off; docs/faults.md).";
    /// The largest input the robust methods apply: a QP whose solution lies beyond it is solved
    /// within it, with the obstacle rows and this bound hard and the pair rows relaxed (two
    /// nearly opposite pair rows otherwise meet only at a far vertex).
    input_bound: "input_bound", "N", "QP (cbf-rhr, cbf-yield, cbf-robust)", 40.0, Positive, "Largest input norm of the robust methods (the QP is solved within it).";
    /// Hold time of the arrive-and-stay criterion: the centre must still be within the target
    /// radius, and the swarm one connected component, this long after it first entered.
    /// Evaluation only: it does not change the dynamics.
    hold: "hold", "s", "arrive-and-stay criterion (not in the paper)", 30.0, NonNegative, "Arrive-and-stay hold time (evaluation only).";
}

/// Why a parameter could not be set or validated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No parameter has this name.
    #[error("unknown parameter `{name}` (known: {known})")]
    Unknown {
        /// The name given.
        name: String,
        /// Comma-separated list of the known names.
        known: String,
    },
    /// The value is outside the parameter's range.
    #[error("parameter `{name}` = {value} is invalid: expected {expected}")]
    OutOfRange {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The accepted range.
        expected: &'static str,
    },
    /// Two parameters are inconsistent.
    #[error("{reason}")]
    Inconsistent {
        /// The parameter reported (the one that would usually be changed).
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
}

impl ModelParams {
    /// Comma-separated list of all parameter names.
    pub fn known_names() -> String {
        Self::INFO
            .iter()
            .map(|p| p.name)
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The table entry for `name`.
    pub fn info(name: &str) -> Option<&'static ParamInfo> {
        Self::INFO.iter().find(|p| p.name == name)
    }

    /// Set the parameter called `name` to `value`, checking its range.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let info = Self::info(name).ok_or_else(|| ParamError::Unknown {
            name: name.to_string(),
            known: Self::known_names(),
        })?;
        if !info.range.admits(value) {
            return Err(ParamError::OutOfRange {
                name: info.name,
                value,
                expected: info.range.describe(),
            });
        }
        *self.slot(name).expect("name is in the table") = value;
        Ok(())
    }

    /// Check every range, and the relations between parameters the model relies on.
    pub fn validate(&self) -> Result<(), ParamError> {
        for info in Self::INFO {
            let v = self.get(info.name).expect("name is in the table");
            if !info.range.admits(v) {
                return Err(ParamError::OutOfRange {
                    name: info.name,
                    value: v,
                    expected: info.range.describe(),
                });
            }
        }
        if self.safety_distance >= self.visible_range {
            return Err(ParamError::Inconsistent {
                name: "r_s",
                reason: format!(
                    "r_s = {} must be smaller than r_v = {}: a robot must see a neighbour before it reaches the safety distance",
                    self.safety_distance, self.visible_range
                ),
            });
        }
        if self.obstacle_safety_distance >= self.visible_range {
            return Err(ParamError::Inconsistent {
                name: "r_so",
                reason: format!(
                    "r_so = {} must be smaller than r_v = {}: a robot must see an obstacle before it reaches the safety distance",
                    self.obstacle_safety_distance, self.visible_range
                ),
            });
        }
        Ok(())
    }

    /// η/m, the inverse time constant of Eq. (1).
    #[inline]
    pub(crate) fn damping_rate(&self) -> f64 {
        self.damping / self.mass
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_1() {
        let p = ModelParams::default();
        assert_eq!(
            (
                p.mass,
                p.damping,
                p.visible_range,
                p.k_f,
                p.standard_distance,
                p.k_p
            ),
            (1.0, 20.0, 1.5, 40.0, 1.0, 4.0)
        );
        assert_eq!(
            (
                p.k_o,
                p.avoid_distance,
                p.safety_distance,
                p.obstacle_safety_distance,
                p.gamma
            ),
            (40.0, 0.5, 0.8, 0.4, 4.0)
        );
        assert_eq!(
            (p.omega_0, p.omega_l, p.kappa, p.phase_shift),
            (0.4, 0.04, 11.5, 0.3)
        );
        assert_eq!(p.control_period, 0.02);
        p.validate().unwrap();
    }

    #[test]
    fn set_by_name_checks_range_and_name() {
        let mut p = ModelParams::default();
        p.set("kappa", 3.0).unwrap();
        assert_eq!(p.kappa, 3.0);
        assert_eq!(p.get("kappa"), Some(3.0));
        let e = p.set("r_s", -1.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter `r_s` = -1 is invalid: expected a finite number > 0"
        );
        let e = p.set("nope", 1.0).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("unknown parameter `nope` (known: tc, m, k_d,")
        );
        assert!(p.set("c", f64::NAN).is_err());
    }
}
