//! # phaseswarm-core
//!
//! The model and simulator of the paper *Control Input Design for a Robot Swarm Maintaining
//! Safety Distances in Crowded Environment*, Symmetry 13(3):478 (2021),
//! [doi:10.3390/sym13030478](https://doi.org/10.3390/sym13030478) (a CBF-constrained swarm
//! guided through a narrow passage by an asymmetric global order from coupled oscillators); every
//! equation, section and figure number in this workspace is that paper's. N disc robots with
//! dynamics
//! `m ẍ + η ẋ = u` (Eq. 1), virtual forces (Eq. 3, 4, 9), a coupled oscillator per robot
//! (Eq. 8, 10, 16), and a per-robot QP that keeps the nominal input (Eq. 14) inside CBF
//! half-planes (Eq. 11–13, 15).
//!
//! Pure and deterministic: no files, no plotting. Its only threads are the optional rayon pool
//! of [`sim::Simulation::set_threads`], whose results are bit-identical to one thread.
//! Bit-exactness across machines assumes the same platform maths library (`exp`, `atan2`).
//!
//! The step, as data flows ([`sim::Simulation::step`]; [`sim::Simulation::run`] loops over it):
//! 1. **sense** ([`sense`]) — each robot's [`observation::Observation`]: neighbours within r_v
//!    (relative position and velocity, observed phase, role) and obstacle surface points;
//! 2. **decide** ([`controller::Controller::decide`]) — phase rate (Eq. 8), nominal input
//!    (Eq. 2 or 14), CBF half-planes (Eq. 13 and the obstacle CBF), QP (Eq. 15); a function of
//!    the observation only;
//! 3. **measure** ([`metrics`], [`diagnosis`], [`gate`]) — swarm measures of the state the robots
//!    decided on, folded into the run's metrics, failure diagnosis and crossings of its gate;
//! 4. **record** ([`sim::Observer`]) — the measures and frames at the output interval;
//! 5. **apply** ([`dynamics`]) — integrate every robot from the same snapshot.
//!
//! The named choices of a run are in [`config`]; the built-in scenes in [`scenes`]; a
//! [`Scenario`] is validated (every obstacle included) before a [`Simulation`] starts, so bad
//! input is an `Err`, never a panic.

pub mod config;
pub mod geometry;
pub mod obstacles;
pub mod params;
pub mod qp;

pub use geometry::Vec2;
pub mod record;
pub mod scenario;
pub use scenario::scenes;

pub use config::{Integrator, Numerics, ObstacleCbf, Role};
pub use methods::Method;
pub use obstacles::Obstacle;
pub use params::ModelParams;
pub use record::{Frame, QpTag, RobotSample, SeriesRow};
pub use scenario::Scenario;
pub mod cbf;
pub mod controller;
pub mod diagnosis;
pub mod dynamics;
pub mod fastmath;
pub mod faults;
pub mod forces;
pub mod gate;
pub(crate) mod hash;
pub mod methods;
pub mod metrics;
pub mod neighbors;
pub mod observation;
pub mod oscillator;
pub mod pair;
pub mod path;
pub mod robust;
pub mod sampled;
pub mod sense;
pub mod sim;
pub mod takeover;
pub(crate) mod validation;

pub use controller::{Controller, Decision, OwnState};
pub use metrics::RunMetrics;
pub use sim::{NominalError, Observer, Recorder, Simulation, StageTimes, StepOutcome};
