//! One robot's decision: a pure function of its own state, its observation and the parameters.
//!
//! This is the API a real robot would run: fill an [`crate::sense::Observation`]
//! from its sensors, call [`Controller::decide`], apply `input` for one control period and
//! advance its phase by `Tc · phase_rate`.

use crate::cbf::{self, RobustMargin};
use crate::config::{Method, Numerics, ObstacleCbf, Role};
use crate::faults::{Faults, NoiseBounds};
use crate::forces;
use crate::geometry::Vec2;
use crate::observation::Observation;
use crate::oscillator;
use crate::params::ModelParams;
use crate::path::PathFollower;
use crate::qp::{self, HalfPlane, InputLimit, LimitSet, QpSolution, QpStatus};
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
    /// The input is on the boundary of the input limit (`[faults.input_limit]`; false without).
    pub at_limit: bool,
    /// The QP was relaxed within the input limit although its rows alone were feasible: the
    /// limit made it infeasible.
    pub limit_relaxed: bool,
}

/// Rounds of the a-posteriori bound on `‖u‖` of the robust margin without an input limit.
const MARGIN_ROUNDS: usize = 8;

/// The outcome of the constrained QP: the solution and what the input limit did.
#[derive(Debug, Clone, Copy)]
struct Constrained {
    sol: QpSolution,
    at_limit: bool,
    limit_relaxed: bool,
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
    /// Per-component bounds of the observation errors the CBF rows are made robust to
    /// ([`RobustMargin`]; `None`: the rows as written).
    pub margin: Option<NoiseBounds>,
    /// The input limit every robot's input keeps (`None`: no limit): inside the QP
    /// ([`qp::solve_limited`]), or, under `forces`, by projecting Eq. (2)'s input onto it.
    pub limits: Option<LimitSet>,
    /// How `exp` is computed in the spacing force ([`Numerics`]; `exact` by default).
    pub numerics: Numerics,
}

impl Controller {
    /// This controller with the margin and input limit of `faults` (everything else of the
    /// faults acts outside the controller).
    pub fn with_faults(
        mut self,
        faults: &Faults,
    ) -> Result<Self, crate::scenario::ValidationError> {
        self.margin = faults.noise.margin_bounds();
        self.limits = faults.input_limit.limit_set()?;
        Ok(self)
    }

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
                    f_o + forces::spacing_force_with(&obs.neighbors, p, self.numerics)
                        + forces::phase_gradient_force(own.phase, &obs.neighbors, p)
                }
            };
            let (input, at_limit) = self.limit_direct(nominal);
            return Decision {
                input,
                nominal,
                phase_rate,
                qp: QpTag::None,
                relaxation: 0.0,
                progress,
                memory: own.memory,
                at_limit,
                limit_relaxed: false,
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
                    + forces::spacing_force_with(&obs.neighbors, p, self.numerics)
                    + perturbation
            }
        };
        // Eq. (13) per neighbour and the obstacle CBF per observed obstacle; Eq. (15).
        let c = self.constrained(own, obs, nominal, rows);
        Decision {
            input: c.sol.u,
            nominal,
            phase_rate,
            qp: c.sol.status.into(),
            relaxation: c.sol.relaxation,
            progress,
            memory: own.memory,
            at_limit: c.at_limit,
            limit_relaxed: c.limit_relaxed,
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
                    + forces::spacing_force_with(&obs.neighbors, p, self.numerics)
                    + robust::yield_force(obs, p)
            }
            Role::Follower => {
                forces::phase_gradient_force(own.phase, &obs.neighbors, p)
                    + forces::spacing_force_with(&obs.neighbors, p, self.numerics)
            }
        };
        let breaking = self.method.uses_symmetry_breaking();
        let (nominal, memory) = if breaking {
            robust::symmetry_break(nominal, &own.memory, p)
        } else {
            (nominal, own.memory)
        };
        // The rows keep r_s + margin and r_so + margin (the sampled-data margin), with the
        // leader's share under leader priority ([`Controller::safety_rows`]).
        let c = self.constrained(own, obs, nominal, rows);
        let sol = c.sol;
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
            at_limit: c.at_limit,
            limit_relaxed: c.limit_relaxed,
        }
    }

    /// The CBF half-planes `a · u ≤ b` this controller's QP keeps for a robot with state `own`
    /// and observation `obs` (written to `rows`, cleared first): Eq. (13) per neighbour and the
    /// obstacle CBF per observed obstacle; the robust methods add `safety_margin` to r_s and r_so
    /// and, with leader priority, split each pair's budget. No rows under `forces`. With a
    /// robust margin ([`Controller::margin`]) each offset is lowered by [`RobustMargin`] for an
    /// input bound `u_bound`.
    pub fn safety_rows(&self, own: &OwnState, obs: &Observation, rows: &mut Vec<HalfPlane>) {
        self.rows_with_margin(own, obs, rows, None);
    }

    fn rows_with_margin(
        &self,
        own: &OwnState,
        obs: &Observation,
        rows: &mut Vec<HalfPlane>,
        margin: Option<&RobustMargin>,
    ) {
        rows.clear();
        if !self.method.uses_cbf() {
            return;
        }
        let robust = !self.method.is_paper_method();
        let p = &self.params;
        let extra = if robust { p.safety_margin } else { 0.0 };
        let q = ModelParams {
            safety_distance: p.safety_distance + extra,
            obstacle_safety_distance: p.obstacle_safety_distance + extra,
            ..*p
        };
        let priority = robust && self.method.uses_leader_priority();
        for (k, nb) in obs.neighbors.iter().enumerate() {
            // A failed neighbour (faults.failures) leaves the whole pair condition to this robot.
            let failed = obs.neighbor_failed(k);
            let share = priority.then(|| robust::pair_share(own.role, nb.role, &q));
            let mut row = cbf::neighbor_half_plane(nb, &q, share, failed);
            if let Some(m) = margin {
                // The row's share of the pair budget: 1 for Eq. (13)'s row and a failed one's.
                let w = if failed { 1.0 } else { share.unwrap_or(1.0) };
                row.b -= m.pair(nb, &q, &row, w);
            }
            rows.push(row);
        }
        for o in &obs.obstacles {
            let mut row = cbf::obstacle_half_plane(o, own.velocity, &q, self.obstacle_cbf);
            if let Some(m) = margin {
                row.b -= m.obstacle(o, own.velocity, &q, &row, self.obstacle_cbf);
            }
            rows.push(row);
        }
    }

    /// The QP of Eq. (15) over the method's rows (with the robust margin when set) within the
    /// input limit (when set). The margin's direction term needs a bound `U` on `‖u*‖`, found a
    /// posteriori: the first round takes `U = 0`; each further round `U = 1.1 ‖u*‖` of the last
    /// (capped by the input limit's `‖u‖` bound), and a round whose solution is solved and keeps
    /// its `U` is used — verified, so the margin's implication holds. If no round up to
    /// [`MARGIN_ROUNDS`] verifies (or one is relaxed), the first round's solution is used, and
    /// the step is not covered by the proof: raising `U` moves the vertex of two nearly parallel
    /// rows far out, and repeating that lets the input grow without bound.
    fn constrained(
        &self,
        own: &OwnState,
        obs: &Observation,
        nominal: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> Constrained {
        let Some(bounds) = self.margin else {
            self.rows_with_margin(own, obs, rows, None);
            return self.solve_within_limits(nominal, rows);
        };
        let cap = self
            .limits
            .as_ref()
            .map_or(f64::INFINITY, |l| match l.limit() {
                InputLimit::None => f64::INFINITY,
                InputLimit::Box { u_max } => u_max * std::f64::consts::SQRT_2,
                InputLimit::Disc { u_max, .. } => u_max,
            });
        let solve_with = |u_bound: f64, rows: &mut Vec<HalfPlane>| {
            let m = RobustMargin::new(&bounds, u_bound);
            self.rows_with_margin(own, obs, rows, Some(&m));
            self.solve_within_limits(nominal, rows)
        };
        let first = solve_with(0.0, rows);
        let relaxed = |c: &Constrained| c.sol.status == QpStatus::Relaxed;
        if relaxed(&first) || first.sol.u.norm() == 0.0 {
            return first;
        }
        let mut u_bound = (1.1 * first.sol.u.norm()).min(cap);
        for _ in 1..MARGIN_ROUNDS {
            let c = solve_with(u_bound, rows);
            if relaxed(&c) {
                break;
            }
            let norm = c.sol.u.norm();
            if norm <= u_bound {
                return c;
            }
            u_bound = (1.1 * norm).min(cap);
        }
        // Not verified: the first round's solution, and its rows.
        solve_with(0.0, rows)
    }

    /// [`qp::solve`], or [`qp::solve_limited`] within the input limit.
    fn solve_within_limits(&self, nominal: Vec2, rows: &[HalfPlane]) -> Constrained {
        let Some(limits) = &self.limits else {
            return Constrained {
                sol: qp::solve(nominal, rows),
                at_limit: false,
                limit_relaxed: false,
            };
        };
        match qp::solve_limited(nominal, rows, limits) {
            Ok(sol) => Constrained {
                sol,
                at_limit: on_boundary(limits, sol.u),
                limit_relaxed: sol.status == QpStatus::Relaxed
                    && qp::solve(nominal, rows).status == QpStatus::Solved,
            },
            // Only for a non-finite nominal input or row (a run whose state is no longer
            // finite, which ends there): no input, inside any limit.
            Err(_) => Constrained {
                sol: QpSolution {
                    u: Vec2::ZERO,
                    status: QpStatus::Relaxed,
                    relaxation: f64::INFINITY,
                },
                at_limit: false,
                limit_relaxed: false,
            },
        }
    }

    /// The input for the nominal input `u_hat` ([`Controller::filter`]): the QP of Eq. (15) with
    /// the faults' margin and limit, or, under `forces`, `u_hat` within the limit; as (input,
    /// QP tag, relaxation, at the limit, relaxed because of the limit).
    pub(crate) fn safety_filter(
        &self,
        own: &OwnState,
        obs: &Observation,
        u_hat: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> (Vec2, QpTag, f64, bool, bool) {
        if self.method.uses_cbf() {
            let c = self.constrained(own, obs, u_hat, rows);
            (
                c.sol.u,
                c.sol.status.into(),
                c.sol.relaxation,
                c.at_limit,
                c.limit_relaxed,
            )
        } else {
            rows.clear();
            let (u, at_limit) = self.limit_direct(u_hat);
            (u, QpTag::None, 0.0, at_limit, false)
        }
    }

    /// Under `forces` (no QP): Eq. (2)'s input projected onto the input limit (the nearest
    /// admissible input: a clamp per component for the box, onto the polygon for the disc),
    /// and whether it is at the limit.
    fn limit_direct(&self, u: Vec2) -> (Vec2, bool) {
        if self.limits.is_none() {
            return (u, false);
        }
        let c = self.solve_within_limits(u, &[]);
        (c.sol.u, c.at_limit)
    }
}

/// Whether `u` is on the boundary of the limit set (some limit row active to 1e-9 relative).
fn on_boundary(limits: &LimitSet, u: Vec2) -> bool {
    limits
        .rows()
        .iter()
        .any(|r| r.a.dot(u) >= r.b * (1.0 - 1e-9))
}
