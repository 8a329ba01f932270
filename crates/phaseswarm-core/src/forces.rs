//! Virtual forces: f^O (Eq. 3), f^F (Eq. 4), f^P (Eq. 9). Each is a function of one robot's
//! observation only.

use crate::config::Numerics;
use crate::geometry::Vec2;
use crate::observation::{NeighborObs, ObstacleObs};
use crate::params::ModelParams;

/// Eq. (3): repulsion from the nearest point of the nearest observed obstacle,
/// `f^O = −k_O (d_o² − ‖x_io‖²)/d_o² · x_io/‖x_io‖` when `‖x_io‖ < d_o`, else 0.
///
/// `x_io/‖x_io‖` is minus the outward normal; the distance is the centre-to-surface distance
/// (clamped at 0 inside a closed shape, where the force is the largest).
pub fn obstacle_force(obstacles: &[ObstacleObs], p: &ModelParams) -> Vec2 {
    let Some(nearest) = obstacles
        .iter()
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
    else {
        return Vec2::ZERO;
    };
    let d = nearest.distance.max(0.0);
    let d_o = p.avoid_distance;
    if d >= d_o {
        return Vec2::ZERO;
    }
    nearest.normal * (p.k_o * (d_o * d_o - d * d) / (d_o * d_o))
}

/// Eq. (4): spacing/cohesion,
/// `f^F = −k_F Σ_j (1/‖d_ij‖³ − 1/‖d_ij‖²) e^{−‖d_ij‖} d_ij` with `d_ij = x_ij / r_c`:
/// repulsion inside r_c, attraction outside, zero at r_c (Appendix A). `e^{−r}` by the
/// platform's `exp` ([`Numerics::Exact`]); [`spacing_force_with`] takes the choice.
pub fn spacing_force(neighbors: &[NeighborObs], p: &ModelParams) -> Vec2 {
    spacing_force_with(neighbors, p, Numerics::Exact)
}

/// [`spacing_force`] with `e^{−r}` computed as `numerics` says ([`Numerics::Fast`]:
/// [`crate::fastmath::exp`]). The choice is made once, outside the loop over neighbours.
#[inline]
pub fn spacing_force_with(neighbors: &[NeighborObs], p: &ModelParams, numerics: Numerics) -> Vec2 {
    match numerics {
        Numerics::Exact => spacing_sum(neighbors, p, f64::exp),
        Numerics::Fast => spacing_sum(neighbors, p, crate::fastmath::exp),
    }
}

/// The sum of Eq. (4) with the given `exp`.
#[inline(always)]
fn spacing_sum(neighbors: &[NeighborObs], p: &ModelParams, exp: impl Fn(f64) -> f64) -> Vec2 {
    let inv_rc = 1.0 / p.standard_distance;
    let mut f = Vec2::ZERO;
    for n in neighbors {
        if let Some(t) = spacing_term(n.rel_position * inv_rc, &exp) {
            f -= t;
        }
    }
    f * p.k_f
}

/// One neighbour's term of Eq. (4)'s sum before `−k_F`: `(1/‖d‖³ − 1/‖d‖²) e^{−‖d‖} d` for
/// `d = x_ij / r_c` (`None` for `d = 0`, which adds nothing), with `exp` for `e^x`.
#[inline(always)]
pub(crate) fn spacing_term(d: Vec2, exp: impl Fn(f64) -> f64) -> Option<Vec2> {
    let r = d.norm();
    if r == 0.0 {
        return None;
    }
    let inv = 1.0 / r;
    Some(d * ((inv * inv * inv - inv * inv) * exp(-r)))
}

/// Eq. (9): the phase-gradient force,
/// `f^P = k_P F/‖F‖`, `F = Σ_j (ⁱφ_j − φ_i) x_ij/‖x_ij‖`, and 0 when `‖F‖ ≤ 1e-12`; the sum
/// is over the neighbours whose phase is known ([`NeighborObs::phase_known`]).
pub fn phase_gradient_force(own_phase: f64, neighbors: &[NeighborObs], p: &ModelParams) -> Vec2 {
    let mut big_f = Vec2::ZERO;
    for n in neighbors {
        let r = n.rel_position.norm();
        if r == 0.0 || !n.phase_known() {
            continue;
        }
        big_f += n.rel_position * ((n.phase - own_phase) / r);
    }
    phase_gradient_from_sum(big_f, p)
}

/// Eq. (9) from its un-normalized sum `F = Σ_j (φ_j − φ_i) x_ij/‖x_ij‖`: `k_P F/‖F‖`, or zero
/// when `‖F‖ ≤ 1e-12`.
#[inline]
pub(crate) fn phase_gradient_from_sum(big_f: Vec2, p: &ModelParams) -> Vec2 {
    big_f.try_unit(1e-12).map_or(Vec2::ZERO, |u| u * p.k_p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Role;

    fn nb(x: f64, y: f64, phase: f64) -> NeighborObs {
        NeighborObs {
            rel_position: Vec2::new(x, y),
            rel_velocity: Vec2::ZERO,
            phase,
            role: Role::Follower,
        }
    }

    #[test]
    fn spacing_vanishes_at_rc_repels_inside_attracts_outside() {
        let p = ModelParams::default();
        assert!(spacing_force(&[nb(1.0, 0.0, 0.0)], &p).norm() < 1e-14);
        assert!(spacing_force(&[nb(0.0, 1.0, 0.0)], &p).norm() < 1e-14);
        let inside = spacing_force(&[nb(0.8, 0.0, 0.0)], &p);
        assert!(inside.x < 0.0 && inside.y == 0.0);
        // Closed form at r = 0.8: −k_F (1/r³ − 1/r²) e^{−r} r.
        let r: f64 = 0.8;
        let expect = -40.0 * (1.0 / r.powi(3) - 1.0 / r.powi(2)) * (-r).exp() * r;
        assert!((inside.x - expect).abs() < 1e-12);
        let outside = spacing_force(&[nb(1.3, 0.0, 0.0)], &p);
        assert!(outside.x > 0.0);
    }

    #[test]
    fn spacing_force_fast_is_close_and_exact_is_the_default() {
        let p = ModelParams::default();
        let nbs: Vec<NeighborObs> = (0..40)
            .map(|k| {
                let a = k as f64 * 0.7;
                let r = 0.2 + 0.06 * k as f64;
                nb(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect();
        let exact = spacing_force(&nbs, &p);
        assert_eq!(spacing_force_with(&nbs, &p, Numerics::Exact), exact);
        let fast = spacing_force_with(&nbs, &p, Numerics::Fast);
        // Each term's e^{-r} is within 2 ulp: the sum agrees to rounding of the terms.
        let scale: f64 = nbs.iter().map(|n| spacing_force(&[*n], &p).norm()).sum();
        assert!(
            (fast - exact).norm() <= 1e-14 * scale,
            "{fast:?} vs {exact:?}"
        );
        assert_eq!(spacing_force_with(&[], &p, Numerics::Fast), Vec2::ZERO);
    }

    #[test]
    fn phase_gradient_points_up_the_gradient_with_magnitude_kp() {
        let p = ModelParams::default();
        let f = phase_gradient_force(1.0, &[nb(1.0, 0.0, 2.0), nb(-1.0, 0.0, 0.5)], &p);
        assert!((f - Vec2::new(4.0, 0.0)).norm() < 1e-14);
        assert_eq!(
            phase_gradient_force(1.0, &[nb(1.0, 0.0, 1.0)], &p),
            Vec2::ZERO
        );
        assert_eq!(phase_gradient_force(1.0, &[], &p), Vec2::ZERO);
        let unknown = nb(-1.0, 0.0, crate::observation::PHASE_UNKNOWN);
        assert_eq!(
            phase_gradient_force(1.0, &[nb(1.0, 0.0, 2.0), unknown], &p),
            f
        );
    }

    #[test]
    fn obstacle_force_profile() {
        let p = ModelParams::default();
        let o = |d: f64| ObstacleObs {
            rel_point: Vec2::new(-d, 0.0),
            distance: d,
            normal: Vec2::new(1.0, 0.0),
            inv_rho: 0.0,
        };
        assert_eq!(obstacle_force(&[o(0.6)], &p), Vec2::ZERO);
        assert_eq!(obstacle_force(&[o(0.5)], &p), Vec2::ZERO);
        let f = obstacle_force(&[o(0.25), o(0.4)], &p);
        assert!((f.x - 40.0 * 0.75).abs() < 1e-12 && f.y == 0.0);
        assert_eq!(obstacle_force(&[o(0.0)], &p), Vec2::new(40.0, 0.0));
    }
}
