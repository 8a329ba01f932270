//! The one shape of a fault model: [`FaultModel`], its part of the `[faults]` table (keys,
//! setter, checks, report columns) and its hooks in the step, and what the hooks are handed.
//!
//! ```text
//!   start ─ per step: begin_step → observe (each robot) → decision → actuate → presence → … ─ report
//! ```
//! The simulation calls each hook of every model that is on, in the order of [`super::Faults`]'s
//! fields; a hook a model does not need keeps its default, which does nothing.

use super::{FaultKey, FaultReport, FaultTally, FaultValue};
use crate::config::{Integrator, Numerics};
use crate::geometry::Vec2;
use crate::methods::Method;
use crate::observation::Observation;
use crate::params::ModelParams;

/// One fault model of `[faults]` (`[faults.noise]`, `[faults.messages]`, …): the values of its
/// sub-table, which [`super::Faults::set`] and [`super::Faults::validate`] reach through this
/// trait, and its hooks in a run, each given the run-time [`FaultModel::State`] that
/// [`FaultModel::start`] built.
pub trait FaultModel {
    /// Its sub-table below `faults` (`noise`).
    const TABLE: &'static str;
    /// Its keys, paths below `faults` (`noise.position`), in the documented order.
    const KEYS: &'static [FaultKey];
    /// The [`FaultReport`] fields its [`FaultModel::report`] fills that are record columns
    /// (`runs.csv`), in their order there.
    const COLUMNS: &'static [&'static str] = &[];
    /// What it keeps during a run (`()`: nothing).
    type State;

    /// Whether it changes anything (off: a run is bit-identical to one without it).
    fn is_on(&self) -> bool;
    /// Set `key` (below its table: `position`) to `value`; the error is the reason (the caller
    /// adds the key path).
    fn set(&mut self, key: &str, value: &FaultValue) -> Result<(), String>;
    /// Check every value; the error is (key below its table, reason).
    fn check(&self) -> Result<(), (&'static str, String)>;

    /// Its state for a run (`None` when it is off, or has no hook that needs one).
    fn start(&self, run: &RunSetup<'_>) -> Option<Self::State>;
    /// Start of a step, before sensing.
    fn begin_step(&self, _state: &mut Self::State, _step: &mut StepStart<'_>) {}
    /// Perturb what a robot senses and receives (after sensing, before deciding).
    fn observe(&self, _state: &Self::State, _seen: &mut Seen<'_>) {}
    /// Whether it replaces the robot's decision (a failed robot's controller is off).
    fn decision(&self, _state: &Self::State, _step: usize, _robot: usize) -> DecisionOverride {
        DecisionOverride::Keep
    }
    /// The input the robot's actuators apply, from the one its controller decided.
    fn actuate(&self, _state: &Self::State, _step: usize, _robot: usize, _input: &mut Vec2) {}
    /// Whether a robot counts in the swarm measures at `step`.
    fn presence(&self, _state: &Self::State, _step: usize, _robot: usize) -> Presence {
        Presence::Running
    }
    /// Fill its fields of the run's [`FaultReport`] after `steps` steps.
    fn report(&self, _state: &Self::State, _end: &ReportEnd<'_>, _out: &mut FaultReport) {}
}

/// What a model starts a run from: the facts of the scenario it needs.
#[derive(Debug, Clone, Copy)]
pub struct RunSetup<'a> {
    /// The run's seed.
    pub seed: u64,
    /// Swarm size.
    pub robots: usize,
    /// The scenario's leader.
    pub leader: usize,
    /// The model parameters (`Tc`, mass, damping, …).
    pub params: &'a ModelParams,
    /// The discretization of Eq. (1).
    pub integrator: Integrator,
}

/// The state at the start of a step, as [`FaultModel::begin_step`] may read and change it.
#[derive(Debug)]
pub struct StepStart<'a> {
    /// The step.
    pub step: usize,
    /// Every robot's phase.
    pub phases: &'a [f64],
    /// Every robot's velocity.
    pub velocities: &'a mut [Vec2],
}

/// What is the same for every robot's observation in one step.
#[derive(Debug, Clone, Copy)]
pub struct StepFacts<'a> {
    /// The step.
    pub step: usize,
    /// The run's seed.
    pub seed: u64,
    /// Each robot's failure step (`usize::MAX`: never); empty when no robot can fail.
    pub fail_step: &'a [usize],
    /// The robot leading now.
    pub leader: usize,
    /// Its direction of movement.
    pub leader_heading: Vec2,
    /// The controller's method (whether received phases are predicted).
    pub method: Method,
    /// The model parameters (natural frequencies).
    pub params: &'a ModelParams,
    /// The leader's phase shift `c` of Eq. (16), under `cbf-cos` and the robust methods.
    pub phase_shift: Option<f64>,
    /// How `exp`/`atan2` are computed.
    pub numerics: Numerics,
}

/// One robot's observation, handed to every model's [`FaultModel::observe`].
#[derive(Debug)]
pub struct Seen<'a> {
    /// The step's facts.
    pub at: &'a StepFacts<'a>,
    /// The observing robot.
    pub robot: usize,
    /// What it observes (changed in place).
    pub observation: &'a mut Observation,
    /// Each neighbour's (relative position, index), in the observation's order; a model that
    /// removes a neighbour removes its entry too. Filled only where a model needs the indices
    /// (phase messages, failures).
    pub neighbors: &'a mut Vec<(Vec2, u32)>,
    /// What the models counted (per thread).
    pub tally: &'a mut FaultTally,
}

/// What [`FaultModel::decision`] does with a robot's decision.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecisionOverride {
    /// The controller decides.
    Keep,
    /// The controller is off: `u = 0`, the phase frozen (a failed robot).
    ControllerOff,
}

/// Whether a robot is in the swarm measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Presence {
    /// Running: in every measure.
    Running,
    /// Stopped: a still obstacle, in the pair distances and clearance only.
    Stopped,
    /// Removed from the world: in no measure.
    Gone,
}

/// What [`FaultModel::report`] reads at the end of a run.
#[derive(Debug, Clone, Copy)]
pub struct ReportEnd<'a> {
    /// Steps run.
    pub steps: usize,
    /// The control period (s).
    pub control_period: f64,
    /// What the models counted, summed over the run.
    pub tally: &'a FaultTally,
}
