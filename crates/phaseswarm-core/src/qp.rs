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
//! point, `O(n²)` in the worst case, no iteration tolerance and no allocation (up to
//! 128 rows; more are normalized into one `Vec`).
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
//! Rows with a zero normal (`‖a‖ ≤ 1e-300`) say nothing about `u` and are ignored. A row is
//! normalized with `sqrt(a_x² + a_y²)` when that sum is a normal float, and with a rescaled
//! norm when it would overflow or underflow, so huge (`1e300`) and tiny (`1e-250`) coefficients
//! describe the same half-plane as moderate ones.
//!
//! **Cost** (bit for bit the results of the straightforward implementation, which
//! `tests/qp_bits.rs` keeps as its oracle): each row is normalized once per projection, into a
//! buffer on the stack sized to the program, which the 1-D steps read. Input-limit rows are
//! skipped where the point lies deep inside the limit polygon (`Hard::deep_inside`), and
//! otherwise all but the few rows facing the point (`Hard::window`): with a margin of 1e-12
//! relative, which covers every rounding error, such rows would have been skipped anyway.
//!
//! **Checked entry points.** [`solve`] trusts its input (finite, as the controller builds it).
//! [`try_solve`] and [`solve_limited`] first reject what cannot describe an input — a
//! non-finite nominal input or coefficient, or a nominal input or row offset `b/‖a‖` beyond
//! [`MAX_MAGNITUDE`] — with a [`QpError`], and on finite data they return exactly what [`solve`]
//! returns (bit for bit); their output is always finite.
//!
//! **Input limits** ([`InputLimit`], [`LimitSet`], [`solve_limited`]). Hard rows that are never
//! relaxed: the box `|u_x|, |u_y| ≤ u_max` (four rows, exact), or the disc `‖u‖ ≤ u_max` by the
//! regular `k`-gon inscribed in it (edge normals at angles `2πj/k`, offsets `u_max cos(π/k)`).
//! The `k`-gon lies inside the disc, so `‖u‖ ≤ u_max` always holds; it contains the disc of
//! radius `u_max cos(π/k)`, so it gives up at most `ε_k = u_max (1 − cos(π/k)) ≤ u_max π²/(2k²)`
//! of magnitude in any direction (0.12 % of `u_max` for the default `k` = [`DISC_SIDES`] = 64)
//! — see [`LimitSet::error_bound`]. The CBF rows are then solved within the limits: if they have
//! a common point inside the limit set the result is `Solved`; otherwise only the CBF rows are
//! relaxed, uniformly by the smallest `t*` for which the relaxed rows meet the limit set
//! (`t* = min_{u ∈ P} max_k (n_k · u − c_k)`, the minimum of a convex piecewise-linear function
//! over a polygon, found exactly among the polygon's vertices, the points of its edges where two
//! rows are equally violated and the points where three are), and the result is `Relaxed` with
//! that `t*` — the same status and meaning as without limits. The limit is finally enforced
//! exactly (a clamp to the box, a radial scaling onto the disc), so it holds bit for bit, the
//! CBF rows within the solver's tolerance as always.

use crate::geometry::Vec2;

mod priority;
pub use priority::solve_prioritized;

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
    /// The rows had no common point (within the input limits, if any); they were relaxed
    /// uniformly by the smallest `t*`.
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

/// Why [`try_solve`] or [`solve_limited`] rejected a program, or [`LimitSet::new`] a limit.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum QpError {
    /// The nominal input has a NaN or infinite coordinate.
    #[error("QP: the nominal input ({}, {}) is not finite", .0.x, .0.y)]
    NonFiniteNominal(Vec2),
    /// A row has a NaN or infinite coefficient.
    #[error("QP: row {index} ({}, {})·u ≤ {} has a non-finite coefficient", .row.a.x, .row.a.y, .row.b)]
    NonFiniteRow {
        /// Index of the row in the slice passed.
        index: usize,
        /// The row.
        row: HalfPlane,
    },
    /// The nominal input is larger than [`MAX_MAGNITUDE`].
    #[error("QP: the nominal input ({}, {}) exceeds the solver's range ±{MAX_MAGNITUDE:e}", .0.x, .0.y)]
    NominalOutOfRange(Vec2),
    /// A row's offset `b/‖a‖` (its distance from the origin) is larger than [`MAX_MAGNITUDE`].
    #[error(
        "QP: row {index} has offset b/‖a‖ = {offset:e}, beyond the solver's range ±{MAX_MAGNITUDE:e}"
    )]
    RowOutOfRange {
        /// Index of the row in the slice passed.
        index: usize,
        /// Its normalized offset (may be infinite when `b/‖a‖` overflows).
        offset: f64,
    },
    /// An input limit that is not a positive number (or `+∞`) up to [`MAX_MAGNITUDE`], or a
    /// polygon with a number of sides outside `3..=`[`MAX_DISC_SIDES`].
    #[error(
        "input limit: u_max = {u_max} must be positive and at most {MAX_MAGNITUDE:e} (or +inf for none), sides = {sides} must be in 3..={MAX_DISC_SIDES}"
    )]
    InvalidLimit {
        /// The limit given.
        u_max: f64,
        /// The number of polygon sides given (4 for the box).
        sides: usize,
    },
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
/// Largest nominal input, row offset `b/‖a‖` and input limit the checked solvers accept: far
/// beyond any physical input, and small enough that no intermediate (squares, the far-vertex
/// guard `FAR · scale`) overflows.
pub const MAX_MAGNITUDE: f64 = 1e150;
/// Default number of sides of the polygon that stands for the disc `‖u‖ ≤ u_max`.
pub const DISC_SIDES: usize = 64;
/// Largest number of polygon sides [`LimitSet::new`] accepts.
pub const MAX_DISC_SIDES: usize = 4096;

/// A normalized row `(n, c)`: `n = a/‖a‖` (a unit vector), `c = b/‖a‖`.
type UnitRow = (Vec2, f64);

/// `(a/‖a‖, b/‖a‖)`, or `None` for a zero (or NaN) normal.
#[inline]
fn normalized(row: &HalfPlane) -> Option<UnitRow> {
    let s = row.a.x * row.a.x + row.a.y * row.a.y;
    if (f64::MIN_POSITIVE..=f64::MAX).contains(&s) {
        // The common case, as `Vec2::norm` computes it. No zero row can get here: `n` is at
        // least `sqrt(f64::MIN_POSITIVE)` ≈ 1.5e-154, far above `ZERO_NORMAL`.
        let n = s.sqrt();
        return Some((row.a / n, row.b / n));
    }
    normalized_rescaled(row)
}

/// [`normalized`] for a normal whose squared length overflows or underflows (or is NaN): scale
/// by the larger coordinate first.
#[cold]
fn normalized_rescaled(row: &HalfPlane) -> Option<UnitRow> {
    let m = row.a.x.abs().max(row.a.y.abs());
    if !(m.is_finite() && m > 0.0) {
        return None;
    }
    let a = row.a / m;
    let r = a.norm();
    // r ∈ [1, √2]: the true norm is m·r.
    if m * r <= ZERO_NORMAL {
        return None;
    }
    Some((a / r, row.b / m / r))
}

/// Rows as the 1-D step and the checks see them, all normalized: `hard` rows as given (by
/// [`LimitSet::new`]), `soft` rows (the CBF rows, normalized by [`project`] as it reaches
/// them) relaxed by `slack`.
#[derive(Clone, Copy)]
struct Rows<'a> {
    hard: Hard<'a>,
    soft: &'a [UnitRow],
    slack: f64,
}

/// Relative margin of [`Hard::deep_inside`]: 4,500 units of rounding, far above the rounding
/// error of any quantity it covers (a few units of rounding each).
const DEEP: f64 = 1e-12;

/// The hard rows of a [`LimitSet`] (or a prefix of them), with the disc every one of them
/// contains: `inner = min_j c_j` and `c_max = max_j c_j` (unit normals, so a point with
/// `‖u‖ < inner` satisfies them all).
#[derive(Clone, Copy)]
struct Hard<'a> {
    rows: &'a [UnitRow],
    inner: f64,
    c_max: f64,
    /// Rows of the whole polygon: row `j` has its normal at the angle `2πj/sides` (the box's
    /// four rows too); `rows` may be a prefix of them.
    sides: usize,
}

/// Hard rows of fewer than this many rows are always scanned whole (a [`Hard::window`] costs
/// about as much as two rows).
const WINDOW_MIN_ROWS: usize = 16;
/// Extra half-width (radians) of a [`Hard::window`]: above the error of [`approx_atan2`]
/// (0.0038 rad) plus the rounding of everything else (below 1e-7 rad).
const WINDOW_SLACK: f64 = 0.01;

/// `atan2(y, x)` within 0.0038 rad (for `(x, y) ≠ 0`), without libm: the octant's
/// `atan t ≈ t (π/4 + 0.273 (1 − t))`, `t ∈ [0, 1]` (Rajan, Wang, Inkol and Joyal 2006; the
/// bound is checked by a unit test), reflected into place.
#[inline]
fn approx_atan2(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (t, steep) = if ay > ax {
        (ax / ay, true)
    } else {
        (ay / ax, false)
    };
    let a = t * (FRAC_PI_4 + 0.273 * (1.0 - t));
    let a = if steep { FRAC_PI_2 - a } else { a };
    let a = if x < 0.0 { PI - a } else { a };
    if y < 0.0 { -a } else { a }
}

/// The rows of a [`Hard::window`], ascending: `first` then `second` (each clipped to the rows
/// present).
struct Window {
    first: std::ops::Range<usize>,
    second: std::ops::Range<usize>,
}

impl Window {
    /// The first row of the window at or after `k`, or `n` (the number of rows) if none.
    fn next(&self, k: usize, n: usize) -> usize {
        if k < self.first.end {
            k.max(self.first.start)
        } else if k < self.second.end {
            k.max(self.second.start)
        } else {
            n
        }
    }
}

impl Hard<'_> {
    /// No hard rows.
    const NONE: Hard<'static> = Hard {
        rows: &[],
        inner: f64::NEG_INFINITY,
        c_max: 0.0,
        sides: 0,
    };

    /// The rows that can tell at a point `q` (computed from quantities of magnitude up to
    /// `scale`) outside the disc of [`Hard::deep_inside`]: every other row lies so far inside
    /// at `q` that, as in `deep_inside`, its computed violation is negative (no bound in the
    /// first pass of a 1-D step, no violation in a check within a tolerance ≥ 0). `None` (scan
    /// them all) when the window would hold every row, for a non-finite point, and below
    /// [`WINDOW_MIN_ROWS`] rows.
    ///
    /// Why: with `m = DEEP · (scale + c_max + inner)` and `ρ = (inner − m)/‖q‖ < 1`, a row
    /// whose normal is more than `acos ρ` away from the direction of `q` has
    /// `n_j · q ≤ ‖q‖ cos(acos ρ) = inner − m`, so its violation is below `−m` up to a few
    /// units of rounding of `scale + c_max` (the argument of `deep_inside`). The window holds
    /// the rows within `(π/2)·√(1 − ρ) ≥ acos ρ` (on `[0, 1)`, `acos x / √(1 − x)` falls from
    /// π/2 at 0 to √2 near 1) plus [`WINDOW_SLACK`] of the direction of `q` (by [`approx_atan2`]), plus two
    /// rows on each side (the truncation of the index arithmetic).
    #[inline(never)]
    fn window(&self, q: Vec2, scale: f64) -> Option<Window> {
        if self.rows.len() < WINDOW_MIN_ROWS {
            return None;
        }
        let m = DEEP * (scale + self.c_max + self.inner);
        let ratio = (self.inner - m) / q.norm();
        if !(ratio > 0.0 && ratio < 1.0) {
            return None;
        }
        let half_width = std::f64::consts::FRAC_PI_2 * (1.0 - ratio).sqrt() + WINDOW_SLACK;
        let phi = approx_atan2(q.y, q.x);
        let per_radian = self.sides as f64 / (2.0 * std::f64::consts::PI);
        // Truncation moves an index by less than 1 toward 0: two rows of padding cover it.
        // (|phi| ≤ π and half_width < π/2 + 0.01: the products fit an i64 easily.)
        let lo = ((phi - half_width) * per_radian) as i64 - 2;
        let hi = ((phi + half_width) * per_radian) as i64 + 2;
        let k = self.sides as i64;
        let count = hi - lo + 1;
        if count >= k {
            return None;
        }
        let start = lo.rem_euclid(k) as usize;
        let (count, k) = (count as usize, k as usize);
        let n = self.rows.len();
        let clip = |a: usize, b: usize| a.min(n)..b.min(n);
        Some(if start + count <= k {
            Window {
                first: clip(start, start + count),
                second: 0..0,
            }
        } else {
            Window {
                first: clip(0, start + count - k),
                second: clip(start, k),
            }
        })
    }

    /// Whether a point of computed norm `r`, computed from quantities of magnitude up to
    /// `scale`, lies so far inside every hard row (`r ≤ inner − DEEP · (scale + c_max +
    /// inner)`) that no hard row can tell: its computed violation is negative (whatever the
    /// rounding of the norm, of `n_j · u − c_j`, or of the 1-D step's `n_j · d` and `s_j`, each
    /// off by a few units of rounding of `scale + c_max`), so it is no bound in the first pass
    /// of a 1-D step and holds in every check within a tolerance ≥ 0. A NaN is never inside.
    /// (Magnitudes are at most ~1e150 and the limit at least 1e-150 where hard rows exist, so
    /// nothing overflows and an underflow's absolute error, ≤ 5e-324, is far below the margin.)
    #[inline]
    fn deep_inside(&self, r: f64, scale: f64) -> bool {
        r <= self.inner - DEEP * (scale + self.c_max + self.inner)
    }
}

/// Largest normalized violation `n_j · u − c_j − slack` over `rows` (−inf when empty).
fn max_violation(rows: &[HalfPlane], u: Vec2, slack: f64) -> f64 {
    rows.iter()
        .filter_map(normalized)
        .map(|(n, c)| n.dot(u) - c - slack)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Whether every row holds within `tol`: `n_j · u − c_j − slack_j <= tol` for every row (a
/// hard row's slack is 0), decided row by row (stopping at the first violated row). This is
/// `max_violation(rows, u, slack) <= tol`: the maximum is ≤ `tol` exactly when no row's
/// violation is > `tol` (a NaN violation is skipped by `f64::max` and is not `> tol` either; no
/// rows give −inf ≤ `tol`).
///
/// The hard rows are not looked at when `u` lies deep inside them ([`Hard::deep_inside`]) and
/// `tol ≥ 0`: then each of them holds.
#[inline(always)]
fn all_within(rows: Rows<'_>, u: Vec2, tol: f64) -> bool {
    let hard = rows.hard;
    let hard_hold = hard.rows.is_empty() || (tol >= 0.0 && hard.deep_inside(u.norm(), u.norm()));
    if !hard_hold {
        let violated = |rows: &[UnitRow]| rows.iter().any(|&(n, c)| n.dot(u) - c - 0.0 > tol);
        match hard.window(u, u.norm()).filter(|_| tol >= 0.0) {
            // Only the rows of the window can be violated (the order does not matter here).
            Some(w) => {
                if violated(&hard.rows[w.first]) || violated(&hard.rows[w.second]) {
                    return false;
                }
            }
            None => {
                if violated(hard.rows) {
                    return false;
                }
            }
        }
    }
    for &(n, c) in rows.soft {
        if n.dot(u) - c - rows.slack > tol {
            return false;
        }
    }
    true
}

/// The bounds on `s` the rows of one slice put on the line `u = p0 + s d` (see [`line_step`]),
/// folded into `bounds`; `Err` when a row parallel to the line excludes all of it.
#[inline(always)]
fn fold_bounds<const SKIP_NEGLIGIBLE: bool>(
    rows: &[UnitRow],
    slack: f64,
    line: &Line,
    bounds: &mut Bounds,
) -> Result<(), ()> {
    for &(nj, cj) in rows {
        let denom = nj.dot(line.d);
        let num = cj + slack - nj.dot(line.p0);
        if denom == 0.0 {
            if num < -line.tol {
                return Err(());
            }
            continue;
        }
        let sj = num / denom;
        // The row's violation at s is denom · (s − s_j) (or its negative).
        if SKIP_NEGLIGIBLE && (denom * (line.s_opt - sj)) <= line.negligible {
            continue;
        }
        if denom > 0.0 {
            if sj < bounds.hi {
                (bounds.hi, bounds.hi_w) = (sj, denom.abs());
            }
        } else if sj > bounds.lo {
            (bounds.lo, bounds.lo_w) = (sj, denom.abs());
        }
    }
    Ok(())
}

/// The line of a [`line_step`] and the quantities its bounds are judged by.
#[derive(Clone, Copy)]
struct Line {
    p0: Vec2,
    d: Vec2,
    s_opt: f64,
    scale: f64,
    negligible: f64,
    tol: f64,
}

/// The interval `[lo, hi]` of `s` left so far, with the weights `|n_j · d|` of the rows that
/// set each end.
struct Bounds {
    lo: f64,
    hi: f64,
    lo_w: f64,
    hi_w: f64,
}

/// What one pass of [`line_step`] found.
enum Pass {
    /// A point of the line that satisfies every row.
    Found(Vec2),
    /// No point of the line does.
    Infeasible,
    /// The point found violates a row: try again with every row as a bound.
    Retry,
}

/// The 1-D step: the point of the line `u = p0 + s d` nearest `u_hat` that satisfies `prev`
/// (its soft rows relaxed by their slack), within `tol` in violation; `None` if no point of the
/// line does.
///
/// Bounds are intersections `s_j`; their rounding error grows like `1/|n_j · d|` for rows nearly
/// parallel to the line, so feasibility is judged by violation, never by the `s` interval alone:
/// a row is used as a bound only if ignoring it would violate it by more than `tol` at the
/// unconstrained optimum (the first pass; a second pass, when the first one's point violates a
/// row, takes every row as a bound), an interval that is empty by rounding is resolved at the
/// point of least violation, and the result is verified against every row. An optimum pushed
/// more than [`FAR`] times the problem's scale away along the line (or not a number) is taken
/// as infeasible.
#[inline(always)]
fn line_step(u_hat: Vec2, p0: Vec2, d: Vec2, prev: Rows<'_>, tol: f64) -> Option<Vec2> {
    let s_opt = (u_hat - p0).dot(d);
    let scale = 1.0 + s_opt.abs() + p0.norm();
    // A change of violation this small is rounding: such a row says nothing about s.
    let negligible = 8.0 * f64::EPSILON * scale;
    let line = Line {
        p0,
        d,
        s_opt,
        scale,
        negligible,
        tol,
    };
    match line_pass::<true>(&line, prev) {
        Pass::Found(u) => Some(u),
        Pass::Infeasible => None,
        Pass::Retry => line_step_again(line, prev),
    }
}

/// The second pass of [`line_step`] (rare: never in a narrow-passage run).
#[cold]
#[inline(never)]
fn line_step_again(line: Line, prev: Rows<'_>) -> Option<Vec2> {
    match line_pass::<false>(&line, prev) {
        Pass::Found(u) => Some(u),
        Pass::Infeasible | Pass::Retry => None,
    }
}

/// One pass of [`line_step`]: rows whose change of violation at the unconstrained optimum is
/// negligible are skipped as bounds when `SKIP_NEGLIGIBLE`.
#[inline(always)]
fn line_pass<const SKIP_NEGLIGIBLE: bool>(line: &Line, prev: Rows<'_>) -> Pass {
    let mut b = Bounds {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
        lo_w: 0.0,
        hi_w: 0.0,
    };
    // Hard rows first, with slack 0, as in `all_within`. In the first pass they are skipped
    // when the unconstrained optimum on the line lies deep inside them: then every one of them
    // would be skipped as negligible (its computed change of violation is negative), and none
    // parallel to the line can end the step (its `num` is positive).
    // Likewise the rows outside the window of that point (`Hard::window`): the others are
    // folded in their order.
    let hard = prev.hard;
    let hard_ok = if hard.rows.is_empty() {
        true
    } else if SKIP_NEGLIGIBLE && line.tol >= 0.0 {
        let q = line.p0 + line.d * line.s_opt;
        let scale = line.s_opt.abs() + line.p0.norm();
        if hard.deep_inside(q.norm(), scale) {
            true
        } else if let Some(w) = hard.window(q, scale) {
            fold_bounds::<SKIP_NEGLIGIBLE>(&hard.rows[w.first], 0.0, line, &mut b).is_ok()
                && fold_bounds::<SKIP_NEGLIGIBLE>(&hard.rows[w.second], 0.0, line, &mut b).is_ok()
        } else {
            fold_bounds::<SKIP_NEGLIGIBLE>(hard.rows, 0.0, line, &mut b).is_ok()
        }
    } else {
        fold_bounds::<SKIP_NEGLIGIBLE>(hard.rows, 0.0, line, &mut b).is_ok()
    };
    if !hard_ok || fold_bounds::<SKIP_NEGLIGIBLE>(prev.soft, prev.slack, line, &mut b).is_err() {
        return Pass::Infeasible;
    }
    let s = if b.lo <= b.hi {
        line.s_opt.clamp(b.lo, b.hi)
    } else {
        // Empty, perhaps only by rounding: the point where the two binding rows are violated
        // equally (violation lo_w·hi_w/(lo_w+hi_w)·(lo − hi)).
        (b.lo_w * b.lo + b.hi_w * b.hi) / (b.lo_w + b.hi_w)
    };
    let shift = (s - line.s_opt).abs();
    if shift.is_nan() || shift > FAR * line.scale {
        // Only a row nearly parallel to the line can push the optimum this far: the line is
        // infeasible for every practical purpose (an inconsistent strip, up to rounding).
        return Pass::Infeasible;
    }
    let u = line.p0 + line.d * s;
    if all_within(prev, u, line.tol) {
        Pass::Found(u)
    } else {
        Pass::Retry
    }
}

/// A zero row as [`project`] stores it among the normalized rows: `0 · u ≤ +∞`, which no use of
/// a stored row can tell from an absent one. In [`fold_bounds`] its `n · d` is 0 (or NaN when
/// the line is not finite) and its `num` is `+∞` (or NaN), so it neither ends the step nor moves
/// a bound (every comparison with NaN is false); in [`all_within`] its violation is `−∞` (or
/// NaN), never above the tolerance. So the 1-D steps see exactly the rows they saw when zero
/// rows were left out, in the same order.
const NEUTRAL: UnitRow = (Vec2::ZERO, f64::INFINITY);

/// Rows a program of at most this many rows normalizes into a buffer on the stack (larger ones
/// into a `Vec`).
const STACK_ROWS: usize = 128;

/// `f` called with a buffer of at least `n` rows (zeroed): on the stack, as small as `n` allows
/// (clearing the buffer is its price, so a program of 6 rows does not clear room for 32; a
/// buffer of up to 10 rows is cleared by inline stores, larger ones call `memset`), or on the
/// heap above [`STACK_ROWS`].
#[inline(always)]
fn with_unit_buffer<R>(n: usize, f: impl FnOnce(&mut [UnitRow]) -> R) -> R {
    const ZERO: UnitRow = (Vec2::ZERO, 0.0);
    // One call of `f` (which may be inlined here) whatever the size: each arm initializes
    // its own array.
    let (mut b8, mut b10, mut b16, mut b32, mut b128, mut heap);
    macro_rules! zeroed {
        ($buffer:ident = $init:expr) => {{
            $buffer = $init;
            &mut $buffer
        }};
    }
    let buffer: &mut [UnitRow] = match n {
        0..=8 => zeroed!(b8 = [ZERO; 8]),
        9..=10 => zeroed!(b10 = [ZERO; 10]),
        11..=16 => zeroed!(b16 = [ZERO; 16]),
        17..=32 => zeroed!(b32 = [ZERO; 32]),
        33..=STACK_ROWS => zeroed!(b128 = [ZERO; STACK_ROWS]),
        _ => zeroed!(heap = vec![ZERO; n]),
    };
    f(buffer)
}

/// The rows that are not zero, normalized, in their order, into `unit`; their number.
fn normalize_into(rows: &[HalfPlane], unit: &mut [UnitRow]) -> usize {
    let mut n = 0;
    for (row, slot) in rows.iter().filter_map(normalized).zip(unit.iter_mut()) {
        *slot = row;
        n += 1;
    }
    n
}

/// Project `u_hat` onto `{u : hard rows hold, n_k · u ≤ c_k + slack for the soft rows}`; `None`
/// if that set is empty (beyond the rounding tolerance). Hard rows are taken first.
///
/// Each soft row is normalized once, when the incremental projection reaches it, into a buffer
/// that the 1-D steps of later rows read.
#[inline(never)]
fn project(u_hat: Vec2, hard: Hard<'_>, soft: &[HalfPlane], slack: f64) -> Option<Vec2> {
    // Without hard rows, a copy of `project_into` that has no code for them.
    if hard.rows.is_empty() {
        with_unit_buffer(soft.len(), |unit| {
            project_into::<false>(unit, u_hat, Hard::NONE, soft, slack)
        })
    } else {
        with_unit_buffer(soft.len(), |unit| {
            project_into::<true>(unit, u_hat, hard, soft, slack)
        })
    }
}

/// The projection of `u_hat` onto the hard rows alone (the first steps of [`project`]); `None`
/// if they have no common point. `u_hat` itself when it lies deep inside them
/// ([`Hard::deep_inside`]): then every row holds at `u_hat` and none takes a step.
#[inline(never)]
fn project_hard(u_hat: Vec2, hard: Hard<'_>) -> Option<Vec2> {
    if hard.deep_inside(u_hat.norm(), u_hat.norm()) {
        return Some(u_hat);
    }
    let mut u = u_hat;
    // Rows outside the window of the current point hold there (`Hard::window`), so only the
    // rows of the window are checked; a step moves the point, and the window with it.
    let mut window = hard.window(u, u.norm());
    let mut k = 0;
    while k < hard.rows.len() {
        if let Some(w) = &window {
            k = w.next(k, hard.rows.len());
            if k == hard.rows.len() {
                break;
            }
        }
        let (nk, ck) = hard.rows[k];
        k += 1;
        // (`+ 0.0` as for a soft row's slack: it turns a −0 offset into +0.)
        let ck = ck + 0.0;
        if nk.dot(u) <= ck {
            continue;
        }
        // The optimum is on the line n_k · u = c_k: u = p0 + s d.
        let tol = FEAS_TOL * (1.0 + ck.abs() + u_hat.norm());
        // (A prefix of the rows: the disc inside all of them is inside these.)
        let prev = Rows {
            hard: Hard {
                rows: &hard.rows[..k - 1],
                ..hard
            },
            soft: &[],
            slack: 0.0,
        };
        u = line_step(u_hat, nk * ck, nk.perp(), prev, tol)?;
        window = hard.window(u, u.norm());
    }
    Some(u)
}

/// [`project`] with `unit` (at least `soft.len()` long) as the buffer of normalized soft rows;
/// `hard` is ignored unless `LIMITED`. Inlined: into [`project`], and into [`solve`], whose
/// first projection every decision makes, so that it pays for no second call.
#[inline(always)]
fn project_into<const LIMITED: bool>(
    unit: &mut [UnitRow],
    u_hat: Vec2,
    hard: Hard<'_>,
    soft: &[HalfPlane],
    slack: f64,
) -> Option<Vec2> {
    let hard = if LIMITED { hard } else { Hard::NONE };
    let mut u = if hard.rows.is_empty() {
        u_hat
    } else {
        project_hard(u_hat, hard)?
    };
    // `unit[j]` is soft row j normalized, for the 1-D steps of the rows after it; a zero row is
    // stored as `NEUTRAL`.
    let unit = &mut unit[..soft.len()];
    for k in 0..soft.len() {
        let row = &soft[k];
        // `normalized`, spelled out so that the common case stays in registers.
        let sq = row.a.x * row.a.x + row.a.y * row.a.y;
        let (nk, ck) = if (f64::MIN_POSITIVE..=f64::MAX).contains(&sq) {
            let n = sq.sqrt();
            (row.a / n, row.b / n)
        } else {
            match normalized_rescaled(row) {
                Some(r) => r,
                None => {
                    unit[k] = NEUTRAL;
                    continue;
                }
            }
        };
        unit[k] = (nk, ck);
        let ck = ck + slack;
        // (Not `>`: a NaN comparison must take the 1-D step, as it always did.)
        if nk.dot(u) <= ck {
            continue;
        }
        let tol = FEAS_TOL * (1.0 + ck.abs() + u_hat.norm());
        let prev = Rows {
            hard,
            soft: &unit[..k],
            slack,
        };
        u = line_step(u_hat, nk * ck, nk.perp(), prev, tol)?;
    }
    Some(u)
}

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
fn min_relaxation_of(rows: &[UnitRow]) -> f64 {
    let mut best = f64::NEG_INFINITY;
    let n = rows.len();
    for i in 0..n {
        let (ni, ci) = rows[i];
        for j in (i + 1)..n {
            let (nj, cj) = rows[j];
            if ni.cross(nj).abs() <= PARALLEL && ni.dot(nj) < 0.0 {
                best = best.max(-0.5 * (ci + cj));
            }
            for &(nk, ck) in &rows[(j + 1)..] {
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
///
/// For finite rows and a finite `u_hat` (what the controller builds); the output for anything
/// else is unspecified (a row with a NaN normal is ignored, a non-finite `u_hat` gives a
/// non-finite `u`). [`try_solve`] checks its input and returns the same result.
pub fn solve(u_hat: Vec2, rows: &[HalfPlane]) -> QpSolution {
    // `project(u_hat, Hard::NONE, rows, 0.0)`, with the projection inlined here.
    let solved = with_unit_buffer(rows.len(), |unit| {
        project_into::<false>(unit, u_hat, Hard::NONE, rows, 0.0)
    });
    match solved {
        Some(u) => QpSolution {
            u,
            status: QpStatus::Solved,
            relaxation: 0.0,
        },
        None => solve_relaxed(u_hat, rows),
    }
}

/// [`solve`] when the rows have no common point.
#[cold]
#[inline(never)]
fn solve_relaxed(u_hat: Vec2, rows: &[HalfPlane]) -> QpSolution {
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
fn relax(u_hat: Vec2, hard: Hard<'_>, soft: &[HalfPlane], t_star: f64) -> Option<QpSolution> {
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

/// Reject what cannot describe an input: see [`QpError`].
fn check_input(u_hat: Vec2, rows: &[HalfPlane]) -> Result<(), QpError> {
    if !u_hat.is_finite() {
        return Err(QpError::NonFiniteNominal(u_hat));
    }
    if u_hat.x.abs() > MAX_MAGNITUDE || u_hat.y.abs() > MAX_MAGNITUDE {
        return Err(QpError::NominalOutOfRange(u_hat));
    }
    for (index, row) in rows.iter().enumerate() {
        if !(row.a.is_finite() && row.b.is_finite()) {
            return Err(QpError::NonFiniteRow { index, row: *row });
        }
        if let Some((_, c)) = normalized(row) {
            if c.is_nan() || c.abs() > MAX_MAGNITUDE {
                return Err(QpError::RowOutOfRange { index, offset: c });
            }
        }
    }
    Ok(())
}

/// [`solve`] with its input checked: a non-finite nominal input or coefficient, or a nominal
/// input or row offset `b/‖a‖` beyond [`MAX_MAGNITUDE`], is an `Err`; otherwise the result of
/// [`solve`], bit for bit, whose `u` and `relaxation` are finite.
pub fn try_solve(u_hat: Vec2, rows: &[HalfPlane]) -> Result<QpSolution, QpError> {
    check_input(u_hat, rows)?;
    Ok(solve(u_hat, rows))
}

/// A limit on the input `u` itself (actuator saturation), as [`solve_limited`] enforces it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InputLimit {
    /// No limit: [`solve_limited`] is [`try_solve`].
    None,
    /// `|u_x| ≤ u_max` and `|u_y| ≤ u_max`, exactly (`+∞`: no limit).
    Box {
        /// The bound (N).
        u_max: f64,
    },
    /// `‖u‖ ≤ u_max` through the regular `sides`-gon inscribed in the disc (`+∞`: no limit);
    /// see [`LimitSet::error_bound`].
    Disc {
        /// The bound (N).
        u_max: f64,
        /// Sides of the inscribed polygon ([`DISC_SIDES`] by default).
        sides: usize,
    },
}

impl InputLimit {
    /// `‖u‖ ≤ u_max` with [`DISC_SIDES`] sides.
    pub const fn disc(u_max: f64) -> Self {
        InputLimit::Disc {
            u_max,
            sides: DISC_SIDES,
        }
    }
}

/// An [`InputLimit`] made ready for [`solve_limited`]: its hard rows and the vertices of its
/// polygon, computed once (a solve allocates nothing).
#[derive(Debug, Clone, PartialEq)]
pub struct LimitSet {
    limit: InputLimit,
    rows: Vec<HalfPlane>,
    /// `rows` normalized, as the solver uses them.
    unit_rows: Vec<UnitRow>,
    /// The smallest and the largest offset of `unit_rows` (see [`Hard`]).
    inner: f64,
    c_max: f64,
    vertices: Vec<Vec2>,
}

impl LimitSet {
    /// Check `limit` and build its rows: `u_max` must be in `[1/MAX_MAGNITUDE, MAX_MAGNITUDE]`
    /// (or `+∞`, no limit; squares of inputs of that size neither overflow nor underflow, so the
    /// limit is checked exactly), a disc's `sides` in `3..=`[`MAX_DISC_SIDES`].
    pub fn new(limit: InputLimit) -> Result<LimitSet, QpError> {
        let (u_max, sides) = match limit {
            InputLimit::None => (f64::INFINITY, 4),
            InputLimit::Box { u_max } => (u_max, 4),
            InputLimit::Disc { u_max, sides } => (u_max, sides),
        };
        let valid_max =
            (1.0 / MAX_MAGNITUDE..=MAX_MAGNITUDE).contains(&u_max) || u_max == f64::INFINITY;
        if !valid_max || !(3..=MAX_DISC_SIDES).contains(&sides) {
            return Err(QpError::InvalidLimit { u_max, sides });
        }
        let (rows, vertices) = if u_max == f64::INFINITY {
            (Vec::new(), Vec::new())
        } else if let InputLimit::Disc { .. } = limit {
            let k = sides as f64;
            let half = std::f64::consts::PI / k;
            let offset = u_max * half.cos();
            let rows = (0..sides)
                .map(|j| {
                    let (s, c) = (2.0 * half * j as f64).sin_cos();
                    HalfPlane::new(Vec2::new(c, s), offset)
                })
                .collect();
            let vertices = (0..sides)
                .map(|j| {
                    let (s, c) = (2.0 * half * j as f64 + half).sin_cos();
                    Vec2::new(c, s) * u_max
                })
                .collect();
            (rows, vertices)
        } else {
            let rows = vec![
                HalfPlane::new(Vec2::new(1.0, 0.0), u_max),
                HalfPlane::new(Vec2::new(0.0, 1.0), u_max),
                HalfPlane::new(Vec2::new(-1.0, 0.0), u_max),
                HalfPlane::new(Vec2::new(0.0, -1.0), u_max),
            ];
            let vertices = vec![
                Vec2::new(u_max, u_max),
                Vec2::new(-u_max, u_max),
                Vec2::new(-u_max, -u_max),
                Vec2::new(u_max, -u_max),
            ];
            (rows, vertices)
        };
        let unit_rows: Vec<UnitRow> = rows.iter().filter_map(normalized).collect();
        let inner = unit_rows.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
        let c_max = unit_rows.iter().map(|r| r.1).fold(0.0, f64::max);
        Ok(LimitSet {
            limit,
            rows,
            unit_rows,
            inner,
            c_max,
            vertices,
        })
    }

    /// The hard rows as the solver uses them (none without a finite limit).
    fn hard(&self) -> Hard<'_> {
        if self.unit_rows.is_empty() {
            return Hard::NONE;
        }
        Hard {
            rows: &self.unit_rows,
            inner: self.inner,
            c_max: self.c_max,
            sides: self.unit_rows.len(),
        }
    }

    /// The limit this set was built from.
    pub fn limit(&self) -> InputLimit {
        self.limit
    }

    /// The hard rows (none without a finite limit): the box's four, or the polygon's edges.
    pub fn rows(&self) -> &[HalfPlane] {
        &self.rows
    }

    /// The polygon's vertices, counter-clockwise (none without a finite limit).
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// How much of the limit the approximation gives up: every `u` with `‖u‖ ≤ u_max − ε` is
    /// admissible, and nothing beyond the stated limit is. `ε = u_max (1 − cos(π/k))` for the
    /// disc's `k`-gon (≤ `u_max π²/(2k²)`); 0 for the box and without a limit. Between the disc
    /// and the polygon the direction of a saturated input can turn by up to `π/k`: a
    /// projection onto the polygon is within `u_max (2 sin(π/(2k)) + 1 − cos(π/k))` of the
    /// projection onto the disc when no CBF row binds.
    pub fn error_bound(&self) -> f64 {
        match self.limit {
            InputLimit::Disc { u_max, sides } if u_max.is_finite() => {
                u_max * (1.0 - (std::f64::consts::PI / sides as f64).cos())
            }
            _ => 0.0,
        }
    }

    /// Whether `u` satisfies the stated limit exactly (`|u_x|, |u_y| ≤ u_max`, or `‖u‖ ≤ u_max`).
    pub fn contains(&self, u: Vec2) -> bool {
        match self.limit {
            InputLimit::None => true,
            InputLimit::Box { u_max } => u.x.abs() <= u_max && u.y.abs() <= u_max,
            InputLimit::Disc { u_max, .. } => u.norm() <= u_max,
        }
    }

    /// `u` moved onto the stated limit if rounding left it outside (by ~1e-10 relative at most).
    fn enforce(&self, u: Vec2) -> Vec2 {
        match self.limit {
            InputLimit::None => u,
            InputLimit::Box { u_max } => {
                Vec2::new(u.x.clamp(-u_max, u_max), u.y.clamp(-u_max, u_max))
            }
            InputLimit::Disc { u_max, .. } => {
                let mut u = u;
                while u.norm() > u_max {
                    u = u * (u_max / u.norm() * (1.0 - f64::EPSILON));
                }
                u
            }
        }
    }

    /// `t* = min_{u ∈ P} max_k (n_k · u − c_k)` over the polygon `P` of this set (not empty,
    /// bounded): the minimum of a convex piecewise-linear function over a polygon is attained at
    /// a vertex of its pieces' subdivision of `P` — a vertex of `P`, a point of an edge where
    /// two rows are equally violated, or an interior point where three are — and every
    /// candidate's value is an upper bound, so the smallest is `t*` (`-inf` without soft rows).
    fn min_relaxation_within(&self, soft: &[HalfPlane]) -> f64 {
        if soft.is_empty() {
            return f64::NEG_INFINITY;
        }
        with_unit_buffer(soft.len(), |unit| {
            let n = normalize_into(soft, unit);
            self.min_relaxation_within_of(&unit[..n])
        })
    }

    /// [`LimitSet::min_relaxation_within`] of soft rows already normalized (zero rows left
    /// out, so each row is normalized once, not once per candidate point): the same candidates
    /// in the same order, the same values.
    fn min_relaxation_within_of(&self, soft: &[UnitRow]) -> f64 {
        // `max_violation` of the rows (the same values, folded in the same order).
        let f = |u: Vec2| {
            soft.iter()
                .map(|&(n, c)| n.dot(u) - c - 0.0)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let inside_tol =
            FEAS_TOL * (1.0 + self.vertices.iter().map(|v| v.norm()).fold(0.0, f64::max));
        let inside = |u: Vec2| {
            u.is_finite()
                && all_within(
                    Rows {
                        hard: self.hard(),
                        soft: &[],
                        slack: 0.0,
                    },
                    u,
                    inside_tol,
                )
        };
        let mut best = f64::INFINITY;
        for &v in &self.vertices {
            best = best.min(f(v));
        }
        let k = self.vertices.len();
        let n = soft.len();
        for i in 0..n {
            let (ni, ci) = soft[i];
            for j in (i + 1)..n {
                let (nj, cj) = soft[j];
                // Rows i and j equally violated: g(u) = (n_i − n_j)·u − (c_i − c_j) = 0.
                let (dn, dc) = (ni - nj, ci - cj);
                for e in 0..k {
                    let (v0, v1) = (self.vertices[e], self.vertices[(e + 1) % k]);
                    let (g0, g1) = (dn.dot(v0) - dc, dn.dot(v1) - dc);
                    if (g0 <= 0.0 && g1 >= 0.0) || (g0 >= 0.0 && g1 <= 0.0) {
                        let w = if g0 == g1 { 0.0 } else { g0 / (g0 - g1) };
                        let u = v0 + (v1 - v0) * w;
                        best = best.min(f(u));
                    }
                }
                for &(nl, cl) in &soft[(j + 1)..] {
                    // And rows i and l: (n_i − n_l)·u = c_i − c_l.
                    let (en, ec) = (ni - nl, ci - cl);
                    let det = dn.cross(en);
                    if det == 0.0 {
                        continue;
                    }
                    let u = Vec2::new(dc * en.y - ec * dn.y, dn.x * ec - en.x * dc) / det;
                    // (The cheaper test first: only a better value needs the O(k) one.)
                    let v = f(u);
                    if v < best && inside(u) {
                        best = v;
                    }
                }
            }
        }
        best
    }
}

/// Eq. (15) within an input limit: the point nearest `u_hat` that satisfies every row and the
/// limit, or, when no point of the limit set satisfies every row, the point nearest `u_hat` in
/// the limit set that satisfies every row relaxed by the smallest such `t*` (`Relaxed`). The
/// limit holds exactly ([`LimitSet::contains`]); the rows within the solver's tolerance.
/// Without a finite limit, exactly [`try_solve`]. Input is checked as by [`try_solve`].
pub fn solve_limited(
    u_hat: Vec2,
    rows: &[HalfPlane],
    limits: &LimitSet,
) -> Result<QpSolution, QpError> {
    check_input(u_hat, rows)?;
    let hard = limits.hard();
    if hard.rows.is_empty() {
        return Ok(solve(u_hat, rows));
    }
    let sol = if let Some(u) = project(u_hat, hard, rows, 0.0) {
        QpSolution {
            u,
            status: QpStatus::Solved,
            relaxation: 0.0,
        }
    } else {
        let t_star = limits.min_relaxation_within(rows).max(0.0);
        relax(u_hat, hard, rows, t_star).unwrap_or_else(|| {
            // Not expected (the relaxed set contains the point that gave t*); stay inside the
            // limit and report the violation there.
            let u = project(u_hat, hard, &[], 0.0).unwrap_or(Vec2::ZERO);
            QpSolution {
                u,
                status: QpStatus::Relaxed,
                relaxation: max_violation(rows, u, 0.0).max(0.0),
            }
        })
    };
    Ok(QpSolution {
        u: limits.enforce(sol.u),
        ..sol
    })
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
                    let unit: Vec<UnitRow> = rows[..k].iter().filter_map(normalized).collect();
                    assert_eq!(
                        all_within(
                            Rows {
                                hard: Hard::NONE,
                                soft: &unit,
                                slack
                            },
                            u,
                            tol
                        ),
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

    /// A fixed stream of numbers in `[0, 1)` (xorshift64*).
    fn stream(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The line of a 1-D step in direction `angle` whose unconstrained optimum is `q`, at
    /// `s_opt` from its point `p0` (tolerance 0), and that optimum as the step computes it.
    fn line_through(q: Vec2, angle: f64, s_opt: f64) -> (Line, Vec2) {
        let d = Vec2::new(angle.cos(), angle.sin());
        let p0 = q - d * s_opt;
        let scale = 1.0 + s_opt.abs() + p0.norm();
        let line = Line {
            p0,
            d,
            s_opt,
            scale,
            negligible: 8.0 * f64::EPSILON * scale,
            tol: 0.0,
        };
        (line, p0 + d * s_opt)
    }

    /// Whether the first pass of a 1-D step along `line` skips every one of `rows`.
    fn first_pass_skips(rows: &[UnitRow], line: &Line) -> bool {
        let mut b = Bounds {
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
            lo_w: 0.0,
            hi_w: 0.0,
        };
        fold_bounds::<true>(rows, 0.0, line, &mut b).is_ok()
            && (b.lo, b.hi) == (f64::NEG_INFINITY, f64::INFINITY)
    }

    /// The claims of `Hard::deep_inside`, tested where they are tightest: points and lines at
    /// radii from `inner · (1 − 1e-8)` to `inner · (1 − 1e-16)`, in every direction. Where the
    /// test says "deep inside", every hard row's computed violation is negative, and the first
    /// pass of a 1-D step skips every hard row (no bound, no end of the step). Points it does
    /// not call deep inside must exist too (the margin is not vacuous).
    #[test]
    fn deep_inside_means_every_hard_row_holds() {
        let mut unit_f64 = stream(0x2545_f491_4f6c_dd1d);
        let limits = [
            InputLimit::Box { u_max: 1.0 },
            InputLimit::Box { u_max: 1e-150 },
            InputLimit::disc(1.0),
            InputLimit::disc(3.7e140),
            InputLimit::Disc {
                u_max: 2e-120,
                sides: 3,
            },
            InputLimit::Disc {
                u_max: 5.0,
                sides: MAX_DISC_SIDES,
            },
        ];
        let (mut inside, mut outside) = (0, 0);
        for limit in limits {
            let set = LimitSet::new(limit).unwrap();
            let hard = set.hard();
            for _ in 0..20_000 {
                let shrink = 1.0 - 10f64.powf(-8.0 - 8.0 * unit_f64());
                // Half of them along a row's normal, where the row is closest.
                let towards = if unit_f64() < 0.5 {
                    let angle = 2.0 * std::f64::consts::PI * unit_f64();
                    Vec2::new(angle.cos(), angle.sin())
                } else {
                    hard.rows[(unit_f64() * hard.rows.len() as f64) as usize].0
                };
                let u = towards * (hard.inner * shrink);
                if hard.deep_inside(u.norm(), u.norm()) {
                    inside += 1;
                    for &(n, c) in hard.rows {
                        assert!(
                            n.dot(u) - c - 0.0 < 0.0,
                            "{limit:?}: {u:?} violates ({n:?}, {c})"
                        );
                    }
                } else {
                    outside += 1;
                }
                // A line through u (its unconstrained optimum), from a point p0 on it.
                let angle = 2.0 * std::f64::consts::PI * unit_f64();
                let s_opt = (unit_f64() - 0.5) * 4.0 * hard.c_max;
                let (line, q) = line_through(u, angle, s_opt);
                if hard.deep_inside(q.norm(), line.s_opt.abs() + line.p0.norm()) {
                    assert!(
                        first_pass_skips(hard.rows, &line),
                        "{limit:?}: a hard row bounds the line through {q:?}"
                    );
                }
            }
        }
        assert!(
            inside > 10_000 && outside > 10_000,
            "{inside} inside, {outside} not"
        );
    }

    /// `approx_atan2` is within 0.0038 rad of `atan2` (dense samples of the octant's `t`, and
    /// every quadrant).
    #[test]
    fn approx_atan2_is_within_its_bound() {
        let mut worst: f64 = 0.0;
        for i in 0..=400_000 {
            let a = std::f64::consts::PI * (i as f64 / 200_000.0 - 1.0);
            for r in [1e-150, 1.0, 3e140] {
                let (y, x) = (a.sin() * r, a.cos() * r);
                let e = (approx_atan2(y, x) - y.atan2(x)).abs();
                let e = e.min((e - 2.0 * std::f64::consts::PI).abs());
                worst = worst.max(e);
            }
        }
        assert!(worst < 0.0038, "worst error {worst}");
        assert!(
            worst > 0.003,
            "worst error {worst}: the approximation is not the documented one"
        );
        // And the bound `Hard::window` puts on `acos`.
        for i in 0..1_000_000 {
            let x = i as f64 / 1e6;
            assert!(
                x.acos() <= std::f64::consts::FRAC_PI_2 * (1.0 - x).sqrt(),
                "acos {x}"
            );
        }
    }

    /// The claim of `Hard::window`: at points outside the inner disc (up to 100 times its
    /// radius, many of them just outside, some along a row's normal or between two rows), every
    /// row outside the window has a negative computed violation, at the point and on every line
    /// through it, and the window is mostly much smaller than the polygon.
    #[test]
    fn rows_outside_the_window_hold() {
        let mut unit_f64 = stream(0x9e37_79b9_7f4a_7c15);
        let (mut narrow, mut total) = (0, 0);
        for limit in [
            InputLimit::disc(1.0),
            InputLimit::disc(2e-140),
            InputLimit::Disc {
                u_max: 7e120,
                sides: 17,
            },
            InputLimit::Disc {
                u_max: 3.0,
                sides: MAX_DISC_SIDES,
            },
        ] {
            let set = LimitSet::new(limit).unwrap();
            let full = set.hard();
            for _ in 0..20_000 {
                // A prefix of the rows now and then, as `project_hard` passes them.
                let hard = if unit_f64() < 0.3 {
                    Hard {
                        rows: &full.rows[..(unit_f64() * full.rows.len() as f64) as usize],
                        ..full
                    }
                } else {
                    full
                };
                let grow = if unit_f64() < 0.5 {
                    1.0 + 10f64.powf(-16.0 + 14.0 * unit_f64())
                } else {
                    10f64.powf(2.0 * unit_f64())
                };
                let towards = match (unit_f64() * 3.0) as usize {
                    0 => full.rows[(unit_f64() * full.rows.len() as f64) as usize].0,
                    1 => {
                        let j = (unit_f64() * full.rows.len() as f64) as usize;
                        let a = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / full.sides as f64;
                        Vec2::new(a.cos(), a.sin())
                    }
                    _ => {
                        let a = 2.0 * std::f64::consts::PI * unit_f64();
                        Vec2::new(a.cos(), a.sin())
                    }
                };
                let q = towards * (hard.inner * grow);
                // The point as a checked point, and as the optimum of a line through it.
                let outside_point = hard.window(q, q.norm());
                let angle = 2.0 * std::f64::consts::PI * unit_f64();
                let (line, ql) = line_through(q, angle, (unit_f64() - 0.5) * 4.0 * q.norm());
                let outside_line = hard.window(ql, line.s_opt.abs() + line.p0.norm());
                if let Some(w) = outside_point {
                    total += 1;
                    if w.first.len() + w.second.len() < hard.rows.len() / 2 {
                        narrow += 1;
                    }
                    for (j, &(n, c)) in hard.rows.iter().enumerate() {
                        if !w.first.contains(&j) && !w.second.contains(&j) {
                            assert!(
                                n.dot(q) - c - 0.0 < 0.0,
                                "{limit:?}: row {j} outside the window at {q:?} is violated"
                            );
                        }
                    }
                }
                if let Some(w) = outside_line {
                    for (j, row) in hard.rows.iter().enumerate() {
                        if !w.first.contains(&j) && !w.second.contains(&j) {
                            assert!(
                                first_pass_skips(std::slice::from_ref(row), &line),
                                "{limit:?}: row {j} outside the window bounds the line through {ql:?}"
                            );
                        }
                    }
                }
            }
        }
        assert!(
            total > 40_000 && narrow * 2 > total,
            "{narrow} narrow windows of {total}"
        );
    }
}
