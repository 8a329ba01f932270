//! The nominal rules of [`Nominal`] (what each method's row in `crate::methods` names): the
//! leader's and the followers' sums, from the terms the neighbour pass leaves.

use crate::config::Role;
use crate::controller::OwnState;
use crate::forces;
use crate::geometry::Vec2;
use crate::methods::{Nominal, perturbation_noise};
use crate::observation::Observation;
use crate::params::ModelParams;
use crate::path::PathFollower;
use crate::robust;

impl Nominal {
    /// û of the robot whose terms are `t`.
    #[inline(always)]
    pub(crate) fn input(self, t: &Terms<'_>) -> Vec2 {
        match (self, t.own.role) {
            (Nominal::Forces, Role::Leader) => t.trace + t.obstacle_force(),
            (Nominal::Forces, Role::Follower) => t.obstacle_force() + t.spacing() + t.gradient(),
            (Nominal::Paper, Role::Leader) => t.trace,
            (Nominal::Paper, Role::Follower) => t.gradient() + t.spacing() + t.perturbation(),
            (Nominal::Robust | Nominal::Yield, Role::Leader) => t.trace * t.leader_pace(),
            // A follower ahead of all its guides follows the path instead of the gradient.
            (Nominal::Robust, Role::Follower) => match t.ahead_guidance() {
                Some(g) => t.spacing() + g,
                None => t.gradient() + t.spacing() + t.lost_guidance(),
            },
            (Nominal::Yield, Role::Follower) => match t.ahead_guidance() {
                Some(g) => t.spacing() + t.yield_force() + g,
                None => t.gradient() + t.spacing() + t.yield_force() + t.lost_guidance(),
            },
        }
    }
}

/// What a nominal rule reads: the robot, its observation, the controller's parameters and path,
/// and the neighbour pass's sums (for followers; zero for the leader).
pub(crate) struct Terms<'a> {
    pub(crate) own: &'a OwnState,
    pub(crate) obs: &'a Observation,
    pub(crate) params: &'a ModelParams,
    pub(crate) path: &'a PathFollower,
    /// `u_trace` (zero for a follower).
    pub(crate) trace: Vec2,
    /// Eq. (9)'s sum before its normalization (towards the queue point under leader priority).
    pub(crate) gradient: Vec2,
    /// Eq. (4)'s sum before `k_F`.
    pub(crate) spacing: Vec2,
    /// The seed of the perturbation, when the method draws one.
    pub(crate) seed: Option<u64>,
}

impl Terms<'_> {
    /// f^P, Eq. (9).
    #[inline(always)]
    fn gradient(&self) -> Vec2 {
        forces::phase_gradient_from_sum(self.gradient, self.params)
    }
    /// f^F, Eq. (4).
    #[inline(always)]
    fn spacing(&self) -> Vec2 {
        self.spacing * self.params.k_f
    }
    /// f^O, Eq. (3).
    #[inline]
    fn obstacle_force(&self) -> Vec2 {
        forces::obstacle_force(&self.obs.obstacles, self.params)
    }
    /// The draw of [`perturbation_noise`] for this robot and period (zero without one).
    #[inline(always)]
    fn perturbation(&self) -> Vec2 {
        self.seed.map_or(Vec2::ZERO, |seed| {
            perturbation_noise(
                seed,
                self.own.step,
                self.own.robot,
                self.params.perturbation,
            )
        })
    }
    #[inline]
    fn leader_pace(&self) -> f64 {
        robust::leader_pace(self.obs, self.params)
    }
    #[inline]
    fn yield_force(&self) -> Vec2 {
        robust::yield_force(self.obs, self.params)
    }
    /// [`robust::ahead_guidance`].
    #[inline]
    fn ahead_guidance(&self) -> Option<Vec2> {
        let own = self.own;
        robust::ahead_guidance(own.phase, own.position, self.obs, self.path, self.params)
    }
    #[inline]
    fn lost_guidance(&self) -> Vec2 {
        let own = self.own;
        robust::lost_guidance(own.phase, own.position, self.obs, self.path, self.params)
    }
}
