//! The named choices of a run: which controller ([`Method`]), which discretization of Eq. (1)
//! ([`Integrator`]), which reading of the obstacle CBF ([`ObstacleCbf`]), and a robot's
//! [`Role`]. Each has one name in files and on the command line (`name`, `from_name`).
//!
//! (Re-exported where they used to live: `scenario::{Method, Integrator, ObstacleCbf}`,
//! `record::Role`.)

use serde::{Deserialize, Serialize};

/// Which controller every robot runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Eq. (2) applied directly: leader `u_trace + f^O`, followers `f^O + f^F + f^P`. No CBF,
    /// no phase shift.
    Forces,
    /// Eq. (14)–(15): nominal input inside the CBF half-planes (robots and obstacles). No shift.
    Cbf,
    /// `cbf` plus the asymmetric phase shift of Eq. (16): the paper's method.
    CbfCos,
    /// `cbf` plus a seeded uniform perturbation of amplitude `perturbation` on each
    /// follower's û, the baseline Section 3.2 argues against.
    CbfPerturb,
    /// Not in the paper (issue 8): `cbf-cos` plus on-demand symmetry breaking — a robot whose
    /// QP has held it still against a large nominal input for `deadlock_dwell` seconds turns its
    /// nominal input right by `rhr_angle` for `deadlock_hold` seconds (a right-hand rule),
    /// before the QP. See `crate::robust` and docs/robust-methods.md.
    CbfRhr,
    /// Not in the paper (issue 8): `cbf-cos` plus leader priority in the pair constraints
    /// (`leader_share`), a lateral yield term for followers in the leader's path (`k_y`) and a
    /// phase gradient that points followers at a point behind the leader (`queue_distance`).
    CbfYield,
    /// Not in the paper (issue 8): `cbf-yield` and `cbf-rhr` together.
    CbfRobust,
}

impl Method {
    /// All methods, in a stable order.
    pub const ALL: [Method; 7] = [
        Method::Forces,
        Method::Cbf,
        Method::CbfCos,
        Method::CbfPerturb,
        Method::CbfRhr,
        Method::CbfYield,
        Method::CbfRobust,
    ];

    /// The name used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Method::Forces => "forces",
            Method::Cbf => "cbf",
            Method::CbfCos => "cbf-cos",
            Method::CbfPerturb => "cbf-perturb",
            Method::CbfRhr => "cbf-rhr",
            Method::CbfYield => "cbf-yield",
            Method::CbfRobust => "cbf-robust",
        }
    }
    /// Parse a name as written by [`Method::name`].
    pub fn from_name(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == s)
    }
    /// Whether the QP of Eq. (15) is solved.
    pub fn uses_cbf(self) -> bool {
        !matches!(self, Method::Forces)
    }
    /// Whether followers see the leader's phase shifted by Eq. (16).
    pub fn uses_phase_shift(self) -> bool {
        matches!(
            self,
            Method::CbfCos | Method::CbfRhr | Method::CbfYield | Method::CbfRobust
        )
    }
    /// Whether robots break deadlocks by the right-hand rule (`crate::robust`).
    pub fn uses_symmetry_breaking(self) -> bool {
        matches!(self, Method::CbfRhr | Method::CbfRobust)
    }
    /// Whether the leader has priority and followers yield to it (`crate::robust`).
    pub fn uses_leader_priority(self) -> bool {
        matches!(self, Method::CbfYield | Method::CbfRobust)
    }
    /// Whether the method is one of the paper's (`forces`, `cbf`, `cbf-cos`, `cbf-perturb`).
    pub fn is_paper_method(self) -> bool {
        matches!(
            self,
            Method::Forces | Method::Cbf | Method::CbfCos | Method::CbfPerturb
        )
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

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

impl Integrator {
    /// All integrators.
    pub const ALL: [Integrator; 2] = [Integrator::Zoh, Integrator::Euler];
    /// Parse a name as written by [`Integrator::name`].
    pub fn from_name(s: &str) -> Option<Integrator> {
        Integrator::ALL.into_iter().find(|m| m.name() == s)
    }
    /// The name used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Integrator::Zoh => "zoh",
            Integrator::Euler => "euler",
        }
    }
}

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

impl ObstacleCbf {
    /// All readings.
    pub const ALL: [ObstacleCbf; 2] = [ObstacleCbf::Surface, ObstacleCbf::FixedPoint];
    /// Parse a name as written by [`ObstacleCbf::name`].
    pub fn from_name(s: &str) -> Option<ObstacleCbf> {
        ObstacleCbf::ALL.into_iter().find(|m| m.name() == s)
    }
    /// The name used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            ObstacleCbf::Surface => "surface",
            ObstacleCbf::FixedPoint => "fixed-point",
        }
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

impl Role {
    /// The name written to `trajectories.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Role::Leader => "leader",
            Role::Follower => "follower",
        }
    }
}
