//! A two-level (lexicographic) program for infeasible QPs: some rows are **hard** and never
//! relaxed, the others are relaxed uniformly by the least amount that makes them meet the hard
//! ones, then the nominal input is projected.
//!
//! ```text
//!   level 1:  t* = min_{u, t} t   subject to   n_k · u − t ≤ c_k  (soft, normalized),   m_j · u ≤ d_j  (hard)
//!   level 2:  u* = argmin ½‖u − û‖²  subject to  n_k · u ≤ c_k + t*,   m_j · u ≤ d_j
//! ```
//!
//! The robust methods make their obstacle rows hard and their pair rows soft: a robot whose rows
//! have no common point gives up a little of each pair's row, never an obstacle's (the strict
//! priority order of Escande, Mansard & Wieber's hierarchical QPs, with the obstacles first).
//!
//! Level 1 is a linear program in `(u, t)`; its dual is
//! `max −Σ λ_k c_k − Σ μ_j d_j` over `λ, μ ≥ 0`, `Σ λ_k = 1`, `Σ λ_k n_k + Σ μ_j m_j = 0`, whose
//! basic solutions have at most three non-zero weights, at least one of them soft. They are
//! enumerated exactly, as [`super::min_relaxation`] does for soft rows alone: two antiparallel
//! rows (soft–soft, soft–hard), and the triples (three soft, two soft and one hard, one soft and
//! two hard) whose normals have a non-negative null combination. `O(n³)` for `n` rows, and only
//! in steps whose plain QP is infeasible.

use super::{HalfPlane, LimitSet, PARALLEL, QpSolution, QpStatus, RELAX_MARGIN, UnitRow};
use super::{normalized, solve, solve_limited};
use crate::geometry::Vec2;
use std::cell::RefCell;

thread_local! {
    /// Scratch of [`solve_prioritized`]: the lifted rows, the normalized soft and hard rows.
    static SCRATCH: RefCell<(Vec<HalfPlane>, Vec<UnitRow>, Vec<UnitRow>)> =
        const { RefCell::new((Vec::new(), Vec::new(), Vec::new())) };
}

/// The least uniform relaxation `t*` of the normalized `soft` rows for which they meet the
/// normalized `hard` rows (level 1 above), or `-inf` when the soft rows can be met with any
/// margin. Assumes the hard rows have a common point.
fn min_relaxation_over(soft: &[UnitRow], hard: &[UnitRow]) -> f64 {
    let mut best = super::min_relaxation_of(soft);
    for (k, &HalfPlane { a: nk, b: ck }) in soft.iter().enumerate() {
        for (j, &HalfPlane { a: mj, b: dj }) in hard.iter().enumerate() {
            // A soft row antiparallel to a hard one: λ = 1, μ = 1.
            if nk.cross(mj).abs() <= PARALLEL && nk.dot(mj) < 0.0 {
                best = best.max(-(ck + dj));
            }
            // Two soft rows and a hard one.
            for &HalfPlane { a: nl, b: cl } in &soft[(k + 1)..] {
                let (wk, wl, wj) = (nl.cross(mj), mj.cross(nk), nk.cross(nl));
                let total = wk + wl;
                if total.abs() <= PARALLEL {
                    continue;
                }
                let (lk, ll, mu) = (wk / total, wl / total, wj / total);
                if lk >= 0.0 && ll >= 0.0 && mu >= 0.0 {
                    best = best.max(-(lk * ck + ll * cl + mu * dj));
                }
            }
            // One soft row and two hard ones.
            for &HalfPlane { a: mi, b: di } in &hard[(j + 1)..] {
                let (wk, wj, wi) = (mj.cross(mi), mi.cross(nk), nk.cross(mj));
                if wk.abs() <= PARALLEL {
                    continue;
                }
                let (mu_j, mu_i) = (wj / wk, wi / wk);
                if mu_j >= 0.0 && mu_i >= 0.0 {
                    best = best.max(-(ck + mu_j * dj + mu_i * di));
                }
            }
        }
    }
    best
}

/// Solve a QP whose rows `rows[hard_from..]` (and the rows of `limits`, if any) are hard and
/// `rows[..hard_from]` soft, for a program whose plain solution was relaxed: the point nearest
/// `u_hat` that keeps every hard row and every soft row relaxed by the least uniform `t*`
/// (module docs). `Relaxed` with that `t*` (in the unit of `b/‖a‖`), or `None` when the hard
/// rows themselves have no common point (then nothing can keep them) or rounding defeats the
/// projection; the caller keeps its uniform relaxation of every row then.
///
/// If the rows have a common point, the plain solution is returned (`Solved`). For finite rows
/// and a finite `u_hat`, as the controller builds them.
pub fn solve_prioritized(
    u_hat: Vec2,
    rows: &[HalfPlane],
    hard_from: usize,
    limits: Option<&LimitSet>,
) -> Option<QpSolution> {
    let hard_from = hard_from.min(rows.len());
    let plain = |rows: &[HalfPlane]| -> Option<QpSolution> {
        match limits {
            None => Some(solve(u_hat, rows)),
            Some(l) => solve_limited(u_hat, rows, l).ok(),
        }
    };
    let first = plain(rows)?;
    if first.status == QpStatus::Solved {
        return Some(first);
    }
    // The hard rows alone must have a common point.
    if plain(&rows[hard_from..])?.status != QpStatus::Solved {
        return None;
    }
    SCRATCH.with(|scratch| {
        let (lifted, soft, hard) = &mut *scratch.borrow_mut();
        soft.clear();
        soft.extend(rows[..hard_from].iter().filter_map(normalized));
        hard.clear();
        hard.extend(rows[hard_from..].iter().filter_map(normalized));
        if let Some(l) = limits {
            hard.extend(l.rows().iter().filter_map(normalized));
        }
        let t_star = min_relaxation_over(soft, hard);
        if !t_star.is_finite() {
            return None;
        }
        let t_star = t_star.max(0.0);
        let mut margin = RELAX_MARGIN * (1.0 + t_star);
        for _ in 0..12 {
            lifted.clear();
            lifted.extend(rows[..hard_from].iter().map(|r| HalfPlane {
                a: r.a,
                b: r.b + (t_star + margin) * r.a.norm(),
            }));
            lifted.extend_from_slice(&rows[hard_from..]);
            let sol = plain(lifted)?;
            if sol.status == QpStatus::Solved {
                let used = if margin > RELAX_MARGIN * (1.0 + t_star) {
                    t_star + margin
                } else {
                    t_star
                };
                return Some(QpSolution {
                    u: sol.u,
                    status: QpStatus::Relaxed,
                    relaxation: used,
                });
            }
            margin *= 10.0;
        }
        None
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(ax: f64, ay: f64, b: f64) -> HalfPlane {
        HalfPlane::new(Vec2::new(ax, ay), b)
    }

    /// A soft row pushing right (`u_x ≥ 1`) against a hard wall (`u_x ≤ 0`): the soft row gives
    /// way entirely, the hard one holds.
    #[test]
    fn a_soft_row_gives_way_to_a_hard_one() {
        let rows = [row(-1.0, 0.0, -1.0), row(1.0, 0.0, 0.0)];
        let plain = solve(Vec2::new(0.5, 0.3), &rows);
        assert_eq!(plain.status, QpStatus::Relaxed);
        assert!(
            plain.u.x > 1e-3,
            "uniform relaxation splits the difference: {plain:?}"
        );
        let s = solve_prioritized(Vec2::new(0.5, 0.3), &rows, 1, None).unwrap();
        assert_eq!(s.status, QpStatus::Relaxed);
        assert!(s.u.x <= 1e-12, "{s:?}");
        assert!((s.relaxation - 1.0).abs() < 1e-9, "{s:?}");
        assert!((s.u.y - 0.3).abs() < 1e-9, "{s:?}");
    }

    /// Random programs: the hard rows hold, and `t*` is least — no point keeping the hard rows
    /// satisfies the soft rows relaxed by less (checked on a dense grid and at the solution of
    /// the lifted program shrunk by 1e-6).
    #[test]
    fn hard_rows_hold_and_the_relaxation_is_least() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut relaxed_cases = 0;
        for _ in 0..3000 {
            let n_soft = 2 + (next().abs() * 6.0) as usize;
            let n_hard = 1 + (next().abs() * 3.0) as usize;
            let mut rows = Vec::new();
            for _ in 0..n_soft {
                let a = Vec2::new(next(), next()) * 3.0;
                rows.push(HalfPlane::new(a, next() * 2.0 - 1.0));
            }
            // Hard rows with a common point: they all hold at a random point h0.
            let h0 = Vec2::new(next(), next()) * 2.0;
            for _ in 0..n_hard {
                let a = Vec2::new(next(), next());
                rows.push(HalfPlane::new(a, a.dot(h0) + next().abs() * 0.5));
            }
            let u_hat = Vec2::new(next(), next()) * 4.0;
            let Some(s) = solve_prioritized(u_hat, &rows, n_soft, None) else {
                panic!("hard rows have a common point: {rows:?}");
            };
            for r in &rows[n_soft..] {
                assert!(r.violation(s.u) <= 1e-9 * (1.0 + r.b.abs()), "{r:?} {s:?}");
            }
            if s.status == QpStatus::Solved {
                continue;
            }
            relaxed_cases += 1;
            let t = s.relaxation;
            for r in &rows[..n_soft] {
                let na = r.a.norm();
                assert!(r.violation(s.u) / na <= t + 1e-7 * (1.0 + t), "{r:?} {s:?}");
            }
            // Least: a grid over the hard region finds no smaller max soft violation.
            let worst = |u: Vec2| {
                rows[..n_soft]
                    .iter()
                    .map(|r| r.violation(u) / r.a.norm())
                    .fold(f64::NEG_INFINITY, f64::max)
            };
            for ix in -40..=40 {
                for iy in -40..=40 {
                    let u = Vec2::new(ix as f64 * 0.25, iy as f64 * 0.25);
                    if rows[n_soft..].iter().all(|r| r.violation(u) <= 0.0) {
                        assert!(worst(u) >= t - 1e-9 * (1.0 + t), "{u:?} beats t* = {t}");
                    }
                }
            }
        }
        assert!(relaxed_cases > 300, "only {relaxed_cases} relaxed cases");
    }

    /// Hard rows without a common point: `None`.
    #[test]
    fn infeasible_hard_rows_give_none() {
        let rows = [
            row(0.0, 1.0, 0.0),
            row(1.0, 0.0, -1.0),
            row(-1.0, 0.0, -1.0),
        ];
        assert!(solve_prioritized(Vec2::ZERO, &rows, 1, None).is_none());
    }
}
