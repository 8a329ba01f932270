//! Control barrier functions as half-planes `a · u_i ≤ b` on robot `i`'s input.
//!
//! ## Between robots: Eq. (11)–(13)
//! With `q₁ = x_ij`, `q₂ = ẋ_ij`, `ρ = ‖q₁‖`, `n = q₁/ρ`, Eq. (11) is the look-ahead safety function
//! ```text
//!   h(q) = ρ + Tc n·q₂ − r_s.
//! ```
//! Its gradient: `∂h/∂q₁ = n + Tc (I − n nᵀ) q₂ / ρ`, `∂h/∂q₂ = Tc n`. The relative dynamics of
//! Eq. (12) are `q̇₁ = q₂`, `q̇₂ = −(η/m) q₂ + (u_j − u_i)/m`, so
//! ```text
//!   L_f h = n·q₂ + Tc (‖q₂‖² − (n·q₂)²)/ρ − Tc (η/m) n·q₂,     L_g h = (Tc/m) nᵀ.
//! ```
//! Eq. (13), `L_f h − 2 L_g h u_i + γ h ≥ 0`, is robot `i`'s half of the pair condition
//! `L_f h + L_g h (u_j − u_i) + γ h ≥ 0` (the factor 2 splits it reciprocally: if both robots take
//! their half, the pair condition holds, since `L_f h` and `h` are symmetric in `i, j`):
//! ```text
//!   a = (2 Tc/m) n,    b = L_f h + γ h.
//! ```
//!
//! ## Obstacles (our reading; the paper lists r_so but does not write the CBF)
//! The same look-ahead form on the centre-to-surface distance `d(x_i)`:
//! `h_o = d + Tc ḋ − r_so`, `ḋ = ∇d · ẋ_i`, with factor 1 because the obstacle does not move.
//! With `n = ∇d` and the Hessian of the distance `∇²d = (I − n nᵀ)/ρ` (`1/ρ = 0` on a flat face,
//! `ρ = d` at a corner, `ρ = d + R` outside a circle — see [`crate::obstacles`]),
//! `ḣ_o = n·v + Tc (‖v‖² − (n·v)²)/ρ + Tc n·(u − η v)/m`, and `ḣ_o + γ h_o ≥ 0` reads
//! ```text
//!   a = −(Tc/m) n,    b = (1 − Tc η/m) n·v + Tc (‖v‖² − (n·v)²)/ρ + γ h_o.
//! ```
//! [`ObstacleCbf::FixedPoint`] is the cruder reading that treats the nearest point as a fixed
//! point: the same rows with `1/ρ = 1/d` everywhere (Eq. 11 against a motionless point).

use crate::config::ObstacleCbf;
use crate::geometry::Vec2;
use crate::observation::{NeighborObs, ObstacleObs};
use crate::params::ModelParams;
use crate::qp::HalfPlane;

/// Eq. (11): `h(q) = ‖q₁‖ + Tc q₂·q₁/‖q₁‖ − r_s`.
#[inline]
pub fn robot_barrier(rel_position: Vec2, rel_velocity: Vec2, p: &ModelParams) -> f64 {
    let rho = rel_position.norm();
    rho + p.control_period * rel_velocity.dot(rel_position) / rho - p.safety_distance
}

/// The obstacle barrier `h_o = d + Tc ∇d·ẋ_i − r_so`.
#[inline]
pub fn obstacle_barrier(obs: &ObstacleObs, velocity: Vec2, p: &ModelParams) -> f64 {
    obs.distance + p.control_period * obs.normal.dot(velocity) - p.obstacle_safety_distance
}

/// Eq. (13) for one neighbour, as `a · u_i ≤ b`.
#[inline]
pub fn robot_half_plane(nb: &NeighborObs, p: &ModelParams) -> HalfPlane {
    neighbor_half_plane_at(nb, nb.rel_position.norm(), p, None, false)
}

/// The unit direction `n = x_ij/‖x_ij‖` and the pair's budget `L_f h + γ h` (Eq. 11–12);
/// `rho` is `‖x_ij‖` (`nb.rel_position.norm()`, computed once by the caller).
#[inline(always)]
fn pair_budget(nb: &NeighborObs, rho: f64, p: &ModelParams) -> (Vec2, f64) {
    let (q1, q2) = (nb.rel_position, nb.rel_velocity);
    let tc = p.control_period;
    let n = q1 / rho;
    let nq2 = n.dot(q2);
    let h = rho + tc * nq2 - p.safety_distance;
    let lf = nq2 + tc * (q2.norm_sq() - nq2 * nq2) / rho - tc * p.damping_rate() * nq2;
    (n, lf + p.gamma * h)
}

/// Robot `i`'s part of the pair condition with a share `w ∈ [0, 1]` of the budget instead of
/// Eq. (13)'s ½: `(Tc/m) n · u_i ≤ w (L_f h + γ h)`, as `a · u_i ≤ b`. If robot `j` takes
/// `1 − w` (its row is the same with `n → −n`), the two rows add up to the pair condition
/// `L_f h + L_g h (u_j − u_i) + γ h ≥ 0`. With `w = ½` it is Eq. (13) divided by 2.
#[inline]
pub fn robot_half_plane_split(nb: &NeighborObs, p: &ModelParams, share: f64) -> HalfPlane {
    split_row(nb, nb.rel_position.norm(), p, share)
}

#[inline]
fn split_row(nb: &NeighborObs, rho: f64, p: &ModelParams, share: f64) -> HalfPlane {
    let (n, budget) = pair_budget(nb, rho, p);
    HalfPlane::new(n * (p.control_period / p.mass), share * budget)
}

/// Robot `i`'s row for one neighbour: Eq. (13) (`share = None`), or the split row with
/// `share` of the budget (the robust methods' leader priority); a **failed** neighbour
/// (`faults.failures`, stopped: `u_j = 0`) takes no share, so `i` takes the whole pair
/// condition, `(Tc/m) n · u_i ≤ L_f h + γ h`, which then holds exactly.
#[inline]
pub fn neighbor_half_plane(
    nb: &NeighborObs,
    p: &ModelParams,
    share: Option<f64>,
    failed: bool,
) -> HalfPlane {
    neighbor_half_plane_at(nb, nb.rel_position.norm(), p, share, failed)
}

/// [`neighbor_half_plane`] with `rho = ‖x_ij‖` (`nb.rel_position.norm()`) already computed:
/// the same row, bit for bit, for a caller that needs the distance anyway.
#[inline(always)]
pub(crate) fn neighbor_half_plane_at(
    nb: &NeighborObs,
    rho: f64,
    p: &ModelParams,
    share: Option<f64>,
    failed: bool,
) -> HalfPlane {
    match (failed, share) {
        (true, _) => split_row(nb, rho, p, 1.0),
        (false, Some(w)) => split_row(nb, rho, p, w),
        (false, None) => {
            let (n, budget) = pair_budget(nb, rho, p);
            HalfPlane::new(n * (2.0 * p.control_period / p.mass), budget)
        }
    }
}

/// The obstacle CBF for one observed obstacle, as `a · u_i ≤ b`; `velocity` is `ẋ_i`.
#[inline]
pub fn obstacle_half_plane(
    obs: &ObstacleObs,
    velocity: Vec2,
    p: &ModelParams,
    mode: ObstacleCbf,
) -> HalfPlane {
    let tc = p.control_period;
    let n = obs.normal;
    let nv = n.dot(velocity);
    let inv_rho = match mode {
        ObstacleCbf::Surface => obs.inv_rho,
        ObstacleCbf::FixedPoint => {
            if obs.distance > 0.0 {
                1.0 / obs.distance
            } else {
                0.0
            }
        }
    };
    let h = obs.distance + tc * nv - p.obstacle_safety_distance;
    let b = (1.0 - tc * p.damping_rate()) * nv
        + tc * inv_rho * (velocity.norm_sq() - nv * nv)
        + p.gamma * h;
    HalfPlane::new(n * (-tc / p.mass), b)
}

/// The robust margin against bounded observation errors (`[faults.noise] margin = true`;
/// derivation in `docs/faults.md`): how much to lower a row's offset `b` so that the row built
/// from a noisy observation implies the row of the true observation for every error within the
/// bounds and every input with `‖u‖ ≤ u_bound`.
///
/// With `ε_x = √2 δ_x`, `ε_v = √2 δ_v`, `ε_o = √2 δ_o` (per-component bounds → norms), the noisy
/// distance `ρ̃` (or `d̃`), `ν = min(2, 2ε/ρ̃)` (a bound on `‖n − ñ‖`) and
/// `k₁ = 1 − Tc η/m + γ Tc`, a row `a·u ≤ w·B` (share `w` of a budget `B`) is lowered by
/// ```text
///   w · M_B + ‖a‖ ν U,
///   M_B = Tc ‖q̃₂⊥‖²/ρ̃ + |k₁| (ε_v + ν ‖q̃₂‖) + γ ε_x       (pair),
///   M_B = Tc (1/ρ) ‖v⊥‖² + |k₁| ν ‖v‖ + γ ε_o               (obstacle; own velocity v exact).
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustMargin {
    /// Norm bound on a neighbour's relative position error, `√2 δ_x` (m).
    pub eps_position: f64,
    /// Norm bound on a neighbour's relative velocity error, `√2 δ_v` (m/s).
    pub eps_velocity: f64,
    /// Norm bound on an obstacle surface point's error, `√2 δ_o` (m).
    pub(crate) eps_obstacle: f64,
    /// The bound `U` on `‖u‖` the direction term assumes (N).
    pub u_bound: f64,
}

impl RobustMargin {
    /// The margin for per-component bounds `b` and an input bound `u_bound`.
    pub fn new(b: &crate::faults::NoiseBounds, u_bound: f64) -> Self {
        let r2 = std::f64::consts::SQRT_2;
        RobustMargin {
            eps_position: r2 * b.position,
            eps_velocity: r2 * b.velocity,
            eps_obstacle: r2 * b.obstacle,
            u_bound,
        }
    }

    /// `|1 − Tc η/m + γ Tc|`, the weight of the approach speed in a row's offset.
    fn k1(p: &ModelParams) -> f64 {
        (1.0 - p.control_period * p.damping_rate() + p.gamma * p.control_period).abs()
    }

    /// The amount to lower the offset of `row`, the pair row of neighbour `nb` (as observed)
    /// with share `share` of the pair budget (1 for Eq. 13's row).
    pub fn pair(&self, nb: &NeighborObs, p: &ModelParams, row: &HalfPlane, share: f64) -> f64 {
        let (q1, q2) = (nb.rel_position, nb.rel_velocity);
        let rho = q1.norm();
        let n = q1 / rho;
        let nq2 = n.dot(q2);
        let nu = (2.0 * self.eps_position / rho).min(2.0);
        let tangential = (q2.norm_sq() - nq2 * nq2).max(0.0);
        let budget = p.control_period * tangential / rho
            + Self::k1(p) * (self.eps_velocity + nu * q2.norm())
            + p.gamma * self.eps_position;
        share * budget + row.a.norm() * nu * self.u_bound
    }

    /// The amount to lower the offset of `row`, the obstacle row of `obs` (as observed) for a
    /// robot with velocity `velocity` under reading `mode`.
    pub fn obstacle(
        &self,
        obs: &ObstacleObs,
        velocity: Vec2,
        p: &ModelParams,
        row: &HalfPlane,
        mode: ObstacleCbf,
    ) -> f64 {
        let d = obs.distance;
        let nu = if d > 0.0 {
            (2.0 * self.eps_obstacle / d).min(2.0)
        } else {
            2.0
        };
        let inv_rho = match mode {
            ObstacleCbf::Surface => obs.inv_rho,
            ObstacleCbf::FixedPoint if d > 0.0 => 1.0 / d,
            ObstacleCbf::FixedPoint => 0.0,
        };
        let nv = obs.normal.dot(velocity);
        let tangential = (velocity.norm_sq() - nv * nv).max(0.0);
        let budget = p.control_period * inv_rho.max(0.0) * tangential
            + Self::k1(p) * nu * velocity.norm()
            + p.gamma * self.eps_obstacle;
        budget + row.a.norm() * nu * self.u_bound
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Role;

    /// The half-plane is exactly `ḣ + γh ≥ 0` with ḣ from finite differences of h along the
    /// relative dynamics (u_j = 0, so the reciprocal split puts the whole pair term on u_i
    /// with factor 1; here we check L_f h and L_g h separately).
    #[test]
    fn lie_derivatives_match_finite_differences() {
        // A non-unit mass and damping, so η and η/m (or Tc and Tc/m) cannot be confused.
        let p = ModelParams {
            mass: 2.5,
            damping: 3.0,
            ..ModelParams::default()
        };
        let (q1, q2) = (Vec2::new(0.9, 0.4), Vec2::new(-0.3, 0.25));
        let nb = NeighborObs {
            rel_position: q1,
            rel_velocity: q2,
            phase: 0.0,
            role: Role::Follower,
        };
        let row = robot_half_plane(&nb, &p);
        let h = |a: Vec2, b: Vec2| robot_barrier(a, b, &p);
        let dt = 1e-6;
        for (ui, uj) in [
            (Vec2::ZERO, Vec2::ZERO),
            (Vec2::new(1.0, -2.0), Vec2::new(0.5, 3.0)),
        ] {
            let q2dot = q2 * (-p.damping_rate()) + (uj - ui) / p.mass;
            let hdot =
                (h(q1 + q2 * dt, q2 + q2dot * dt) - h(q1 - q2 * dt, q2 - q2dot * dt)) / (2.0 * dt);
            // Pair condition: hdot + γh ≥ 0 ⇔ L_f h + L_g h (u_j − u_i) + γ h ≥ 0.
            let lf_plus_gamma_h = row.b;
            let lg = row.a / 2.0; // (Tc/m) n
            let predicted = lf_plus_gamma_h + lg.dot(uj - ui) - p.gamma * h(q1, q2);
            assert!((hdot - predicted).abs() < 1e-6, "{hdot} vs {predicted}");
        }
    }

    /// Shares `w` and `1 − w` of the two robots of a pair add up to the pair condition, and
    /// `w = ½` is Eq. (13)'s row scaled by ½.
    #[test]
    fn split_rows_add_up_to_the_pair_condition() {
        let p = ModelParams::default();
        let (q1, q2) = (Vec2::new(0.9, 0.4), Vec2::new(-0.3, 0.25));
        let i_sees_j = NeighborObs {
            rel_position: q1,
            rel_velocity: q2,
            phase: 0.0,
            role: Role::Leader,
        };
        let j_sees_i = NeighborObs {
            rel_position: -q1,
            rel_velocity: -q2,
            phase: 0.0,
            role: Role::Follower,
        };
        let half = robot_half_plane(&i_sees_j, &p);
        let h = robot_half_plane_split(&i_sees_j, &p, 0.5);
        assert!((h.a * 2.0 - half.a).norm() < 1e-15 && (h.b * 2.0 - half.b).abs() < 1e-12);
        for w in [0.0, 0.2, 0.8, 1.0] {
            let ri = robot_half_plane_split(&i_sees_j, &p, w);
            let rj = robot_half_plane_split(&j_sees_i, &p, 1.0 - w);
            // Sum of the rows: (Tc/m) n·(u_i − u_j) ≤ L_f h + γ h, the pair condition.
            assert!((ri.a + rj.a).norm() < 1e-15);
            assert!((ri.b + rj.b - half.b).abs() < 1e-12, "w = {w}");
        }
    }

    #[test]
    fn obstacle_row_matches_finite_differences() {
        // A non-unit mass and damping, so η and η/m (or Tc and Tc/m) cannot be confused.
        let p = ModelParams {
            mass: 2.5,
            damping: 3.0,
            ..ModelParams::default()
        };
        let obstacles = [
            crate::obstacles::Obstacle::Rect {
                min: Vec2::new(0.0, 0.0),
                max: Vec2::new(1.0, 1.0),
            },
            crate::obstacles::Obstacle::Circle {
                center: Vec2::new(0.0, 0.0),
                radius: 0.6,
            },
        ];
        let (x, v, u) = (
            Vec2::new(1.5, 1.3),
            Vec2::new(-0.2, 0.1),
            Vec2::new(0.7, -1.1),
        );
        for o in &obstacles {
            let obs_at = |x: Vec2| ObstacleObs::from_surface(o.nearest(x), x);
            let row = obstacle_half_plane(&obs_at(x), v, &p, ObstacleCbf::Surface);
            let h = |x: Vec2, v: Vec2| obstacle_barrier(&obs_at(x), v, &p);
            let a = (u - v * p.damping) / p.mass;
            let dt = 1e-6;
            let hdot = (h(x + v * dt, v + a * dt) - h(x - v * dt, v - a * dt)) / (2.0 * dt);
            // ḣ + γ h = b − a·u  (the row is a·u ≤ b ⇔ ḣ + γh ≥ 0).
            let predicted = row.b - row.a.dot(u) - p.gamma * h(x, v);
            assert!(
                (hdot - predicted).abs() < 1e-6,
                "{o:?}: {hdot} vs {predicted}"
            );
        }
    }
}
