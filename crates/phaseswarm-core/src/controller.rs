//! One robot's decision: a pure function of its own state, its observation and the parameters.
//!
//! This is the API a real robot would run: fill an [`crate::sense::Observation`]
//! from its sensors, call [`Controller::decide`], apply `input` for one control period and
//! advance its phase by `Tc · phase_rate`.

use crate::cbf;
use crate::config::{Method, ObstacleCbf, Role};
use crate::forces;
use crate::geometry::Vec2;
use crate::observation::Observation;
use crate::oscillator;
use crate::params::ModelParams;
use crate::path::PathFollower;
use crate::qp::{self, HalfPlane};
use crate::record::QpTag;
use crate::robust::{self, Memory};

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
    /// What the robot remembers from earlier periods (the robust methods' deadlock detector;
    /// zero and unused under the paper's methods).
    pub memory: Memory,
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
    /// The robot's memory for the next period (the input memory under the paper's methods).
    pub memory: Memory,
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
                memory: own.memory,
            };
        }
        if !self.method.is_paper_method() {
            return self.decide_robust(own, obs, phase_rate, trace, progress, rows);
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
        rows.extend(
            obs.neighbors
                .iter()
                .enumerate()
                .map(|(k, nb)| cbf::neighbor_half_plane(nb, p, None, obs.neighbor_failed(k))),
        );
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
            memory: own.memory,
        }
    }

    /// The robust methods (`cbf-rhr`, `cbf-yield`, `cbf-robust`; see [`crate::robust`]): the
    /// nominal input of Eq. (14) with the yield and queue terms, turned by the right-hand rule
    /// in a deadlock, then the QP of Eq. (15) over the same half-planes with the leader's share.
    fn decide_robust(
        &self,
        own: &OwnState,
        obs: &Observation,
        phase_rate: f64,
        trace: Vec2,
        progress: f64,
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        let p = &self.params;
        let priority = self.method.uses_leader_priority();
        let nominal = match own.role {
            Role::Leader => trace * robust::leader_pace(obs, p),
            Role::Follower if priority => {
                robust::queued_phase_gradient(own.phase, obs, p)
                    + forces::spacing_force(&obs.neighbors, p)
                    + robust::yield_force(obs, p)
            }
            Role::Follower => {
                forces::phase_gradient_force(own.phase, &obs.neighbors, p)
                    + forces::spacing_force(&obs.neighbors, p)
            }
        };
        let breaking = self.method.uses_symmetry_breaking();
        let (nominal, memory) = if breaking {
            robust::symmetry_break(nominal, &own.memory, p)
        } else {
            (nominal, own.memory)
        };
        // The rows keep r_s + margin and r_so + margin (the sampled-data margin).
        let q = ModelParams {
            safety_distance: p.safety_distance + p.safety_margin,
            obstacle_safety_distance: p.obstacle_safety_distance + p.safety_margin,
            ..*p
        };
        let p = &q;
        rows.extend(obs.neighbors.iter().enumerate().map(|(k, nb)| {
            let share = priority.then(|| robust::pair_share(own.role, nb.role, p));
            cbf::neighbor_half_plane(nb, p, share, obs.neighbor_failed(k))
        }));
        rows.extend(
            obs.obstacles
                .iter()
                .map(|o| cbf::obstacle_half_plane(o, own.velocity, p, self.obstacle_cbf)),
        );
        let sol = qp::solve(nominal, rows);
        let memory = if breaking {
            let blocked = robust::is_blocked(nominal, sol.u, own.velocity, p);
            robust::next_memory(&memory, blocked, p)
        } else {
            memory
        };
        Decision {
            input: sol.u,
            nominal,
            phase_rate,
            qp: sol.status.into(),
            relaxation: sol.relaxation,
            progress,
            memory,
        }
    }
}
