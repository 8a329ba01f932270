//! The coupled oscillators: Eq. (8) phase dynamics, Eq. (10) natural frequencies, Eq. (16) the
//! asymmetric phase shift followers observe on the leader.

use crate::config::{Numerics, Role};
use crate::geometry::Vec2;
use crate::observation::NeighborObs;
use crate::params::ModelParams;

/// Eq. (10): `Ω_i = Ω_0 + Ω_L` for the leader, `Ω_0` for followers.
#[inline]
pub fn natural_frequency(role: Role, p: &ModelParams) -> f64 {
    match role {
        Role::Leader => p.omega_0 + p.omega_l,
        Role::Follower => p.omega_0,
    }
}

/// Eq. (8) with linear coupling:
/// `φ̇_i = Ω_i + κ/|N_i| Σ_{j∈N_i} (ⁱφ_j − φ_i)`, and `φ̇_i = Ω_i` when `N_i` is empty.
/// `N_i` is the neighbours whose phase is known ([`NeighborObs::phase_known`]; all of them
/// without `faults.messages` or failures).
#[inline]
pub fn phase_rate(own_phase: f64, omega: f64, kappa: f64, neighbors: &[NeighborObs]) -> f64 {
    let mut known = 0usize;
    let sum: f64 = neighbors
        .iter()
        .filter(|n| n.phase_known())
        .map(|n| {
            known += 1;
            n.phase - own_phase
        })
        .sum();
    phase_rate_from_sum(sum, known, omega, kappa)
}

/// Eq. (8) from its sum `Σ (φ_j − φ_i)` over the `known` neighbours whose phase is known: `ω`
/// when there are none.
#[inline]
pub(crate) fn phase_rate_from_sum(sum: f64, known: usize, omega: f64, kappa: f64) -> f64 {
    if known == 0 {
        return omega;
    }
    omega + kappa * sum / known as f64
}

/// Eq. (16): follower `i` observes the leader's phase as `φ_l + c |θ_li|`, where
/// `θ_li ∈ [−π, π]` is the signed angle from the leader's direction of movement `heading` to
/// `x_i − x_l` (`follower_from_leader`). Only `|θ_li|` enters, so the sign convention is moot.
/// `θ_li` by the platform's `atan2` ([`Numerics::Exact`]); [`observed_leader_phase_with`]
/// takes the choice.
#[inline]
pub fn observed_leader_phase(
    leader_phase: f64,
    c: f64,
    heading: Vec2,
    follower_from_leader: Vec2,
) -> f64 {
    observed_leader_phase_with(
        leader_phase,
        c,
        heading,
        follower_from_leader,
        Numerics::Exact,
    )
}

/// [`observed_leader_phase`] with `atan2` computed as `numerics` says ([`Numerics::Fast`]:
/// [`crate::fastmath::atan2`]).
#[inline]
pub fn observed_leader_phase_with(
    leader_phase: f64,
    c: f64,
    heading: Vec2,
    follower_from_leader: Vec2,
    numerics: Numerics,
) -> f64 {
    let theta = numerics.atan2(
        heading.cross(follower_from_leader),
        heading.dot(follower_from_leader),
    );
    leader_phase + c * theta.abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn nb(phase: f64) -> NeighborObs {
        NeighborObs {
            rel_position: Vec2::new(1.0, 0.0),
            rel_velocity: Vec2::ZERO,
            phase,
            role: Role::Follower,
        }
    }

    #[test]
    fn eq8_linear_coupling() {
        assert_eq!(phase_rate(1.0, 0.4, 11.5, &[]), 0.4);
        let r = phase_rate(1.0, 0.4, 10.0, &[nb(2.0), nb(0.5)]);
        assert!((r - (0.4 + 10.0 * (1.0 - 0.5) / 2.0)).abs() < 1e-15);
        // An unknown phase is left out of the sum and of the count.
        let unknown = nb(crate::observation::PHASE_UNKNOWN);
        assert_eq!(phase_rate(1.0, 0.4, 10.0, &[nb(2.0), unknown, nb(0.5)]), r);
        assert_eq!(phase_rate(1.0, 0.4, 10.0, &[unknown]), 0.4);
    }

    #[test]
    fn eq10_and_eq16() {
        let p = ModelParams::default();
        assert!((natural_frequency(Role::Leader, &p) - 0.44).abs() < 1e-15);
        assert_eq!(natural_frequency(Role::Follower, &p), 0.4);
        let h = Vec2::new(1.0, 0.0);
        assert_eq!(observed_leader_phase(2.0, 0.3, h, Vec2::new(1.0, 0.0)), 2.0);
        assert!(
            (observed_leader_phase(2.0, 0.3, h, Vec2::new(-1.0, 0.0)) - (2.0 + 0.3 * PI)).abs()
                < 1e-15
        );
        let side = observed_leader_phase(2.0, 0.3, h, Vec2::new(0.0, -3.0));
        assert!((side - (2.0 + 0.3 * PI / 2.0)).abs() < 1e-15);
        assert_eq!(
            side,
            observed_leader_phase(2.0, 0.3, h, Vec2::new(0.0, 3.0))
        );
        for k in 0..100 {
            let a = k as f64 * 0.37;
            let (rel, h) = (Vec2::new(a.cos(), a.sin()) * 2.5, Vec2::new(0.6, -0.8));
            let exact = observed_leader_phase(2.0, 0.3, h, rel);
            let with = |n| observed_leader_phase_with(2.0, 0.3, h, rel, n);
            assert_eq!(with(Numerics::Exact), exact);
            assert!((with(Numerics::Fast) - exact).abs() < 1e-15);
        }
    }
}
