//! The one pass over the neighbours — the sums of Eq. (8), Eq. (9) and Eq. (4) and each
//! neighbour's CBF row in one loop — and the rows' finish: the robust margin, the sampled-data
//! rows and the actuation margin.
//!
//! Why the pass gives, bit for bit, what the equations one loop each give
//! (`oscillator::phase_rate`, `forces::phase_gradient_force` or
//! `robust::queued_phase_gradient`, `forces::spacing_force`, `cbf::neighbor_half_plane`): every
//! sum has its own accumulator and takes the neighbours in the same order with the same
//! operations, and `‖x_ij‖` is the same expression wherever it is used (`Vec2::norm`), so
//! computing it once changes no bit. `tests/controller_oracle.rs` compares the decisions with the
//! route of one equation per loop on random observations for every method.

use super::{Controller, OwnState};
use crate::cbf::{self, RobustMargin};
use crate::config::{Numerics, Role};
use crate::faults::ActuationBounds;
use crate::geometry::Vec2;
use crate::methods::MethodSpec;
use crate::observation::{NeighborObs, Observation};
use crate::pair::{PairModel, PairTerms};
use crate::params::ModelParams;
use crate::qp::{self, HalfPlane};
use crate::robust;

/// Where the pass takes neighbour `k`'s [`PairTerms`] from (a trait, not a closure, so that
/// its one call per neighbour is always inlined into the loop).
pub(super) trait TermSource: Copy {
    /// The terms of neighbour `k`, whose record is `nb`.
    fn terms(&self, k: usize, nb: &NeighborObs) -> PairTerms;
}

/// The terms read from a pair table (one per neighbour, in order).
#[derive(Clone, Copy)]
pub(super) struct Table<'a>(&'a [PairTerms]);

impl TermSource for Table<'_> {
    #[inline(always)]
    fn terms(&self, k: usize, _: &NeighborObs) -> PairTerms {
        self.0[k]
    }
}

/// The terms computed from each record ([`PairTerms::of_for`]), with `exp` for Eq. (4) and
/// Eq. (4)'s term only when `spacing`.
#[derive(Clone, Copy)]
pub(super) struct Computed<'a, E> {
    m: &'a PairModel,
    exp: E,
    spacing: bool,
}

impl<E: Fn(f64) -> f64 + Copy> TermSource for Computed<'_, E> {
    #[inline(always)]
    fn terms(&self, _: usize, nb: &NeighborObs) -> PairTerms {
        PairTerms::of_for(nb, self.m, self.exp, self.spacing)
    }
}

/// What [`Controller::pass`] sums over the neighbours.
#[derive(Debug, Clone, Copy)]
pub(super) struct NeighborSums {
    /// Σ (φ_j − φ_i) over the neighbours whose phase is known (Eq. 8).
    pub(super) phase_sum: f64,
    /// How many neighbours' phases are known.
    pub(super) known: usize,
    /// Eq. (9)'s sum before its normalization (followers).
    pub(super) gradient: Vec2,
    /// Eq. (4)'s sum before `k_F` (followers).
    pub(super) spacing: Vec2,
}

impl Controller {
    /// Whether the rows of method `spec` go to the QP as they come out of the pass, normalized
    /// there ([`qp::solve_normalized`]): the paper's CBF methods without the noise or actuation
    /// margin and without an input limit (nothing changes the rows after the pass, and the QP
    /// has no hard rows).
    #[inline(always)]
    pub(super) fn unit_rows(&self, spec: &MethodSpec) -> bool {
        spec.cbf
            && !spec.robust
            && self.margin.is_none()
            && self.actuation.is_none()
            && self.limits.is_none()
    }

    /// The neighbour pass of method `spec` ([`Controller::neighbor_pass`]), with each
    /// neighbour's [`PairTerms`] read from `shared` (the simulator's pair table: one per
    /// neighbour, in order) or computed from the record, with the `exp` of Eq. (4) chosen once,
    /// outside the loop; the rows (none under `forces`) go to `rows`.
    #[inline(always)]
    pub(super) fn pass(
        &self,
        spec: &MethodSpec,
        own: &OwnState,
        obs: &Observation,
        shared: Option<&[PairTerms]>,
        rows: &mut Vec<HalfPlane>,
    ) -> NeighborSums {
        let m = &PairModel::new(&self.params);
        // Only followers sum Eq. (4).
        let spacing = own.role == Role::Follower;
        match (shared, self.numerics) {
            (Some(ts), _) => {
                let ts = Table(&ts[..obs.neighbors.len()]);
                self.pass_with(spec, own, obs, ts, rows)
            }
            (None, Numerics::Exact) => {
                let terms = Computed {
                    m,
                    exp: f64::exp,
                    spacing,
                };
                self.pass_with(spec, own, obs, terms, rows)
            }
            (None, Numerics::Fast) => {
                let terms = Computed {
                    m,
                    exp: crate::fastmath::exp,
                    spacing,
                };
                self.pass_with(spec, own, obs, terms, rows)
            }
        }
    }

    /// [`Controller::neighbor_pass`] monomorphized for the method: the paper's methods (no
    /// priority, r_s as given) pay for neither, and without failures (`obs.failed` empty) no
    /// neighbour is looked up, nor, for a follower, its role tested per neighbour.
    #[inline(always)]
    fn pass_with(
        &self,
        spec: &MethodSpec,
        own: &OwnState,
        obs: &Observation,
        terms: impl TermSource,
        rows: &mut Vec<HalfPlane>,
    ) -> NeighborSums {
        let p = &self.params;
        if spec.robust {
            let q = self.row_params(spec);
            let w = q.failed_spacing;
            return if spec.leader_priority {
                let queue = obs.leader_heading;
                self.neighbor_pass::<true, true, false, true, false>(
                    own, obs, &q, queue, w, terms, rows,
                )
            } else {
                self.neighbor_pass::<false, true, false, true, false>(
                    own, obs, &q, None, w, terms, rows,
                )
            };
        }
        if !spec.cbf {
            return self.sums_only(own, obs, terms, rows);
        }
        if !self.unit_rows(spec) {
            return self.neighbor_pass::<false, true, false, true, false>(
                own, obs, p, None, 1.0, terms, rows,
            );
        }
        match (obs.failed.is_empty(), own.role) {
            (true, Role::Follower) => self.neighbor_pass::<false, false, true, true, true>(
                own, obs, p, None, 1.0, terms, rows,
            ),
            (true, Role::Leader) => self.neighbor_pass::<false, false, false, true, true>(
                own, obs, p, None, 1.0, terms, rows,
            ),
            (false, _) => self.neighbor_pass::<false, true, false, true, true>(
                own, obs, p, None, 1.0, terms, rows,
            ),
        }
    }

    /// The pass without rows (`forces`).
    #[inline(never)]
    fn sums_only(
        &self,
        own: &OwnState,
        obs: &Observation,
        terms: impl TermSource,
        rows: &mut Vec<HalfPlane>,
    ) -> NeighborSums {
        let p = &self.params;
        self.neighbor_pass::<false, false, false, false, false>(own, obs, p, None, 1.0, terms, rows)
    }

    /// One pass over the neighbours: the sums of Eq. (8), Eq. (9) and Eq. (4), and with `ROWS`
    /// each neighbour's CBF row (with parameters `q`, the pair's share under leader
    /// `PRIORITY`), then the obstacle rows, into `rows` (cleared first); with `UNIT` every row
    /// normalized, for [`qp::solve_normalized`] (the pair row `n · u ≤ budget · m/(2Tc)`, as
    /// the QP would normalize Eq. (13); a pair of robots at one point gives the neutral row,
    /// as the QP makes of its NaN row). `terms` gives neighbour `k`'s [`PairTerms`]
    /// (computed with the model's r_s: a raised r_s lowers the budget by γ times the rise).
    /// `queue`: the leader's heading when followers aim Eq. (9) at the queue point behind the
    /// leader ([`robust::queued_phase_gradient`]); `failed_weight`: a failed neighbour's weight
    /// in Eq. (4)'s sum (1 under the paper's methods, `failed_spacing` under the robust ones).
    /// Eq. (9) and Eq. (4) are summed for followers
    /// only. Without `FAILURES` no neighbour is taken as failed (for an observation whose
    /// `failed` is empty, where [`Observation::neighbor_failed`] is false for every neighbour).
    /// With `FOLLOWER` the robot is a follower (the caller has checked `own.role`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the hot loop's inputs, kept as plain values
    fn neighbor_pass<
        const PRIORITY: bool,
        const FAILURES: bool,
        const FOLLOWER: bool,
        const ROWS: bool,
        const UNIT: bool,
    >(
        &self,
        own: &OwnState,
        obs: &Observation,
        q: &ModelParams,
        queue: Option<Vec2>,
        failed_weight: f64,
        terms: impl TermSource,
        rows: &mut Vec<HalfPlane>,
    ) -> NeighborSums {
        let follower = FOLLOWER || own.role == Role::Follower;
        let queue = if PRIORITY { queue } else { None };
        // The budget with q's r_s instead of the model's (zero for the paper's methods).
        let lower = q.gamma * (q.safety_distance - self.params.safety_distance);
        let k2 = 2.0 * q.control_period / q.mass;
        let k1 = q.control_period / q.mass;
        let unit_scale = q.mass / (2.0 * q.control_period);
        // A float sum starts at −0, as `oscillator::phase_rate`'s `Iterator::sum`.
        let mut sums = NeighborSums {
            phase_sum: -0.0,
            known: 0,
            gradient: Vec2::ZERO,
            spacing: Vec2::ZERO,
        };
        rows.clear();
        if ROWS {
            rows.reserve(obs.neighbors.len() + obs.obstacles.len());
        }
        for (k, nb) in obs.neighbors.iter().enumerate() {
            let t = terms.terms(k, nb);
            if nb.phase_known() {
                let dphi = nb.phase - own.phase;
                sums.phase_sum += dphi;
                sums.known += 1;
                if follower {
                    // Eq. (9) towards the neighbour, or the queue point behind the leader.
                    match (nb.role, queue) {
                        (Role::Leader, Some(e)) => {
                            let y = nb.rel_position - e * q.queue_distance;
                            let ry = y.norm();
                            if ry != 0.0 {
                                sums.gradient += y * (dphi / ry);
                            }
                        }
                        _ => {
                            if t.r != 0.0 {
                                sums.gradient += nb.rel_position * (dphi * t.inv_r);
                            }
                        }
                    }
                }
            }
            if follower {
                if FAILURES && obs.neighbor_failed(k) {
                    sums.spacing -= t.spacing * failed_weight;
                } else {
                    sums.spacing -= t.spacing;
                }
            }
            if ROWS {
                let row = if UNIT {
                    if t.inv_r < f64::INFINITY {
                        // A failed neighbour leaves the whole pair condition to this robot:
                        // (Tc/m) n · u ≤ budget.
                        let failed = FAILURES && obs.neighbor_failed(k);
                        let scale = if failed { 2.0 * unit_scale } else { unit_scale };
                        HalfPlane::new(t.n, t.budget * scale)
                    } else {
                        HalfPlane::new(Vec2::ZERO, f64::INFINITY)
                    }
                } else {
                    let budget = t.budget - lower;
                    let share = PRIORITY.then(|| robust::pair_share(own.role, nb.role, q));
                    let failed = FAILURES && obs.neighbor_failed(k);
                    match (failed, share) {
                        (true, _) => HalfPlane::new(t.n * k1, budget),
                        (false, Some(w)) => HalfPlane::new(t.n * k1, w * budget),
                        (false, None) => HalfPlane::new(t.n * k2, budget),
                    }
                };
                rows.push(row);
            }
        }
        if ROWS {
            for o in &obs.obstacles {
                let row = cbf::obstacle_half_plane(o, own.velocity, q, self.obstacle_cbf);
                rows.push(if UNIT { qp::unit_row(&row) } else { row });
            }
        }
        sums
    }

    /// The parameters the CBF rows use: the model's, with r_s and r_so raised by
    /// `safety_margin` under the robust methods (the sampled-data margin).
    #[inline]
    pub(super) fn row_params(&self, spec: &MethodSpec) -> ModelParams {
        let p = &self.params;
        let extra = if spec.robust { p.safety_margin } else { 0.0 };
        ModelParams {
            safety_distance: p.safety_distance + extra,
            obstacle_safety_distance: p.obstacle_safety_distance + extra,
            ..*p
        }
    }

    /// The share of the pair budget that neighbour `k`'s row takes: 1 for Eq. (13)'s row and for
    /// a failed neighbour (faults.failures: it leaves the whole pair condition to this robot),
    /// the split of the robust methods with leader priority otherwise.
    #[inline]
    pub(super) fn pair_weight(
        &self,
        spec: &MethodSpec,
        own: &OwnState,
        obs: &Observation,
        k: usize,
        q: &ModelParams,
    ) -> f64 {
        if obs.neighbor_failed(k) || !spec.leader_priority {
            1.0
        } else {
            robust::pair_share(own.role, obs.neighbors[k].role, q)
        }
    }

    /// The rows of the pass (`rows`: one per neighbour, then one per obstacle) made the method's:
    /// each offset lowered by the robust margin `margin` when set (for the pair's share of the
    /// budget), the sampled-data rows merged in under the robust methods (the rows they share a
    /// normal with), then the actuation margin on the rows as they stand.
    #[inline(always)]
    pub(super) fn finish_rows(
        &self,
        spec: &MethodSpec,
        own: &OwnState,
        obs: &Observation,
        rows: &mut [HalfPlane],
        margin: Option<&RobustMargin>,
    ) {
        if margin.is_some() || spec.robust || self.actuation.is_some() {
            self.finish_rows_with(spec, own, obs, rows, margin);
        }
    }

    /// [`Controller::finish_rows`] when there is something to do.
    #[inline(never)]
    fn finish_rows_with(
        &self,
        spec: &MethodSpec,
        own: &OwnState,
        obs: &Observation,
        rows: &mut [HalfPlane],
        margin: Option<&RobustMargin>,
    ) {
        let q = self.row_params(spec);
        let n = obs.neighbors.len();
        if let Some(m) = margin {
            let (pairs, obstacles) = rows.split_at_mut(n);
            for (k, (row, nb)) in pairs.iter_mut().zip(&obs.neighbors).enumerate() {
                let w = self.pair_weight(spec, own, obs, k, &q);
                let lower = m.pair(nb, &q, row, w);
                row.b -= lower;
            }
            for (row, o) in obstacles.iter_mut().zip(&obs.obstacles) {
                let lower = m.obstacle(o, own.velocity, &q, row, self.obstacle_cbf);
                row.b -= lower;
            }
        }
        if spec.robust {
            let priority = spec.leader_priority;
            crate::sampled::tighten(rows, own.role, own.velocity, obs, &q, priority, margin);
        }
        if let Some(act) = &self.actuation {
            for (k, (row, nb)) in rows.iter_mut().zip(&obs.neighbors).enumerate() {
                let failed = obs.neighbor_failed(k);
                row.b -= actuation_pair_margin(act, own, nb, &q, row, failed, margin);
            }
            for row in rows.iter_mut().skip(n) {
                row.b -= act.row_margin(row, own.velocity, q.damping);
            }
        }
    }
}

/// The actuation margin of a pair row (`failed`: the neighbour is stopped and coasts under
/// its own true plant), under the noise margin `noise` when set.
fn actuation_pair_margin(
    act: &ActuationBounds,
    own: &OwnState,
    nb: &NeighborObs,
    q: &ModelParams,
    row: &HalfPlane,
    failed: bool,
    noise: Option<&RobustMargin>,
) -> f64 {
    let mut stopped = 0.0;
    if failed {
        // The neighbour's velocity along n, an interval under sensing noise.
        let rho = nb.rel_position.norm();
        let n = nb.rel_position / rho;
        let v_j = own.velocity + nb.rel_velocity;
        let err = noise.map_or(0.0, |m| {
            m.eps_velocity + (2.0 * m.eps_position / rho).min(2.0) * v_j.norm()
        });
        let nv = n.dot(v_j);
        stopped = act.stopped_neighbor_margin(row.a.norm(), q.damping, [nv - err, nv + err]);
    }
    let lowered = HalfPlane::new(row.a, row.b - stopped);
    stopped + act.row_margin(&lowered, own.velocity, q.damping)
}
