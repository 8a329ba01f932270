//! The named choices of a run: which controller ([`Method`](crate::methods::Method), defined
//! with each method's spec in [`crate::methods`]), which discretization of Eq. (1)
//! ([`Integrator`]), which reading of the obstacle CBF ([`ObstacleCbf`]), how `exp`/`atan2` are
//! computed ([`Numerics`]), and a robot's
//! [`Role`]. Each has one name in files and on the command line (`name`, `from_name`).
//!
//! (Re-exported where they used to live: `scenario::{Method, Integrator, ObstacleCbf}`,
//! `record::Role`.)

use serde::{Deserialize, Serialize};

/// `ALL` (every value, in declaration order), `NAMES` (their names), `name` (the name used in
/// files and on the command line) and `from_name` (its inverse) for a fieldless enum with one
/// name per value: every name table of the crate.
macro_rules! named_choices {
    ($ty:ident { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every value, in a stable order.
            pub const ALL: [$ty; [$(stringify!($variant)),+].len()] = [$($ty::$variant),+];
            /// The name of every value, in the order of `ALL`.
            pub const NAMES: [&'static str; [$(stringify!($variant)),+].len()] = [$($name),+];
            /// Parse a name as written by `name`.
            pub fn from_name(s: &str) -> Option<$ty> {
                $ty::ALL.into_iter().find(|m| m.name() == s)
            }
            /// The name used in files and on the command line.
            pub const fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }
    };
}
pub(crate) use named_choices;

/// Discretization of Eq. (1) over one control period with the input held.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Exact zero-order-hold solution (default).
    #[default]
    Zoh,
    /// Forward (explicit) Euler: `x' = x + Tc v`, `v' = v + Tc (u − η v)/m`.
    Euler,
}

named_choices!(Integrator { Zoh => "zoh", Euler => "euler" });

/// How the obstacle CBF measures the distance to an obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ObstacleCbf {
    /// `h_o = d + Tc ḋ − r_so` on the exact distance to the surface, `ḋ = ∇d · ẋ`; its
    /// derivative carries the curvature term only at corners and on circles (default).
    #[default]
    Surface,
    /// The cruder reading: the nearest point is treated as a fixed point, so `h_o` is Eq. (11)
    /// between the robot and a motionless point (curvature term `1/d` everywhere).
    FixedPoint,
}

named_choices!(ObstacleCbf { Surface => "surface", FixedPoint => "fixed-point" });

/// How the per-robot-step transcendental functions are computed: the spacing force's `e^{−r}`
/// (Eq. 4, once per neighbour) and the observed leader phase's `atan2` (Eq. 16, once per
/// follower that sees the leader).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Numerics {
    /// The platform maths library (`f64::exp`, `f64::atan2`): the results every golden test and
    /// study of this repository were computed with (default).
    #[default]
    Exact,
    /// [`crate::fastmath::exp`] (≤ 2 ulp from `f64::exp`) and [`crate::fastmath::atan2`]
    /// (≤ 5e-16 rad), inlined: fewer instructions, different bits (docs/fast-math.md).
    Fast,
}

named_choices!(Numerics { Exact => "exact", Fast => "fast" });

impl Numerics {
    /// `e^x` under this choice.
    #[inline]
    pub fn exp(self, x: f64) -> f64 {
        match self {
            Numerics::Exact => x.exp(),
            Numerics::Fast => crate::fastmath::exp(x),
        }
    }

    /// `atan2(y, x)` under this choice.
    #[inline]
    pub fn atan2(self, y: f64, x: f64) -> f64 {
        match self {
            Numerics::Exact => y.atan2(x),
            Numerics::Fast => crate::fastmath::atan2(y, x),
        }
    }

    /// Whether this is the default (`exact`): outputs leave the choice out then.
    pub fn is_default(&self) -> bool {
        *self == Numerics::Exact
    }
}

/// A robot's role.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// Knows the path; runs `u_trace`; natural frequency Ω_0 + Ω_L.
    Leader,
    /// Follows the phase gradient; natural frequency Ω_0.
    Follower,
}

// The names written to `trajectories.csv`.
named_choices!(Role { Leader => "leader", Follower => "follower" });

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_in_declaration_order() {
        assert_eq!(Integrator::ALL, [Integrator::Zoh, Integrator::Euler]);
        for i in Integrator::ALL {
            assert_eq!(Integrator::from_name(i.name()), Some(i));
        }
        assert_eq!(
            ObstacleCbf::ALL.map(ObstacleCbf::name),
            ["surface", "fixed-point"]
        );
        for o in ObstacleCbf::ALL {
            assert_eq!(ObstacleCbf::from_name(o.name()), Some(o));
        }
        assert_eq!(Numerics::ALL.map(Numerics::name), ["exact", "fast"]);
        assert_eq!(Numerics::from_name("fast"), Some(Numerics::Fast));
        assert_eq!(Numerics::default(), Numerics::Exact);
        assert_eq!(Numerics::Exact.exp(-0.7), (-0.7f64).exp());
        assert_eq!(Numerics::Exact.atan2(0.3, -2.0), 0.3f64.atan2(-2.0));
        assert!((Numerics::Fast.exp(-0.7) - (-0.7f64).exp()).abs() < 1e-15);
        assert!((Numerics::Fast.atan2(0.3, -2.0) - 0.3f64.atan2(-2.0)).abs() < 1e-15);
        assert_eq!(Integrator::from_name(""), None);
    }
}
