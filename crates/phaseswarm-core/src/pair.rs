//! What a pair of robots shares: the terms of Eq. (4), (9) and (11)–(13) that depend only on the
//! pair's relative position and velocity, computed once per neighbour record
//! ([`PairTerms::of`]) — by the controller from a robot's own observation, or by the simulator
//! once per pair for both robots ([`PairTerms::reversed`]).
//!
//! For robot `i` and neighbour `j` with `x_ij`, `ẋ_ij`: `ρ = ‖x_ij‖`, the unit normal
//! `n = x_ij/ρ`, Eq. (4)'s term and the pair budget `L_f h + γ h` of Eq. (11)–(12). Seen from
//! `j`, `x_ji = −x_ij` and `ẋ_ji = −ẋ_ij` (IEEE subtraction is antisymmetric), so `ρ` and the
//! budget are the same numbers and `n` and Eq. (4)'s term are negated, bit for bit (but for the
//! sign of a zero coordinate): [`PairTerms::reversed`] is [`PairTerms::of`] of the other
//! robot's record.

use crate::geometry::Vec2;
use crate::observation::NeighborObs;
use crate::params::ModelParams;

/// The terms of one neighbour record that the pair shares (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairTerms {
    /// `1/‖x_ij‖` (+∞ for two robots at one point).
    pub inv_r: f64,
    /// `‖x_ij‖`.
    pub r: f64,
    /// `n = x_ij/‖x_ij‖` (NaN for two robots at one point).
    pub n: Vec2,
    /// Eq. (4)'s term before `−k_F`: `(1/‖d‖³ − 1/‖d‖²) e^{−‖d‖} d`, `d = x_ij/r_c` (zero for
    /// two robots at one point).
    pub spacing: Vec2,
    /// The pair's budget `L_f h + γ h` of Eq. (11)–(12) with the model's r_s
    /// ([`crate::cbf`]); Eq. (13) reads `(2Tc/m) n · u_i ≤ budget`.
    pub budget: f64,
}

/// The model constants [`PairTerms::of`] reads, computed once (divisions included) outside the
/// loops over neighbours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairModel {
    tc: f64,
    rc: f64,
    inv_rc: f64,
    safety_distance: f64,
    damping_rate: f64,
    gamma: f64,
}

impl PairModel {
    /// The constants of parameters `p`.
    #[inline(always)]
    pub fn new(p: &ModelParams) -> PairModel {
        PairModel {
            tc: p.control_period,
            rc: p.standard_distance,
            inv_rc: 1.0 / p.standard_distance,
            safety_distance: p.safety_distance,
            damping_rate: p.damping_rate(),
            gamma: p.gamma,
        }
    }
}

impl PairTerms {
    /// The terms of record `nb` under the model `m` ([`PairModel::new`]), with `exp` for
    /// Eq. (4)'s `e^x`: one square root, one division and one `exp`.
    #[inline(always)]
    pub fn of(nb: &NeighborObs, m: &PairModel, exp: impl Fn(f64) -> f64) -> PairTerms {
        PairTerms::of_for(nb, m, exp, true)
    }

    /// [`PairTerms::of`], with Eq. (4)'s term left zero (and no `exp`) unless `spacing`: for a
    /// robot that does not sum Eq. (4) (the leader).
    #[inline(always)]
    pub(crate) fn of_for(
        nb: &NeighborObs,
        m: &PairModel,
        exp: impl Fn(f64) -> f64,
        spacing: bool,
    ) -> PairTerms {
        let (q1, q2) = (nb.rel_position, nb.rel_velocity);
        let r = q1.norm();
        // The `exp` first: fewer values live across its call.
        let decay = if r == 0.0 || !spacing {
            None
        } else {
            Some(exp(-(r * m.inv_rc)))
        };
        let inv_r = 1.0 / r;
        let n = q1 * inv_r;
        // Eq. (4) with ‖d‖ = ρ/r_c: (1/‖d‖³ − 1/‖d‖²) e^{−‖d‖} x_ij/r_c.
        let spacing = match decay {
            None => Vec2::ZERO,
            Some(e) => {
                let inv_d = m.rc * inv_r;
                let f = (inv_d * inv_d * inv_d - inv_d * inv_d) * e;
                q1 * (f * m.inv_rc)
            }
        };
        let tc = m.tc;
        let nq2 = n.dot(q2);
        let h = r + tc * nq2 - m.safety_distance;
        let lf = nq2 + tc * (q2.norm_sq() - nq2 * nq2) * inv_r - tc * m.damping_rate * nq2;
        PairTerms {
            inv_r,
            r,
            n,
            spacing,
            budget: lf + m.gamma * h,
        }
    }

    /// The terms of the pair's other record (`x_ji = −x_ij`, `ẋ_ji = −ẋ_ij`).
    #[inline(always)]
    pub fn reversed(&self) -> PairTerms {
        PairTerms {
            n: -self.n,
            spacing: -self.spacing,
            ..*self
        }
    }
}
