//! Sampled-data safety rows of the robust methods: a one-period guarantee on the true distance
//! under the zero-order hold of Eq. (1), instead of a chosen margin.
//!
//! The CBF rows of Eq. (13) and the obstacle CBF impose a continuous-time condition at the
//! sampling instants only. Under the zero-order hold the pair can end a period inside the barrier:
//! a robot sliding past another at a contact loses about `0.4 v_t² Tc²/r_s` (0.2 mm at 1 m/s).
//! The robust methods therefore tighten each of their rows with the exact one-period prediction
//! of the distance, which is linear in the input.
//!
//! # The pair row
//! For robots *i*, *j* with `q₁ = x_j − x_i`, `q₂ = ẋ_j − ẋ_i`, `ρ = ‖q₁‖` and `n = q₁/ρ` at the
//! sampling instant, and inputs `u_i`, `u_j` held over the period, Eq. (1) gives exactly
//! ```text
//!   q₁(t) = q₁ + φ₁(t) q₂ + φ₂(t) (u_j − u_i)/m,   φ₁(t) = (1 − e^{−αt})/α,   φ₂(t) = (t − φ₁(t))/α,
//! ```
//! with `α = η/m`. By Cauchy–Schwarz `‖q₁(t)‖ ≥ n · q₁(t)`, so the distance after one period is at
//! least
//! ```text
//!   p(Tc) = ρ + φ₁ n·q₂ + (φ₂/m) n·(u_j − u_i),        φ₁ = φ₁(Tc), φ₂ = φ₂(Tc),
//! ```
//! an affine function of the inputs. The discrete-time barrier asks that the excess over
//! `r̄_s = r_s + safety_margin` shrink by at most the fraction `λ = min(1, γ Tc)` per period,
//! `p(Tc) − r̄_s ≥ (1 − λ)(ρ − r̄_s)` (the sampled counterpart of Eq. (12)'s `ḣ ≥ −γ h`; `λ = 1`
//! would ask for the whole correction within one period, with inputs 1/λ times larger). Robot *i*
//! keeps its share `w` of the budget `B_p = λ (ρ − r̄_s) + φ₁ n·q₂`,
//! ```text
//!   (φ₂/m) n · u_i ≤ w B_p,
//! ```
//! and robot *j* its share `1 − w` with `n → −n` (the shares of [`crate::robust::pair_share`]; ½
//! without leader priority; a failed neighbour holds `u_j = 0` and leaves the whole budget). The two
//! rows add up to `p(Tc) − r̄_s ≥ (1 − λ)(ρ − r̄_s)`, so by induction **a pair that starts at or
//! beyond `r̄_s` stays at or beyond `r_s + safety_margin` at every sampling instant** at which both
//! robots' QPs are solved. The row has the same normal `n` as the pair's CBF row, so the two are
//! merged into one (the tighter offset): no row is added to the QP.
//!
//! # The obstacle row
//! Every obstacle is convex, so the distance `d` to it is a convex function of the position and
//! `d(x') ≥ d(x) + ∇d(x)·(x' − x)` (the tangent half-plane at the nearest point holds the whole
//! obstacle on its far side). With `x(Tc) − x = φ₁ ẋ + φ₂ u/m`, the row
//! `−(φ₂/m) ∇d · u ≤ λ (d − r̄_so) + φ₁ ∇d·ẋ` gives `d − r̄_so ≥ (1 − λ)(d₀ − r̄_so)` at the next
//! instant, so `d ≥ r_so + safety_margin` at every instant; it shares its normal with the
//! obstacle CBF row and is merged into it.
//!
//! # Between the instants
//! Along the fixed direction `n`, `p(t) = ρ + φ₁(t) n·q₂ + φ₂(t) a/m` with `a = n·(u_j − u_i)`, and
//! `ρ(t) ≥ p(t)`. `φ₂(t)/φ₂(Tc) ≤ φ₁(t)/φ₁(Tc) = s ∈ [0, 1]`, so for `a ≤ 0`,
//! `p(t) − r̄_s ≥ (1 − s)(ρ − r̄_s) + s (p(Tc) − r̄_s) ≥ 0`: the distance stays above `r̄_s` for the
//! whole period. For `a > 0` (the pair brakes), `p(t) ≥ ρ + φ₁ min(0, n·q₂)`, which stays above
//! `r̄_s` when `ρ − r̄_s ≥ −φ₁ n·q₂`: a condition on the state at the instant, not on the inputs,
//! which holds whenever the pair's barrier of Eq. (11), `h = ρ + Tc n·q₂ − r̄_s`, is ≥ 0
//! (`φ₁ < Tc`). The same holds for obstacles.
//!
//! # Observation errors
//! With the robust margin ([`RobustMargin`], bounds `ε_x`, `ε_v`, `ε_o` on the errors' norms,
//! `ν = min(2, 2ε/ρ̃)` on `‖n − ñ‖`, and `U ≥ ‖u‖`), the same steps as for the CBF rows give the
//! row from the noisy observation lowered by `w (λ ε_x + φ₁ (ε_v + ν ‖q̃₂‖))` in its offset and by
//! `(φ₂/m) ν U` for its direction (obstacles: `λ ε_o + φ₁ ν_o ‖ẋ‖` and `(φ₂/m) ν_o U`), which
//! implies the row of the true observation.
//!
//! # Relaxed steps
//! A relaxed QP satisfies its normalized rows to within its relaxation `t*` (N): `n·u_i` may exceed
//! its bound by `t*`. The pair's distance at the next instant then stays at least
//! `r̄_s + (1 − λ)(ρ − r̄_s) − (φ₂/m)(t*_i + t*_j)` (with Table 1, `φ₂/m` = 0.176 mm/N), which is
//! what the `safety_margin` buffer absorbs. Obstacle rows are not relaxed by the robust methods
//! ([`crate::qp::solve_prioritized`]), except when the obstacle rows and the input bound have no
//! common point.
//!
//! The guarantee assumes the exact zero-order hold (`integrator = "zoh"`, the default) and the
//! model's `m`, `η`; under `integrator = "euler"` the rows are the same and nothing is proven.

use crate::cbf::RobustMargin;
use crate::config::Role;
use crate::geometry::Vec2;
use crate::observation::{NeighborObs, Observation, ObstacleObs};
use crate::params::ModelParams;
use crate::qp::HalfPlane;

/// The zero-order-hold coefficients of one period: `φ₁ = (1 − e^{−αTc})/α` and
/// `φ₂ = (Tc − φ₁)/α`, `α = η/m` (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Hold {
    /// Weight of the velocity in the displacement over one period (s).
    pub(crate) phi1: f64,
    /// Weight of `u/m` in the displacement over one period (s²).
    pub(crate) phi2: f64,
    /// The decay `λ = min(1, γ Tc)` of the discrete-time barrier: the distance's excess over
    /// `r̄` may shrink by at most this fraction per period (module docs).
    pub(crate) decay: f64,
}

impl Hold {
    /// The coefficients for `p`'s `Tc`, `m` and `η`.
    pub fn new(p: &ModelParams) -> Hold {
        let tc = p.control_period;
        let alpha = p.damping_rate();
        let x = alpha * tc;
        // φ₁ = Tc (1 − e^{−x})/x and φ₂ = Tc² (x − 1 + e^{−x})/x²; series for small x, where
        // the closed forms cancel.
        let (f1, f2) = if x < 1e-4 {
            (1.0 - x / 2.0 + x * x / 6.0, 0.5 - x / 6.0 + x * x / 24.0)
        } else {
            let e = (-x).exp_m1(); // e^{−x} − 1
            (-e / x, (x + e) / (x * x))
        };
        Hold {
            phi1: tc * f1,
            phi2: tc * tc * f2,
            decay: (p.gamma * tc).clamp(0.0, 1.0),
        }
    }

    /// The displacement over one period of a robot with velocity `v` and input `u` (m), exactly
    /// as Eq. (1)'s zero-order hold (the tests' reference).
    #[cfg(test)]
    pub(crate) fn displacement(&self, v: Vec2, u: Vec2, p: &ModelParams) -> Vec2 {
        v * self.phi1 + u * (self.phi2 / p.mass)
    }
}

/// The bound on `n · u_i` of robot *i*'s sampled-data row for neighbour `nb` (as observed), with
/// share `share` of the pair's budget: `(w (B_p − M) m/φ₂) − ν U` (module docs; `M`, `ν U` only
/// with a margin). `p` carries `r_s + safety_margin`.
#[inline]
pub(crate) fn pair_bound(
    nb: &NeighborObs,
    p: &ModelParams,
    hold: &Hold,
    share: f64,
    margin: Option<&RobustMargin>,
) -> f64 {
    let (q1, q2) = (nb.rel_position, nb.rel_velocity);
    let rho = q1.norm();
    let nq2 = q1.dot(q2) / rho;
    let mut budget = hold.decay * (rho - p.safety_distance) + hold.phi1 * nq2;
    let mut direction = 0.0;
    if let Some(m) = margin {
        let nu = (2.0 * m.eps_position / rho).min(2.0);
        budget -= hold.decay * m.eps_position + hold.phi1 * (m.eps_velocity + nu * q2.norm());
        direction = nu * m.u_bound;
    }
    share * budget * p.mass / hold.phi2 - direction
}

/// The bound on `−∇d · u` of the sampled-data row for obstacle `o` (as observed) of a robot
/// with velocity `velocity`: `(B_p − M) m/φ₂ − ν_o U` with `B_p = d − r̄_so + φ₁ ∇d·ẋ` (module
/// docs). `p` carries `r_so + safety_margin`.
#[inline]
pub(crate) fn obstacle_bound(
    o: &ObstacleObs,
    velocity: Vec2,
    p: &ModelParams,
    hold: &Hold,
    margin: Option<&RobustMargin>,
) -> f64 {
    let d = o.distance;
    let mut budget =
        hold.decay * (d - p.obstacle_safety_distance) + hold.phi1 * o.normal.dot(velocity);
    let mut direction = 0.0;
    if let Some(m) = margin {
        let nu = if d > 0.0 {
            (2.0 * m.eps_obstacle / d).min(2.0)
        } else {
            2.0
        };
        budget -= hold.decay * m.eps_obstacle + hold.phi1 * nu * velocity.norm();
        direction = nu * m.u_bound;
    }
    budget * p.mass / hold.phi2 - direction
}

/// Tighten the CBF rows of a robust method (`rows`: one per neighbour of `obs`, in order, then
/// one per observed obstacle, as the controller builds them) with the sampled-data rows: each
/// row's offset becomes the smaller of its own and `‖a‖` times the sampled-data bound (the two
/// rows share their normal). `p` carries `r_s + safety_margin` and `r_so + safety_margin`;
/// `priority` says whether pairs are split by [`crate::robust::pair_share`] (else ½).
pub fn tighten(
    rows: &mut [HalfPlane],
    role: Role,
    velocity: Vec2,
    obs: &Observation,
    p: &ModelParams,
    priority: bool,
    margin: Option<&RobustMargin>,
) {
    let hold = Hold::new(p);
    let n = obs.neighbors.len();
    let (pairs, obstacles) = rows.split_at_mut(n.min(rows.len()));
    for (k, (row, nb)) in pairs.iter_mut().zip(&obs.neighbors).enumerate() {
        let share = if obs.neighbor_failed(k) {
            1.0
        } else if priority {
            crate::robust::pair_share(role, nb.role, p)
        } else {
            0.5
        };
        let bound = pair_bound(nb, p, &hold, share, margin);
        row.b = row.b.min(row.a.norm() * bound);
    }
    for (row, o) in obstacles.iter_mut().zip(&obs.obstacles) {
        let bound = obstacle_bound(o, velocity, p, &hold, margin);
        row.b = row.b.min(row.a.norm() * bound);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Integrator;
    use crate::dynamics::Discretization;

    /// φ₁ and φ₂ are the zero-order hold's: the displacement matches `Discretization::step`.
    #[test]
    fn hold_matches_the_discretization() {
        for (m, eta, tc) in [(1.0, 20.0, 0.02), (2.5, 3.0, 0.05), (1.0, 0.5, 0.02)] {
            let p = ModelParams {
                mass: m,
                damping: eta,
                control_period: tc,
                ..ModelParams::default()
            };
            let hold = Hold::new(&p);
            let disc = Discretization::new(&p, Integrator::Zoh);
            let (x0, v0, u) = (
                Vec2::new(0.3, -0.2),
                Vec2::new(0.7, 0.1),
                Vec2::new(-5.0, 2.0),
            );
            let (x1, _) = disc.step(x0, v0, u);
            let d = hold.displacement(v0, u, &p);
            assert!(
                ((x1 - x0) - d).norm() <= 1e-12 * (1.0 + d.norm()),
                "m {m} η {eta} Tc {tc}: {:?} vs {d:?}",
                x1 - x0
            );
        }
    }
}
