//! The infeasible case of the QP (module docs of [`super`]): the smallest uniform relaxation
//! `t*` of the rows, by the vertices of the dual, and the projection onto the relaxed set.

use super::{
    HalfPlane, Hard, PARALLEL, QpSolution, QpStatus, RELAX_MARGIN, UnitRow, max_violation,
    normalize_into, project, with_unit_buffer,
};
use crate::geometry::Vec2;

/// The smallest uniform relaxation `t* = min_u max_k (n_k · u − c_k)` of the normalized rows.
///
/// Returns `-inf` when the normals do not positively span the plane (then the rows can be made
/// to hold with any margin, and `t*` is unbounded below) and for an empty slice.
pub fn min_relaxation(rows: &[HalfPlane]) -> f64 {
    with_unit_buffer(rows.len(), |unit| {
        let n = normalize_into(rows, unit);
        min_relaxation_of(&unit[..n])
    })
}

/// [`min_relaxation`] of rows already normalized (zero rows left out): every row is normalized
/// once, not once per pair and triple it is part of.
pub(super) fn min_relaxation_of(rows: &[UnitRow]) -> f64 {
    let mut best = f64::NEG_INFINITY;
    let n = rows.len();
    for i in 0..n {
        let HalfPlane { a: ni, b: ci } = rows[i];
        for j in (i + 1)..n {
            let HalfPlane { a: nj, b: cj } = rows[j];
            if ni.cross(nj).abs() <= PARALLEL && ni.dot(nj) < 0.0 {
                best = best.max(-0.5 * (ci + cj));
            }
            for &HalfPlane { a: nk, b: ck } in &rows[(j + 1)..] {
                let (wi, wj, wk) = (nj.cross(nk), nk.cross(ni), ni.cross(nj));
                let total = wi + wj + wk;
                if total.abs() <= PARALLEL {
                    continue;
                }
                let (li, lj, lk) = (wi / total, wj / total, wk / total);
                if li >= 0.0 && lj >= 0.0 && lk >= 0.0 {
                    best = best.max(-(li * ci + lj * cj + lk * ck));
                }
            }
        }
    }
    best
}

/// [`solve`] when the rows have no common point.
#[cold]
#[inline(never)]
pub(super) fn solve_relaxed(u_hat: Vec2, rows: &[HalfPlane]) -> QpSolution {
    let t_star = min_relaxation(rows).max(0.0);
    relax(u_hat, Hard::NONE, rows, t_star).unwrap_or_else(|| {
        // Unreachable for finite rows; stay honest if it ever happens: keep û, report its
        // violation.
        let violation = max_violation(rows, u_hat, 0.0).max(0.0);
        QpSolution {
            u: u_hat,
            status: QpStatus::Relaxed,
            relaxation: violation,
        }
    })
}

/// Project onto the soft rows relaxed by `t_star` (plus the margin, widened while rounding
/// makes the relaxed set look empty) and the hard rows; `None` if even the widest margin fails.
pub(super) fn relax(
    u_hat: Vec2,
    hard: Hard<'_>,
    soft: &[HalfPlane],
    t_star: f64,
) -> Option<QpSolution> {
    let mut margin = RELAX_MARGIN * (1.0 + t_star);
    for _ in 0..12 {
        if let Some(u) = project(u_hat, hard, soft, t_star + margin) {
            // The relaxation reported is t*, unless rounding forced a wider one.
            let used = if margin > RELAX_MARGIN * (1.0 + t_star) {
                t_star + margin
            } else {
                t_star
            };
            return Some(QpSolution {
                u,
                status: QpStatus::Relaxed,
                relaxation: used,
            });
        }
        // Only reached when rounding made the relaxed set look empty; widen and retry.
        margin *= 10.0;
    }
    None
}
