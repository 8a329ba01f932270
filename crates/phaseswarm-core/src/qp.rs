//! The per-robot quadratic program of Eq. (15), solved exactly in two dimensions.
//!
//! ```text
//!   u* = argmin_u ½‖u − û‖²   subject to   a_k · u ≤ b_k,  k = 1..n
//! ```
//!
//! i.e. the Euclidean projection of the nominal input `û` onto an intersection of half-planes.
//!
//! **Feasible case.** Incremental projection (the closest-point variant of the incremental 2-D
//! programs of RVO2 and Seidel): keep the projection `u_{k−1}` onto the first `k−1` half-planes;
//! if it satisfies row `k` it stays, otherwise the new optimum lies on row `k`'s boundary line
//! (strict convexity), where it is the projection of `û` onto the line, clamped to the interval
//! the earlier rows leave: a one-dimensional problem solved in closed form. Exact up to floating
//! point, `O(n²)` in the worst case, no iteration tolerance and no allocation.
//!
//! **Infeasible case.** With rows normalized (`n_k = a_k/‖a_k‖`, `c_k = b_k/‖a_k‖`) find the
//! smallest uniform relaxation
//! `t* = min_u max_k (n_k · u − c_k)`, a linear program whose dual is
//! `max −Σ λ_k c_k` over `λ ≥ 0, Σ λ_k = 1, Σ λ_k n_k = 0`. Its optimum is at a vertex with at
//! most three non-zero weights: an antiparallel pair (`λ = ½, ½`) or a triple of normals whose
//! triangle contains the origin (barycentric weights). Enumerating those gives `t*` exactly in
//! `O(n³)`. The input is then projected onto the relaxed set `n_k · u ≤ c_k + t*` (plus a margin
//! of [`RELAX_MARGIN`] so that a relaxed set reduced to one point stays numerically non-empty).
//!
//! Rows with a zero normal say nothing about `u` and are ignored.

use crate::geometry::Vec2;

/// One linear constraint `a · u ≤ b` on the input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfPlane {
    /// Normal (not necessarily unit).
    pub a: Vec2,
    /// Offset.
    pub b: f64,
}

impl HalfPlane {
    /// A half-plane `a · u ≤ b`.
    pub const fn new(a: Vec2, b: f64) -> Self {
        HalfPlane { a, b }
    }
    /// `a · u − b`: positive when `u` violates the row.
    #[inline]
    pub fn violation(&self, u: Vec2) -> f64 {
        self.a.dot(u) - self.b
    }
}

/// How a QP ended. An infeasible program is a result, not an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QpStatus {
    /// All rows satisfied; `u` is the exact projection.
    Solved,
    /// The rows had no common point; they were relaxed uniformly by the smallest `t*`.
    Relaxed,
}

/// The solution of one QP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSolution {
    /// The input `u*`.
    pub u: Vec2,
    /// Solved, or relaxed.
    pub status: QpStatus,
    /// The uniform relaxation `t*` of the normalized rows (0 when solved), in the unit of `b/‖a‖`.
    pub relaxation: f64,
}

/// Normals shorter than this are treated as zero rows.
const ZERO_NORMAL: f64 = 1e-300;
/// `|sin|` below which two unit normals are parallel.
const PARALLEL: f64 = 1e-12;
/// Absolute slack with which an empty 1-D interval is still taken as a single point.
const FEAS_TOL: f64 = 1e-10;
/// Margin added to `t*` before projecting onto the relaxed set.
pub const RELAX_MARGIN: f64 = 1e-9;

#[inline]
fn normalized(row: &HalfPlane) -> Option<(Vec2, f64)> {
    let n = row.a.norm();
    (n > ZERO_NORMAL).then(|| (row.a / n, row.b / n))
}

/// Project `u_hat` onto `{u : n_k · u ≤ c_k + slack}`; `None` if that set is empty.
///
/// Only a violated row is normalized; the earlier rows enter the 1-D problem through ratios,
/// which do not depend on their scale (their norm is taken only when `slack ≠ 0` or in the
/// rare parallel case).
fn project_with_slack(u_hat: Vec2, rows: &[HalfPlane], slack: f64) -> Option<Vec2> {
    let mut u = u_hat;
    for (k, row) in rows.iter().enumerate() {
        let Some((nk, ck)) = normalized(row) else {
            continue;
        };
        let ck = ck + slack;
        if nk.dot(u) <= ck {
            continue;
        }
        // The optimum is on the line n_k · u = c_k: u = p0 + s d.
        let p0 = nk * ck;
        let d = nk.perp();
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for prev in &rows[..k] {
            let norm_sq = prev.a.norm_sq();
            if norm_sq <= ZERO_NORMAL * ZERO_NORMAL {
                continue;
            }
            // Row j in the line's parameter: (a_j · d) s ≤ b_j + slack ‖a_j‖ − a_j · p0.
            let denom = prev.a.dot(d);
            let offset = if slack == 0.0 {
                0.0
            } else {
                slack * norm_sq.sqrt()
            };
            let num = prev.b + offset - prev.a.dot(p0);
            if denom * denom <= PARALLEL * PARALLEL * norm_sq {
                if num < -FEAS_TOL * norm_sq.sqrt() {
                    return None;
                }
                continue;
            }
            let s = num / denom;
            if denom > 0.0 {
                hi = hi.min(s);
            } else {
                lo = lo.max(s);
            }
        }
        let s = if lo <= hi {
            (u_hat - p0).dot(d).clamp(lo, hi)
        } else if lo - hi <= FEAS_TOL {
            0.5 * (lo + hi)
        } else {
            return None;
        };
        u = p0 + d * s;
    }
    Some(u)
}

/// The smallest uniform relaxation `t* = min_u max_k (n_k · u − c_k)` of the normalized rows.
///
/// Returns `-inf` when the normals do not positively span the plane (then the rows can be made
/// to hold with any margin, and `t*` is unbounded below) and for an empty slice.
pub fn min_relaxation(rows: &[HalfPlane]) -> f64 {
    let mut best = f64::NEG_INFINITY;
    let n = rows.len();
    for i in 0..n {
        let Some((ni, ci)) = normalized(&rows[i]) else {
            continue;
        };
        for j in (i + 1)..n {
            let Some((nj, cj)) = normalized(&rows[j]) else {
                continue;
            };
            if ni.cross(nj).abs() <= PARALLEL && ni.dot(nj) < 0.0 {
                best = best.max(-0.5 * (ci + cj));
            }
            for row_k in &rows[(j + 1)..] {
                let Some((nk, ck)) = normalized(row_k) else {
                    continue;
                };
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

/// Solve Eq. (15): the point nearest `u_hat` satisfying every row, or, when the rows have no
/// common point, the point nearest `u_hat` satisfying every row relaxed by the smallest `t*`.
pub fn solve(u_hat: Vec2, rows: &[HalfPlane]) -> QpSolution {
    if let Some(u) = project_with_slack(u_hat, rows, 0.0) {
        return QpSolution {
            u,
            status: QpStatus::Solved,
            relaxation: 0.0,
        };
    }
    let t_star = min_relaxation(rows).max(0.0);
    let mut margin = RELAX_MARGIN * (1.0 + t_star);
    loop {
        if let Some(u) = project_with_slack(u_hat, rows, t_star + margin) {
            return QpSolution {
                u,
                status: QpStatus::Relaxed,
                relaxation: t_star,
            };
        }
        // Only reached when rounding made the relaxed set look empty; widen and retry.
        margin *= 10.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hp(ax: f64, ay: f64, b: f64) -> HalfPlane {
        HalfPlane::new(Vec2::new(ax, ay), b)
    }

    #[test]
    fn inside_is_untouched() {
        let s = solve(Vec2::new(0.2, 0.3), &[hp(1.0, 0.0, 1.0), hp(0.0, 1.0, 1.0)]);
        assert_eq!(s.u, Vec2::new(0.2, 0.3));
        assert_eq!(s.status, QpStatus::Solved);
    }

    #[test]
    fn projects_onto_one_line_and_a_corner() {
        let s = solve(Vec2::new(3.0, 0.5), &[hp(2.0, 0.0, 2.0)]);
        assert_eq!(s.u, Vec2::new(1.0, 0.5));
        let s = solve(Vec2::new(3.0, 3.0), &[hp(1.0, 0.0, 1.0), hp(0.0, 1.0, 2.0)]);
        assert!((s.u - Vec2::new(1.0, 2.0)).norm() < 1e-14);
    }

    #[test]
    fn opposite_rows_are_relaxed_by_half_the_gap() {
        // u_x <= -1 and u_x >= 1: t* = 1, u_x = 0.
        let s = solve(
            Vec2::new(5.0, 2.0),
            &[hp(1.0, 0.0, -1.0), hp(-1.0, 0.0, -1.0)],
        );
        assert_eq!(s.status, QpStatus::Relaxed);
        assert!((s.relaxation - 1.0).abs() < 1e-12);
        assert!(s.u.x.abs() < 1e-8 && (s.u.y - 2.0).abs() < 1e-12);
    }

    #[test]
    fn triangle_relaxation() {
        // Three rows n_k·u <= -1 with normals 120° apart: t* = 1, optimum at the origin.
        let rows: Vec<HalfPlane> = (0..3)
            .map(|k| {
                let a = Vec2::new(1.0, 0.0).rotated(k as f64 * 2.0 * std::f64::consts::PI / 3.0);
                HalfPlane::new(a * 3.0, -3.0)
            })
            .collect();
        assert!((min_relaxation(&rows) - 1.0).abs() < 1e-12);
        let s = solve(Vec2::new(4.0, -7.0), &rows);
        assert_eq!(s.status, QpStatus::Relaxed);
        assert!(s.u.norm() < 1e-6);
    }

    #[test]
    fn zero_rows_are_ignored() {
        let s = solve(Vec2::new(1.0, 1.0), &[hp(0.0, 0.0, -1.0)]);
        assert_eq!((s.u, s.status), (Vec2::new(1.0, 1.0), QpStatus::Solved));
    }
}
