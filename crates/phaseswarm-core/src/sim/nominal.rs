//! Bring your own nominal controller: the caller's û replaces the nominal input of Eq. (14)
//! (or Eq. (2)'s sum) for one step, and every robot's CBF-QP (Eq. 15) still filters it — the
//! safety filter as a library.
//!
//! Everything else of the step is unchanged: robots sense as usual, phases follow Eq. (8), the
//! leader's path progress advances, metrics and the diagnosis are fed as by
//! [`Simulation::step`].

use super::{Observer, Simulation, StepOutcome};
use crate::geometry::Vec2;

/// Why [`Simulation::step_with_nominal`] refused a nominal input (the state is unchanged).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NominalError {
    /// Not one input per robot.
    #[error("nominal inputs: got {got}, the swarm has {expected} robots (one 2-D input per robot)")]
    Length {
        /// Number of robots.
        expected: usize,
        /// Number of inputs given.
        got: usize,
    },
    /// A NaN or infinite component.
    #[error("nominal input of robot {robot} is not finite: ({x}, {y})")]
    NonFinite {
        /// The first robot with a non-finite input.
        robot: usize,
        /// Its x component.
        x: f64,
        /// Its y component.
        y: f64,
    },
}

impl Simulation {
    /// One [`Simulation::step`] in which robot `i`'s nominal input is `nominal[i]` instead of
    /// Eq. (14)'s; the method's CBF half-planes and QP still filter it (see
    /// [`crate::Controller::filter`]). An empty `nominal` is a plain [`Simulation::step`].
    ///
    /// Errors (and changes nothing) when `nominal` does not have one finite input per robot.
    pub fn step_with_nominal(
        &mut self,
        nominal: &[Vec2],
        observer: &mut dyn Observer,
    ) -> Result<StepOutcome, NominalError> {
        let n = self.state.positions.len();
        if !nominal.is_empty() && nominal.len() != n {
            return Err(NominalError::Length {
                expected: n,
                got: nominal.len(),
            });
        }
        if let Some(robot) = nominal.iter().position(|u| !u.is_finite()) {
            let u = nominal[robot];
            return Err(NominalError::NonFinite {
                robot,
                x: u.x,
                y: u.y,
            });
        }
        self.work.nominal.clear();
        self.work.nominal.extend_from_slice(nominal);
        let outcome = self.step(observer);
        self.work.nominal.clear();
        Ok(outcome)
    }
}
