//! One robot's decision: a pure function of its own state, its observation and the parameters.
//!
//! This is the API a real robot would run: fill an [`crate::sense::Observation`]
//! from its sensors, call [`Controller::decide`], apply `input` for one control period and
//! advance its phase by `Tc · phase_rate`.
//!
//! One route for every method ([`Controller::decide`], and [`Controller::filter`] with the
//! caller's nominal input): one pass over the neighbours (`controller/pass.rs`: the sums of
//! Eq. 8, 9 and 4 and the CBF rows), the method's nominal rule ([`crate::methods::Nominal`]),
//! one solve (`controller/solve.rs`: the rows' margins, the QP of Eq. 15 or the input limit)
//! and one [`Decision`]. What a method does is read from its [`crate::methods::MethodSpec`],
//! never from its name.

mod nominal;
mod pass;
mod solve;

use crate::config::{Numerics, ObstacleCbf, Role};
use crate::faults::{ActuationBounds, Faults, NoiseBounds};
use crate::geometry::Vec2;
use crate::methods::Method;
use crate::methods::MethodSpec;
use crate::observation::Observation;
use crate::oscillator;
use crate::pair::PairTerms;
use crate::params::ModelParams;
use crate::path::{Path, PathFollower};
use crate::qp::{HalfPlane, LimitSet};
use crate::record::QpTag;
use crate::robust::{self, Memory};
use crate::scenario::{Scenario, ValidationError};
use nominal::Terms;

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
    /// The robot's number. Only `cbf-perturb` reads it, to key its draw
    /// ([`crate::methods::perturbation_noise`]).
    pub robot: usize,
    /// The control period's number (the simulation's step). Only `cbf-perturb` reads it.
    pub step: usize,
}

impl OwnState {
    /// A robot at `position` with `velocity`, phase and role: no path progress, a fresh memory,
    /// robot 0 at step 0 (set them with [`OwnState::with_progress`], [`OwnState::with_memory`],
    /// [`OwnState::at`]).
    pub fn new(position: Vec2, velocity: Vec2, phase: f64, role: Role) -> OwnState {
        OwnState {
            position,
            velocity,
            phase,
            role,
            progress: 0.0,
            memory: Memory::default(),
            robot: 0,
            step: 0,
        }
    }

    /// This state with the leader's path progress `progress` (m).
    pub fn with_progress(self, progress: f64) -> OwnState {
        OwnState { progress, ..self }
    }

    /// This state with `memory`.
    pub fn with_memory(self, memory: Memory) -> OwnState {
        OwnState { memory, ..self }
    }

    /// This state as robot `robot` at step `step`.
    pub fn at(self, robot: usize, step: usize) -> OwnState {
        OwnState {
            robot,
            step,
            ..self
        }
    }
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

/// What the safety filter made of a nominal input: the input and what the QP and the input
/// limit did.
#[derive(Debug, Clone, Copy)]
struct Filtered {
    input: Vec2,
    qp: QpTag,
    relaxation: f64,
    at_limit: bool,
    limit_relaxed: bool,
}

impl Decision {
    /// The one constructor: the nominal input, phase rate, path progress and memory, and what
    /// the filter did.
    fn new(nominal: Vec2, phase_rate: f64, f: Filtered, progress: f64, memory: Memory) -> Self {
        Decision {
            input: f.input,
            nominal,
            phase_rate,
            qp: f.qp,
            relaxation: f.relaxation,
            progress,
            memory,
            at_limit: f.at_limit,
            limit_relaxed: f.limit_relaxed,
        }
    }

    /// The decision of a robot whose controller is off: no input, phase frozen, tagged `qp`
    /// (`QpTag::Failed` for a failed robot, `QpTag::None` before the first decision).
    pub fn off(qp: QpTag, progress: f64, memory: Memory) -> Decision {
        let filtered = Filtered {
            input: Vec2::ZERO,
            qp,
            relaxation: 0.0,
            at_limit: false,
            limit_relaxed: false,
        };
        Decision::new(Vec2::ZERO, 0.0, filtered, progress, memory)
    }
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
    /// ([`crate::cbf::RobustMargin`]; `None`: the rows as written).
    pub margin: Option<NoiseBounds>,
    /// Bounds of the actuation error the CBF rows are made robust to
    /// ([`ActuationBounds::row_margin`]; `None`: none), added to the noise margin.
    pub actuation: Option<ActuationBounds>,
    /// The input limit every robot's input keeps (`None`: no limit): inside the QP
    /// ([`crate::qp::solve_limited`]), or, under `forces`, by projecting Eq. (2)'s input onto it.
    pub limits: Option<LimitSet>,
    /// How `exp` is computed in the spacing force ([`Numerics`]; `exact` by default).
    pub numerics: Numerics,
    /// The seed of `cbf-perturb`'s draws (the scenario's seed).
    pub seed: u64,
}

impl Controller {
    /// The controller of `scenario` (validated first): its method, parameters, leader path,
    /// seed, and the margins and input limit of its faults. The controller a
    /// [`crate::Simulation`] of `scenario` runs, without the simulation.
    pub fn for_scenario(scenario: &Scenario) -> Result<Controller, ValidationError> {
        scenario.validate()?;
        Controller::for_valid(scenario)
    }

    /// [`Controller::for_scenario`] for a scenario already validated.
    pub(crate) fn for_valid(scenario: &Scenario) -> Result<Controller, ValidationError> {
        let p = scenario.params;
        Controller {
            params: p,
            method: scenario.method,
            obstacle_cbf: scenario.obstacle_cbf,
            leader_path: PathFollower {
                path: Path::new(&scenario.waypoints),
                cruise_speed: scenario.cruise_speed,
                lookahead: p.lookahead,
                slowdown_radius: p.slowdown_radius,
            },
            margin: None,
            actuation: None,
            limits: None,
            numerics: scenario.numerics,
            seed: scenario.seed,
        }
        .with_faults(&scenario.faults)
    }

    /// This controller with the margin and input limit of `faults` (everything else of the
    /// faults acts outside the controller).
    pub fn with_faults(mut self, faults: &Faults) -> Result<Self, ValidationError> {
        self.margin = faults.noise.margin_bounds();
        self.actuation = faults.actuation.margin_bounds();
        self.limits = faults.input_limit.limit_set()?;
        Ok(self)
    }

    /// Decide from `own` state and observation `obs`: phase rate (Eq. 8), the method's nominal
    /// input (Eq. 2, Eq. 14 or a robust method's), the CBF half-planes and the QP of Eq. (15).
    /// `rows` is scratch space for the CBF half-planes, reused across calls; it holds the rows
    /// of this decision afterwards.
    pub fn decide(&self, own: &OwnState, obs: &Observation, rows: &mut Vec<HalfPlane>) -> Decision {
        let spec = self.method.spec();
        if spec.cbf && !spec.robust {
            // The paper's CBF methods (the common case): the route without the branches of the
            // robust methods and `forces`.
            self.run::<true>(own, obs, None, None, rows)
        } else {
            self.run_any(own, obs, None, None, rows)
        }
    }

    /// [`Controller::decide`] with each neighbour's [`PairTerms`] given (`terms[k]` for
    /// `obs.neighbors[k]`, as `PairTerms::of` computes them from the record with this
    /// controller's parameters and numerics): the simulator's pair table, which computes each
    /// pair's terms once for both robots. The same decision as `decide` up to the sign of zero
    /// coordinates (the terms are those `decide` computes; `tests/pair_table.rs`).
    pub(crate) fn decide_shared(
        &self,
        own: &OwnState,
        obs: &Observation,
        terms: &[PairTerms],
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        let spec = self.method.spec();
        if spec.cbf && !spec.robust {
            self.run::<true>(own, obs, None, Some(terms), rows)
        } else {
            self.run_any(own, obs, None, Some(terms), rows)
        }
    }

    /// [`Controller::decide`] with the caller's nominal input `u_hat` in place of the method's:
    /// the same phase rate, path progress, half-planes and QP; under `forces` (no CBF) the input
    /// is `u_hat` within the input limit. The robust methods' symmetry breaking does not turn a
    /// caller's input, and their memory is kept as it is.
    pub fn filter(
        &self,
        own: &OwnState,
        obs: &Observation,
        u_hat: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        self.run_any(own, obs, Some(u_hat), None, rows)
    }

    /// [`Controller::run`] for any method.
    #[inline(never)]
    fn run_any(
        &self,
        own: &OwnState,
        obs: &Observation,
        given: Option<Vec2>,
        shared: Option<&[PairTerms]>,
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        self.run::<false>(own, obs, given, shared, rows)
    }

    /// The one route: the neighbour pass, the nominal input (`given`, else the method's rule,
    /// turned by the symmetry breaking when the method has it), the safety filter, the memory.
    /// `PAPER_CBF`: the method is one of the paper's CBF methods (the spec says so, and the
    /// compiler knows it).
    #[inline(always)]
    fn run<const PAPER_CBF: bool>(
        &self,
        own: &OwnState,
        obs: &Observation,
        given: Option<Vec2>,
        shared: Option<&[PairTerms]>,
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        let method = self.method.spec();
        let paper_cbf = MethodSpec {
            cbf: true,
            robust: false,
            leader_priority: false,
            symmetry_breaking: false,
            ..*method
        };
        let spec = if PAPER_CBF { &paper_cbf } else { method };
        let p = &self.params;
        let omega = oscillator::natural_frequency(own.role, p);
        let (trace, progress) = self.trace(own);
        let sums = self.pass(spec, own, obs, shared, rows);
        let phase_rate =
            oscillator::phase_rate_from_sum(sums.phase_sum, sums.known, omega, p.kappa);
        // The memory the symmetry breaking left (`None`: the robot's own, kept).
        let (nominal, turned) = match given {
            Some(u_hat) => (u_hat, None),
            None => {
                let terms = Terms {
                    own,
                    obs,
                    params: p,
                    path: &self.leader_path,
                    trace,
                    gradient: sums.gradient,
                    spacing: sums.spacing,
                    seed: spec.perturbation.then_some(self.seed),
                };
                let nominal = spec.nominal.input(&terms);
                if spec.symmetry_breaking {
                    let (turned, memory) = self.break_symmetry(nominal, own, obs);
                    (turned, Some(memory))
                } else {
                    (nominal, None)
                }
            }
        };
        let filtered = self.safety_filter(spec, own, obs, nominal, rows);
        let memory = match turned {
            Some(memory) => {
                let failed_in_view = obs.failed.iter().any(|&f| f);
                let pressed = failed_in_view
                    && robust::pressed_by_path(own.position, own.phase, obs, &self.leader_path, p);
                robust::deadlock_memory(
                    &memory,
                    [nominal, filtered.input, own.velocity],
                    self.margin.is_some(),
                    failed_in_view,
                    pressed,
                    p,
                )
            }
            None => own.memory,
        };
        Decision::new(nominal, phase_rate, filtered, progress, memory)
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

    /// The symmetry breaking of `nominal` and the memory it leaves: a blocked follower touching
    /// a failed robot goes round it ([`robust::detour`]); otherwise the right-hand rule turns
    /// the nominal input while the deadlock response is on ([`robust::symmetry_break`]).
    #[inline]
    fn break_symmetry(&self, nominal: Vec2, own: &OwnState, obs: &Observation) -> (Vec2, Memory) {
        let path = &self.leader_path;
        let p = &self.params;
        match robust::detour(
            nominal,
            own.role,
            own.position,
            own.phase,
            &own.memory,
            obs,
            path,
            p,
        ) {
            (Some(around), memory) => (around, memory),
            (None, memory) => robust::symmetry_break(nominal, &memory, p),
        }
    }

    /// The CBF half-planes `a · u ≤ b` this controller's QP keeps for a robot with state `own`
    /// and observation `obs` (written to `rows`, cleared first): Eq. (13) per neighbour and the
    /// obstacle CBF per observed obstacle; the robust methods add `safety_margin` to r_s and r_so,
    /// the sampled-data rows and, with leader priority, split each pair's budget; the actuation
    /// margin when set. No rows under `forces`. Without the noise margin (whose rows depend on
    /// the solution's bound `U`; see `controller/solve.rs`).
    pub fn safety_rows(&self, own: &OwnState, obs: &Observation, rows: &mut Vec<HalfPlane>) {
        let spec = self.method.spec();
        self.pass(spec, own, obs, None, rows);
        self.finish_rows(spec, own, obs, rows, None);
    }
}
