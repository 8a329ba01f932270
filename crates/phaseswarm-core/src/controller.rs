//! One robot's decision: a pure function of its own state, its observation and the parameters.
//!
//! This is the API a real robot would run: fill an [`crate::sense::Observation`]
//! from its sensors, call [`Controller::decide`], apply `input` for one control period and
//! advance its phase by `Tc · phase_rate`.

use crate::cbf;
use crate::forces;
use crate::geometry::Vec2;
use crate::oscillator;
use crate::params::ModelParams;
use crate::path::PathFollower;
use crate::qp::{self, HalfPlane};
use crate::record::{QpTag, Role};
use crate::scenario::{Method, ObstacleCbf};
use crate::sense::Observation;

/// What a robot knows about itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OwnState {
    /// Position (m). Only the leader uses it (to follow its path); followers act on relative
    /// observations alone.
    pub position: Vec2,
    /// Velocity (m/s).
    pub velocity: Vec2,
    /// Own phase φ_i (rad).
    pub phase: f64,
    /// Leader or follower.
    pub role: Role,
    /// The leader's progress along its path (m); unused by followers.
    pub progress: f64,
}

/// A robot's decision for one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Input u_i to hold over the period (N).
    pub input: Vec2,
    /// Nominal input û_i (Eq. 14), or Eq. (2)'s sum for `forces` (N).
    pub nominal: Vec2,
    /// φ̇_i of Eq. (8) (rad/s).
    pub phase_rate: f64,
    /// QP outcome.
    pub qp: QpTag,
    /// The QP's uniform relaxation t* (0 unless relaxed).
    pub relaxation: f64,
    /// The leader's updated path progress (m); the input progress for followers.
    pub progress: f64,
}

/// The controller every robot runs, configured once.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    /// Model parameters.
    pub params: ModelParams,
    /// Method.
    pub method: Method,
    /// Reading of the obstacle CBF.
    pub obstacle_cbf: ObstacleCbf,
    /// The leader's path follower (`u_trace`).
    pub leader_path: PathFollower,
}

impl Controller {
    /// Decide from `own` state and observation `obs`. `perturbation` is added to a follower's û
    /// (method `cbf-perturb`; pass zero otherwise). `rows` is scratch space for the CBF
    /// half-planes, reused across calls; it holds the rows of this decision afterwards.
    pub fn decide(
        &self,
        own: &OwnState,
        obs: &Observation,
        perturbation: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        let p = &self.params;
        let omega = oscillator::natural_frequency(own.role, p);
        let phase_rate = oscillator::phase_rate(own.phase, omega, p.kappa, &obs.neighbors);
        let (trace, progress) = match own.role {
            Role::Leader => {
                let t = self
                    .leader_path
                    .trace(own.position, own.progress, p.damping);
                (t.force, t.progress)
            }
            Role::Follower => (Vec2::ZERO, own.progress),
        };
        rows.clear();
        if !self.method.uses_cbf() {
            // Eq. (2): the virtual forces applied directly.
            let f_o = forces::obstacle_force(&obs.obstacles, p);
            let nominal = match own.role {
                Role::Leader => trace + f_o,
                Role::Follower => {
                    f_o + forces::spacing_force(&obs.neighbors, p)
                        + forces::phase_gradient_force(own.phase, &obs.neighbors, p)
                }
            };
            return Decision {
                input: nominal,
                nominal,
                phase_rate,
                qp: QpTag::None,
                relaxation: 0.0,
                progress,
            };
        }
        // Eq. (14): the nominal input.
        let nominal = match own.role {
            Role::Leader => trace,
            Role::Follower => {
                forces::phase_gradient_force(own.phase, &obs.neighbors, p)
                    + forces::spacing_force(&obs.neighbors, p)
                    + perturbation
            }
        };
        // Eq. (13) per neighbour and the obstacle CBF per observed obstacle.
        rows.extend(obs.neighbors.iter().map(|nb| cbf::robot_half_plane(nb, p)));
        rows.extend(
            obs.obstacles
                .iter()
                .map(|o| cbf::obstacle_half_plane(o, own.velocity, p, self.obstacle_cbf)),
        );
        // Eq. (15).
        let sol = qp::solve(nominal, rows);
        Decision {
            input: sol.u,
            nominal,
            phase_rate,
            qp: sol.status.into(),
            relaxation: sol.relaxation,
            progress,
        }
    }
}
