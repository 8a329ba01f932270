//! One robot's decision: a pure function of its own state, its observation and the parameters.
//!
//! This is the API a real robot would run: fill an [`crate::sense::Observation`]
//! from its sensors, call [`Controller::decide`], apply `input` for one control period and
//! advance its phase by `Tc · phase_rate`.

use crate::cbf::{self, RobustMargin};
use crate::config::{Method, Numerics, ObstacleCbf, Role};
use crate::faults::{ActuationBounds, Faults, NoiseBounds};
use crate::forces;
use crate::geometry::Vec2;
use crate::observation::{NeighborObs, Observation};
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

/// What [`Controller::neighbor_pass`] sums over the neighbours.
#[derive(Debug, Clone, Copy)]
struct NeighborSums {
    /// Σ (φ_j − φ_i) over the neighbours whose phase is known (Eq. 8).
    phase_sum: f64,
    /// How many neighbours' phases are known.
    known: usize,
    /// Eq. (9)'s sum before its normalization (followers).
    gradient: Vec2,
    /// Eq. (4)'s sum before `k_F` (followers).
    spacing: Vec2,
}

thread_local! {
    /// The disc `‖u‖ ≤ input_bound` of the robust methods without an input limit, built once per
    /// thread and bound.
    static INPUT_BOUND: std::cell::RefCell<Option<(f64, LimitSet)>> =
        const { std::cell::RefCell::new(None) };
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
    /// Bounds of the actuation error the CBF rows are made robust to
    /// ([`ActuationBounds::row_margin`]; `None`: none), added to the noise margin.
    pub actuation: Option<ActuationBounds>,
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
        self.actuation = faults.actuation.margin_bounds();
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
        if self.method.uses_cbf() && self.margin.is_none() && self.actuation.is_none() {
            return self.decide_one_pass(own, obs, perturbation, rows);
        }
        self.decide_general(own, obs, perturbation, rows)
    }

    /// [`robust::lost_guidance`] with this controller's path.
    #[inline]
    fn lost_guidance(&self, own: &OwnState, obs: &Observation) -> Vec2 {
        robust::lost_guidance(
            own.phase,
            own.position,
            obs,
            &self.leader_path,
            &self.params,
        )
    }

    /// [`robust::ahead_guidance`] with this controller's path.
    #[inline]
    fn ahead_guidance(&self, own: &OwnState, obs: &Observation) -> Option<Vec2> {
        robust::ahead_guidance(
            own.phase,
            own.position,
            obs,
            &self.leader_path,
            &self.params,
        )
    }

    /// The leader's path force `u_trace` and its updated progress; zero and the input progress
    /// for a follower.
    #[inline]
    fn trace(&self, own: &OwnState) -> (Vec2, f64) {
        match own.role {
            Role::Leader => {
                let t = self
                    .leader_path
                    .trace(own.position, own.progress, self.params.damping);
                (t.force, t.progress)
            }
            Role::Follower => (Vec2::ZERO, own.progress),
        }
    }

    /// [`Controller::decide`] by the definitions, one equation at a time (each its own pass over
    /// the neighbours): every method, with or without the robust margin.
    fn decide_general(
        &self,
        own: &OwnState,
        obs: &Observation,
        perturbation: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        let p = &self.params;
        let omega = oscillator::natural_frequency(own.role, p);
        let (trace, progress) = self.trace(own);
        rows.clear();
        let phase_rate = oscillator::phase_rate(own.phase, omega, p.kappa, &obs.neighbors);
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

    /// The CBF methods without a robust margin (the common case, and the one every study spends
    /// its time in): Eq. (8), Eq. (9) (or the queue point's version), Eq. (4) and the Eq. (13)
    /// rows in **one pass** over the neighbours ([`Controller::neighbor_pass`]), then the
    /// obstacle rows, the nominal input and the QP of Eq. (15).
    ///
    /// Why this is the same decision, bit for bit, as [`Controller::decide_general`]
    /// (`oscillator::phase_rate`, `forces::phase_gradient_force` or
    /// `robust::queued_phase_gradient`, `forces::spacing_force`, [`Controller::safety_rows`],
    /// each its own loop): every sum has its own accumulator and takes the neighbours in the same
    /// order with the same operations, and `‖x_ij‖` is the same expression wherever it is used
    /// (`Vec2::norm`), so computing it once changes no bit. The test
    /// `one_pass_matches_the_general_path` compares both on random observations for every CBF
    /// method.
    fn decide_one_pass(
        &self,
        own: &OwnState,
        obs: &Observation,
        perturbation: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        let p = &self.params;
        let omega = oscillator::natural_frequency(own.role, p);
        let (trace, progress) = self.trace(own);
        let priority = self.method.uses_leader_priority();
        // Monomorphized: the paper's methods (no priority, r_s as given) pay for neither, and
        // the `exp` of Eq. (4) is chosen once, outside the loop.
        let sums = match self.numerics {
            Numerics::Exact => self.pass_with(own, obs, priority, f64::exp, rows),
            Numerics::Fast => self.pass_with(own, obs, priority, crate::fastmath::exp, rows),
        };
        let phase_rate =
            oscillator::phase_rate_from_sum(sums.phase_sum, sums.known, omega, p.kappa);
        let follower_nominal =
            || forces::phase_gradient_from_sum(sums.gradient, p) + sums.spacing * p.k_f;
        if self.method.is_paper_method() {
            // Eq. (14).
            let nominal = match own.role {
                Role::Leader => trace,
                Role::Follower => follower_nominal() + perturbation,
            };
            let c = self.solve_within_limits(nominal, rows);
            return Decision {
                input: c.sol.u,
                nominal,
                phase_rate,
                qp: c.sol.status.into(),
                relaxation: c.sol.relaxation,
                progress,
                memory: own.memory,
                at_limit: c.at_limit,
                limit_relaxed: c.limit_relaxed,
            };
        }
        let ahead = self.ahead_guidance(own, obs);
        let nominal = match (own.role, ahead) {
            (Role::Leader, _) => trace * robust::leader_pace(obs, p),
            (Role::Follower, Some(g)) if priority => {
                sums.spacing * p.k_f + robust::yield_force(obs, p) + g
            }
            (Role::Follower, Some(g)) => sums.spacing * p.k_f + g,
            (Role::Follower, None) if priority => {
                follower_nominal() + robust::yield_force(obs, p) + self.lost_guidance(own, obs)
            }
            (Role::Follower, None) => follower_nominal() + self.lost_guidance(own, obs),
        };
        self.finish_robust(own, obs, nominal, phase_rate, progress, rows, true)
    }

    /// [`Controller::neighbor_pass`] for this method, with `exp` for Eq. (4).
    #[inline(always)]
    fn pass_with(
        &self,
        own: &OwnState,
        obs: &Observation,
        priority: bool,
        exp: impl Fn(f64) -> f64 + Copy,
        rows: &mut Vec<HalfPlane>,
    ) -> NeighborSums {
        if priority {
            let q = self.row_params();
            self.neighbor_pass::<true, true, false>(own, obs, &q, obs.leader_heading, exp, rows)
        } else if self.method.is_paper_method() {
            // Without failures (`faults.failures` off: `obs.failed` empty), no lookup per
            // neighbour.
            // and a follower's pass without a test of its role per neighbour.
            let p = &self.params;
            match (obs.failed.is_empty(), own.role) {
                (true, Role::Follower) => {
                    self.neighbor_pass::<false, false, true>(own, obs, p, None, exp, rows)
                }
                (true, Role::Leader) => {
                    self.neighbor_pass::<false, false, false>(own, obs, p, None, exp, rows)
                }
                (false, _) => {
                    self.neighbor_pass::<false, true, false>(own, obs, p, None, exp, rows)
                }
            }
        } else {
            let q = self.row_params();
            self.neighbor_pass::<false, true, false>(own, obs, &q, None, exp, rows)
        }
    }

    /// One pass over the neighbours: the sums of Eq. (8), Eq. (9) and Eq. (4), and each
    /// neighbour's CBF row (with parameters `q`, the pair's share under leader `PRIORITY`),
    /// then the obstacle rows, into `rows` (cleared first). `queue`: the leader's heading when
    /// followers aim Eq. (9) at the queue point behind the leader
    /// ([`robust::queued_phase_gradient`]); `exp` computes Eq. (4)'s `e^{−r}` (as
    /// [`Controller::numerics`] says). Eq. (9) and Eq. (4) are summed for followers only.
    /// Without `FAILURES` no neighbour is taken as failed (for an observation whose `failed`
    /// is empty, where [`Observation::neighbor_failed`] is false for every neighbour). With
    /// `FOLLOWER` the robot is a follower (the caller has checked `own.role`).
    #[inline(always)]
    fn neighbor_pass<const PRIORITY: bool, const FAILURES: bool, const FOLLOWER: bool>(
        &self,
        own: &OwnState,
        obs: &Observation,
        q: &ModelParams,
        queue: Option<Vec2>,
        exp: impl Fn(f64) -> f64 + Copy,
        rows: &mut Vec<HalfPlane>,
    ) -> NeighborSums {
        let follower = FOLLOWER || own.role == Role::Follower;
        let queue = if PRIORITY { queue } else { None };
        let inv_rc = 1.0 / q.standard_distance;
        // A float sum starts at −0, as `oscillator::phase_rate`'s `Iterator::sum`.
        let mut sums = NeighborSums {
            phase_sum: -0.0,
            known: 0,
            gradient: Vec2::ZERO,
            spacing: Vec2::ZERO,
        };
        rows.clear();
        rows.reserve(obs.neighbors.len() + obs.obstacles.len());
        for (k, nb) in obs.neighbors.iter().enumerate() {
            let rel = nb.rel_position;
            let r = rel.norm();
            if nb.phase_known() {
                let dphi = nb.phase - own.phase;
                sums.phase_sum += dphi;
                sums.known += 1;
                if follower {
                    // Eq. (9) towards the neighbour, or the queue point behind the leader.
                    let (y, ry) = match (nb.role, queue) {
                        (Role::Leader, Some(e)) => {
                            let y = rel - e * q.queue_distance;
                            (y, y.norm())
                        }
                        _ => (rel, r),
                    };
                    if ry != 0.0 {
                        sums.gradient += y * (dphi / ry);
                    }
                }
            }
            if follower {
                if let Some(t) = forces::spacing_term(rel * inv_rc, exp) {
                    sums.spacing -= t;
                }
            }
            let share = PRIORITY.then(|| robust::pair_share(own.role, nb.role, q));
            rows.push(cbf::neighbor_half_plane_at(
                nb,
                r,
                q,
                share,
                FAILURES && obs.neighbor_failed(k),
            ));
        }
        for o in &obs.obstacles {
            rows.push(cbf::obstacle_half_plane(
                o,
                own.velocity,
                q,
                self.obstacle_cbf,
            ));
        }
        sums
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
        let spacing = || forces::spacing_force_with(&obs.neighbors, p, self.numerics);
        let nominal = match (own.role, self.ahead_guidance(own, obs)) {
            (Role::Leader, _) => trace * robust::leader_pace(obs, p),
            (Role::Follower, Some(g)) if priority => spacing() + robust::yield_force(obs, p) + g,
            (Role::Follower, Some(g)) => spacing() + g,
            (Role::Follower, None) if priority => {
                robust::queued_phase_gradient(own.phase, obs, p)
                    + spacing()
                    + robust::yield_force(obs, p)
                    + self.lost_guidance(own, obs)
            }
            (Role::Follower, None) => {
                forces::phase_gradient_force(own.phase, &obs.neighbors, p)
                    + spacing()
                    + self.lost_guidance(own, obs)
            }
        };
        self.finish_robust(own, obs, nominal, phase_rate, progress, rows, false)
    }

    /// The robust methods from their nominal input on: the right-hand rule's turn, the QP (over
    /// `rows` when `rows_built`, else over the rows [`Controller::constrained`] builds, with the
    /// robust margin when set) and the deadlock detector's memory.
    #[allow(clippy::too_many_arguments)]
    fn finish_robust(
        &self,
        own: &OwnState,
        obs: &Observation,
        nominal: Vec2,
        phase_rate: f64,
        progress: f64,
        rows: &mut Vec<HalfPlane>,
        rows_built: bool,
    ) -> Decision {
        let p = &self.params;
        let breaking = self.method.uses_symmetry_breaking();
        let (nominal, memory) = if breaking {
            // A blocked follower touching a failed robot goes round it; otherwise the
            // right-hand rule turns the nominal input while the deadlock response is on.
            match robust::detour(
                nominal,
                own.role,
                own.position,
                &own.memory,
                obs,
                &self.leader_path,
                p,
            ) {
                (Some(around), memory) => (around, memory),
                (None, memory) => robust::symmetry_break(nominal, &memory, p),
            }
        } else {
            (nominal, own.memory)
        };
        // The rows keep r_s + margin and r_so + margin (the sampled-data margin), with the
        // leader's share under leader priority ([`Controller::safety_rows`]).
        let c = if rows_built {
            let q = self.row_params();
            let priority = self.method.uses_leader_priority();
            crate::sampled::tighten(rows, own.role, own.velocity, obs, &q, priority, None);
            self.solve_method_rows(nominal, rows, obs.neighbors.len())
        } else {
            self.constrained(own, obs, nominal, rows)
        };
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

    /// The parameters the CBF rows use: the model's, with r_s and r_so raised by
    /// `safety_margin` under the robust methods (the sampled-data margin).
    #[inline]
    fn row_params(&self) -> ModelParams {
        let p = &self.params;
        let extra = if self.method.is_paper_method() {
            0.0
        } else {
            p.safety_margin
        };
        ModelParams {
            safety_distance: p.safety_distance + extra,
            obstacle_safety_distance: p.obstacle_safety_distance + extra,
            ..*p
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

    /// The actuation margin of a pair row (`failed`: the neighbour is stopped and coasts under
    /// its own true plant), under the noise margin `noise` when set.
    fn actuation_pair_margin(
        act: &ActuationBounds,
        own: &OwnState,
        nb: &NeighborObs,
        q: &ModelParams,
        row: &HalfPlane,
        failed: bool,
        noise: Option<&RobustMargin>,
    ) -> f64 {
        let mut stopped = 0.0;
        if failed {
            // The neighbour's velocity along n, an interval under sensing noise.
            let rho = nb.rel_position.norm();
            let n = nb.rel_position / rho;
            let v_j = own.velocity + nb.rel_velocity;
            let err = noise.map_or(0.0, |m| {
                m.eps_velocity + (2.0 * m.eps_position / rho).min(2.0) * v_j.norm()
            });
            let nv = n.dot(v_j);
            stopped = act.stopped_neighbor_margin(row.a.norm(), q.damping, [nv - err, nv + err]);
        }
        let lowered = HalfPlane::new(row.a, row.b - stopped);
        stopped + act.row_margin(&lowered, own.velocity, q.damping)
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
        let q = self.row_params();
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
        if robust {
            // The sampled-data rows, merged into the CBF rows they share a normal with.
            crate::sampled::tighten(rows, own.role, own.velocity, obs, &q, priority, margin);
        }
        // The actuation margin, on the rows as they stand (merged, for the robust methods).
        if let Some(act) = &self.actuation {
            let n = obs.neighbors.len();
            for (k, (row, nb)) in rows.iter_mut().zip(&obs.neighbors).enumerate() {
                let failed = obs.neighbor_failed(k);
                row.b -= Self::actuation_pair_margin(act, own, nb, &q, row, failed, margin);
            }
            for row in rows.iter_mut().skip(n) {
                row.b -= act.row_margin(row, own.velocity, q.damping);
            }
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
        let hard_from = obs.neighbors.len();
        let Some(bounds) = self.margin else {
            self.rows_with_margin(own, obs, rows, None);
            return self.solve_method_rows(nominal, rows, hard_from);
        };
        let robust_cap = if self.method.is_paper_method() {
            f64::INFINITY
        } else {
            self.params.input_bound
        };
        // With the actuation margin too, `U` must bound the effective input (the input the
        // model needs to match the true plant), not only `‖u*‖`.
        let speed = own.velocity.norm();
        let effective = |norm: f64| {
            self.actuation.as_ref().map_or(norm, |a| {
                a.effective_input_bound(norm, speed, self.params.damping)
            })
        };
        let cap = self
            .limits
            .as_ref()
            .map_or(robust_cap, |l| match l.limit() {
                InputLimit::None => robust_cap,
                InputLimit::Box { u_max } => u_max * std::f64::consts::SQRT_2,
                InputLimit::Disc { u_max, .. } => u_max,
            });
        let solve_with = |u_bound: f64, rows: &mut Vec<HalfPlane>| {
            let m = RobustMargin::new(&bounds, u_bound);
            self.rows_with_margin(own, obs, rows, Some(&m));
            self.solve_method_rows(nominal, rows, hard_from)
        };
        let first = solve_with(0.0, rows);
        let relaxed = |c: &Constrained| c.sol.status == QpStatus::Relaxed;
        if relaxed(&first) || effective(first.sol.u.norm()) == 0.0 {
            return first;
        }
        let mut u_bound = (1.1 * effective(first.sol.u.norm())).min(effective(cap));
        for _ in 1..MARGIN_ROUNDS {
            let c = solve_with(u_bound, rows);
            if relaxed(&c) {
                break;
            }
            let norm = effective(c.sol.u.norm());
            if norm <= u_bound {
                return c;
            }
            u_bound = (1.1 * norm).min(effective(cap));
        }
        // Not verified. The robust methods' input never exceeds the cap (`input_bound`, or the
        // input limit): a solved round at U = cap is verified whatever its `‖u*‖`.
        if cap.is_finite() {
            let c = solve_with(cap, rows);
            if !relaxed(&c) && c.sol.u.norm() <= cap {
                return c;
            }
        }
        // The first round's solution, and its rows: this step is not covered.
        solve_with(0.0, rows)
    }

    /// The method's QP over `rows` (pair rows first, obstacle rows from `hard_from` on): the
    /// paper's methods relax every row uniformly when the rows have no common point
    /// ([`Controller::solve_within_limits`]); the robust methods keep the obstacle rows hard and
    /// relax the pair rows only ([`qp::solve_prioritized`]), unless the obstacle rows themselves
    /// (with the input limit) have no common point, where every row is relaxed uniformly.
    #[inline(always)]
    fn solve_method_rows(
        &self,
        nominal: Vec2,
        rows: &[HalfPlane],
        hard_from: usize,
    ) -> Constrained {
        let c = self.solve_within_limits(nominal, rows);
        if self.method.is_paper_method()
            || (c.sol.status == QpStatus::Solved
                && (self.limits.is_some() || c.sol.u.norm() <= self.params.input_bound))
        {
            return c;
        }
        self.solve_obstacles_first(nominal, rows, hard_from, c)
    }

    /// [`Controller::solve_method_rows`] for a relaxed program of a robust method.
    #[cold]
    #[inline(never)]
    fn solve_obstacles_first(
        &self,
        nominal: Vec2,
        rows: &[HalfPlane],
        hard_from: usize,
        uniform: Constrained,
    ) -> Constrained {
        if let Some(limits) = &self.limits {
            return match qp::solve_prioritized(nominal, rows, hard_from, Some(limits)) {
                Some(sol) => Constrained {
                    sol,
                    at_limit: on_boundary(limits, sol.u),
                    limit_relaxed: uniform.limit_relaxed,
                },
                None => uniform,
            };
        }
        // Without an input limit: within the disc of radius `input_bound`.
        INPUT_BOUND.with(|cell| {
            let mut cached = cell.borrow_mut();
            let u_max = self.params.input_bound;
            if cached.as_ref().is_none_or(|(b, _)| *b != u_max) {
                let set = LimitSet::new(InputLimit::Disc {
                    u_max,
                    sides: qp::DISC_SIDES,
                });
                *cached = set.ok().map(|set| (u_max, set));
            }
            let Some((_, bound)) = cached.as_ref() else {
                return uniform;
            };
            // The program without the bound first (its 64 sides make the enumeration of
            // `solve_prioritized` and every projection many times dearer): when its solution
            // lies inside the bound, it is the bounded program's solution too (the bound only
            // removes points, and the least relaxation cannot fall below the unbounded one).
            let inside = |s: &QpSolution| bound.rows().iter().all(|r| r.a.dot(s.u) <= r.b);
            let sol = qp::solve_prioritized(nominal, rows, hard_from, None)
                .filter(|s| s.status == QpStatus::Relaxed && inside(s))
                .or_else(|| qp::solve_prioritized(nominal, rows, hard_from, Some(bound)))
                .or_else(|| qp::solve_limited(nominal, rows, bound).ok());
            match sol {
                Some(sol) => Constrained {
                    sol,
                    at_limit: false,
                    limit_relaxed: false,
                },
                None => uniform,
            }
        })
    }

    /// [`qp::solve`], or [`qp::solve_limited`] within the input limit.
    #[inline(always)]
    fn solve_within_limits(&self, nominal: Vec2, rows: &[HalfPlane]) -> Constrained {
        match &self.limits {
            None => Constrained {
                sol: qp::solve(nominal, rows),
                at_limit: false,
                limit_relaxed: false,
            },
            Some(limits) => Self::solve_within(limits, nominal, rows),
        }
    }

    /// [`qp::solve_limited`] within `limits`, and what the limit did.
    #[inline(never)]
    fn solve_within(limits: &LimitSet, nominal: Vec2, rows: &[HalfPlane]) -> Constrained {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::{NeighborObs, ObstacleObs};
    use crate::path::Path;
    use proptest::prelude::*;

    fn controller(method: Method, limits: Option<LimitSet>, numerics: Numerics) -> Controller {
        let p = ModelParams::default();
        Controller {
            params: p,
            method,
            obstacle_cbf: ObstacleCbf::default(),
            leader_path: PathFollower {
                path: Path::new(&[Vec2::new(0.0, 0.0), Vec2::new(10.0, 2.0)]),
                cruise_speed: 0.5,
                lookahead: p.lookahead,
                slowdown_radius: p.slowdown_radius,
            },
            margin: None,
            actuation: None,
            limits,
            numerics,
        }
    }

    fn bits(d: &Decision) -> Vec<u64> {
        vec![
            d.input.x.to_bits(),
            d.input.y.to_bits(),
            d.nominal.x.to_bits(),
            d.nominal.y.to_bits(),
            d.phase_rate.to_bits(),
            d.relaxation.to_bits(),
            d.progress.to_bits(),
        ]
    }

    /// A neighbour: position in a 3 m square (sometimes exactly on top of the robot, or on an
    /// axis), velocity, phase (sometimes unknown), role.
    fn neighbor() -> impl Strategy<Value = NeighborObs> {
        (
            prop_oneof![
                8 => (-3.0..3.0f64, -3.0..3.0f64),
                1 => Just((0.0, 0.0)),
                1 => (-3.0..3.0f64).prop_map(|x| (x, 0.0)),
            ],
            (-2.0..2.0f64, -2.0..2.0f64),
            prop_oneof![9 => -10.0..10.0f64, 1 => Just(f64::NAN)],
            any::<bool>(),
        )
            .prop_map(|((x, y), (vx, vy), phase, leader)| NeighborObs {
                rel_position: Vec2::new(x, y),
                rel_velocity: Vec2::new(vx, vy),
                phase,
                role: if leader { Role::Leader } else { Role::Follower },
            })
    }

    fn obstacle() -> impl Strategy<Value = ObstacleObs> {
        (0.0..2.0f64, 0.0..std::f64::consts::TAU, 0.0..3.0f64).prop_map(|(d, a, k)| {
            let normal = Vec2::new(a.cos(), a.sin());
            ObstacleObs {
                rel_point: normal * -d,
                distance: d,
                normal,
                inv_rho: if k < 1.0 { 0.0 } else { 1.0 / (d + k) },
            }
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        /// The one-pass path of the paper's CBF methods gives the general path's decision bit
        /// for bit (and the same rows), for followers and the leader, failed neighbours,
        /// unknown phases, coincident robots, the leader's heading (the robust methods' queue point
        /// and yield), a deadlock memory (their right-hand rule), an input limit and both numerics.
        #[test]
        fn one_pass_matches_the_general_path(
            neighbors in proptest::collection::vec(neighbor(), 0..25),
            obstacles in proptest::collection::vec(obstacle(), 0..4),
            failed_mask in any::<u32>(),
            with_failed in any::<bool>(),
            leader in any::<bool>(),
            method in prop_oneof![
                Just(Method::Cbf), Just(Method::CbfCos), Just(Method::CbfPerturb),
                Just(Method::CbfRhr), Just(Method::CbfYield), Just(Method::CbfRobust),
            ],
            limit in prop_oneof![Just(None), Just(Some(2.0)), Just(Some(20.0))],
            fast in any::<bool>(),
            (px, py, vx, vy, phase) in (-1.0..11.0f64, -1.0..3.0f64, -1.0..1.0f64, -1.0..1.0f64, -5.0..5.0f64),
            (ux, uy) in (-3.0..3.0f64, -3.0..3.0f64),
            heading in prop_oneof![
                Just(None),
                (0.0..std::f64::consts::TAU).prop_map(|a| Some(Vec2::new(a.cos(), a.sin()))),
            ],
            (stuck, hold, rng) in (prop_oneof![Just(0.0), 0.0..2.0f64], prop_oneof![Just(0.0), 0.0..2.0f64], any::<u64>()),
        ) {
            let failed = if with_failed {
                (0..neighbors.len()).map(|k| failed_mask >> (k % 32) & 1 == 1).collect()
            } else {
                Vec::new()
            };
            let obs = Observation { neighbors, obstacles, leader_heading: heading, failed };
            let limits = limit.map(|u_max| {
                LimitSet::new(InputLimit::Disc { u_max, sides: qp::DISC_SIDES }).unwrap()
            });
            let numerics = if fast { Numerics::Fast } else { Numerics::Exact };
            let c = controller(method, limits, numerics);
            let own = OwnState {
                position: Vec2::new(px, py),
                velocity: Vec2::new(vx, vy),
                phase,
                role: if leader { Role::Leader } else { Role::Follower },
                progress: 0.5,
                memory: Memory { stuck, hold, rng, ..Memory::default() },
            };
            let pert = Vec2::new(ux, uy);
            let (mut rows_fast, mut rows_general) = (Vec::new(), Vec::new());
            let fast = c.decide(&own, &obs, pert, &mut rows_fast);
            let general = c.decide_general(&own, &obs, pert, &mut rows_general);
            prop_assert_eq!(bits(&fast), bits(&general));
            prop_assert_eq!(fast.qp, general.qp);
            prop_assert_eq!(fast.memory, general.memory);
            prop_assert_eq!((fast.at_limit, fast.limit_relaxed), (general.at_limit, general.limit_relaxed));
            let row_bits = |rows: &[HalfPlane]| -> Vec<[u64; 3]> {
                rows.iter().map(|r| [r.a.x.to_bits(), r.a.y.to_bits(), r.b.to_bits()]).collect()
            };
            prop_assert_eq!(row_bits(&rows_fast), row_bits(&rows_general));
        }
    }
}
