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
/// Relative tolerance on a row's violation (in units of `c = b/‖a‖`), scaled by
/// `1 + |c_k| + ‖û‖`: the size of the rounding errors the 1-D step makes.
const FEAS_TOL: f64 = 1e-10;
/// `|sin|` below which two unit normals count as antiparallel in the dual enumeration of `t*`.
const PARALLEL: f64 = 1e-12;
/// A 1-D optimum farther than this (relative to the problem's scale) from the unconstrained one
/// is taken as a sign of an inconsistent, nearly parallel pair of rows.
const FAR: f64 = 1e9;
/// Margin added to `t*` before projecting onto the relaxed set (relative to `1 + t*`).
pub const RELAX_MARGIN: f64 = 1e-9;

#[inline]
fn normalized(row: &HalfPlane) -> Option<(Vec2, f64)> {
    let n = row.a.norm();
    (n > ZERO_NORMAL).then(|| (row.a / n, row.b / n))
}

/// Largest normalized violation `n_j · u − c_j − slack` over `rows` (−inf when empty).
fn max_violation(rows: &[HalfPlane], u: Vec2, slack: f64) -> f64 {
    rows.iter()
        .filter_map(normalized)
        .map(|(n, c)| n.dot(u) - c - slack)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Whether every row holds within `tol`: `max_violation(rows, u, slack) <= tol`, decided row by
/// row (stopping at the first violated row). The same answer: the maximum is ≤ `tol` exactly
/// when no row's violation is > `tol` (a NaN violation is skipped by `f64::max` and is not
/// `> tol` either; no rows give −inf ≤ `tol`).
#[inline]
fn all_within(rows: &[HalfPlane], u: Vec2, slack: f64, tol: f64) -> bool {
    !rows
        .iter()
        .filter_map(normalized)
        .any(|(n, c)| n.dot(u) - c - slack > tol)
}

/// The 1-D step: the point of the line `u = p0 + s d` nearest `u_hat` that satisfies `prev`
/// (relaxed by `slack`), within `tol` in violation; `None` if no point of the line does.
///
/// Bounds are intersections `s_j`; their rounding error grows like `1/|n_j · d|` for rows nearly
/// parallel to the line, so feasibility is judged by violation, never by the `s` interval alone:
/// a row is used as a bound only if ignoring it would violate it by more than `tol` at the
/// unconstrained optimum, an interval that is empty by rounding is resolved at the point of least
/// violation, and the result is verified against every row. An optimum pushed more than
/// [`FAR`] times the problem's scale away along the line is taken as infeasible.
fn line_step(
    u_hat: Vec2,
    p0: Vec2,
    d: Vec2,
    prev: &[HalfPlane],
    slack: f64,
    tol: f64,
) -> Option<Vec2> {
    let s_opt = (u_hat - p0).dot(d);
    let scale = 1.0 + s_opt.abs() + p0.norm();
    // A change of violation this small is rounding: such a row says nothing about s.
    let negligible = 8.0 * f64::EPSILON * scale;
    for skip_negligible in [true, false] {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        let (mut lo_w, mut hi_w) = (0.0, 0.0);
        for row in prev {
            let Some((nj, cj)) = normalized(row) else {
                continue;
            };
            let denom = nj.dot(d);
            let num = cj + slack - nj.dot(p0);
            if denom == 0.0 {
                if num < -tol {
                    return None;
                }
                continue;
            }
            let sj = num / denom;
            // The row's violation at s is denom · (s − s_j) (or its negative).
            if skip_negligible && (denom * (s_opt - sj)) <= negligible {
                continue;
            }
            if denom > 0.0 {
                if sj < hi {
                    (hi, hi_w) = (sj, denom.abs());
                }
            } else if sj > lo {
                (lo, lo_w) = (sj, denom.abs());
            }
        }
        let s = if lo <= hi {
            s_opt.clamp(lo, hi)
        } else {
            // Empty, perhaps only by rounding: the point where the two binding rows are violated
            // equally (violation lo_w·hi_w/(lo_w+hi_w)·(lo − hi)).
            (lo_w * lo + hi_w * hi) / (lo_w + hi_w)
        };
        if (s - s_opt).abs() > FAR * scale {
            // Only a row nearly parallel to the line can push the optimum this far: the line is
            // infeasible for every practical purpose (an inconsistent strip, up to rounding).
            return None;
        }
        let u = p0 + d * s;
        if all_within(prev, u, slack, tol) {
            return Some(u);
        }
    }
    None
}

/// Project `u_hat` onto `{u : n_k · u ≤ c_k + slack}`; `None` if that set is empty (beyond the
/// rounding tolerance).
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
        let tol = FEAS_TOL * (1.0 + ck.abs() + u_hat.norm());
        u = line_step(u_hat, nk * ck, nk.perp(), &rows[..k], slack, tol)?;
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
    for _ in 0..12 {
        if let Some(u) = project_with_slack(u_hat, rows, t_star + margin) {
            // The relaxation reported is t*, unless rounding forced a wider one.
            let used = if margin > RELAX_MARGIN * (1.0 + t_star) {
                t_star + margin
            } else {
                t_star
            };
            return QpSolution {
                u,
                status: QpStatus::Relaxed,
                relaxation: used,
            };
        }
        // Only reached when rounding made the relaxed set look empty; widen and retry.
        margin *= 10.0;
    }
    // Unreachable for finite rows; stay honest if it ever happens: keep û, report its violation.
    let violation = max_violation(rows, u_hat, 0.0).max(0.0);
    QpSolution {
        u: u_hat,
        status: QpStatus::Relaxed,
        relaxation: violation,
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

    /// `all_within` is `max_violation(..) <= tol`, also with NaN and zero rows.
    #[test]
    fn all_within_agrees_with_max_violation() {
        let rows = [
            hp(1.0, 0.0, 1.0),
            hp(0.0, 0.0, -1.0),
            hp(f64::NAN, 1.0, 0.0),
            hp(-1.0, 2.0, 0.5),
            hp(0.3, -0.7, f64::NAN),
        ];
        for k in 0..=rows.len() {
            for u in [
                Vec2::new(0.5, 0.1),
                Vec2::new(2.0, 2.0),
                Vec2::new(-3.0, 1.0),
            ] {
                for (slack, tol) in [(0.0, 0.0), (0.1, 1e-10), (0.0, 0.6), (0.0, -0.2)] {
                    assert_eq!(
                        all_within(&rows[..k], u, slack, tol),
                        max_violation(&rows[..k], u, slack) <= tol,
                        "{k} rows, u {u:?}, slack {slack}, tol {tol}"
                    );
                }
            }
        }
    }

    #[test]
    fn zero_rows_are_ignored() {
        let s = solve(Vec2::new(1.0, 1.0), &[hp(0.0, 0.0, -1.0)]);
        assert_eq!((s.u, s.status), (Vec2::new(1.0, 1.0), QpStatus::Solved));
    }
}
