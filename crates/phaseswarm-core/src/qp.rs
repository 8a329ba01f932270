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
//! relative, which covers every rounding error, such rows would have been skipped anyway. Both
//! are in `qp/hard.rs`.
//!
//! **Input limits** ([`InputLimit`], [`LimitSet`], [`solve_limited`], in `qp/limits.rs`): hard
//! rows that are never relaxed, the CBF rows solved within them. The smallest relaxation and
//! the relaxed projection are in `qp/relax.rs`, the two-level program in `qp/priority.rs`, the
//! unit tests in `qp/tests.rs`.
//!
//! **Checked entry points.** [`solve`] trusts its input (finite, as the controller builds it).
//! [`try_solve`] and [`solve_limited`] first reject what cannot describe an input — a
//! non-finite nominal input or coefficient, or a nominal input or row offset `b/‖a‖` beyond
//! [`MAX_MAGNITUDE`] — with a [`QpError`], and on finite data they return exactly what [`solve`]
//! returns (bit for bit); their output is always finite.
//!
use crate::geometry::Vec2;

mod hard;
mod limits;
mod priority;
mod relax;
use hard::Hard;
pub use limits::{InputLimit, LimitSet, solve_limited};
pub use priority::solve_prioritized;
pub use relax::min_relaxation;
use relax::{min_relaxation_of, relax, solve_relaxed};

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

/// A normalized row `n · u ≤ c` as a [`HalfPlane`]: `n = a/‖a‖` (a unit vector), `c = b/‖a‖`.
type UnitRow = HalfPlane;

/// `(a/‖a‖, b/‖a‖)`, or `None` for a zero (or NaN) normal.
#[inline]
fn normalized(row: &HalfPlane) -> Option<UnitRow> {
    let s = row.a.x * row.a.x + row.a.y * row.a.y;
    if (f64::MIN_POSITIVE..=f64::MAX).contains(&s) {
        // The common case, as `Vec2::norm` computes it. No zero row can get here: `n` is at
        // least `sqrt(f64::MIN_POSITIVE)` ≈ 1.5e-154, far above `ZERO_NORMAL`.
        let n = s.sqrt();
        return Some(HalfPlane::new(row.a / n, row.b / n));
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
    Some(HalfPlane::new(a / r, row.b / m / r))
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

/// Largest normalized violation `n_j · u − c_j − slack` over `rows` (−inf when empty).
fn max_violation(rows: &[HalfPlane], u: Vec2, slack: f64) -> f64 {
    rows.iter()
        .filter_map(normalized)
        .map(|HalfPlane { a: n, b: c }| n.dot(u) - c - slack)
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
        let violated = |rows: &[UnitRow]| {
            rows.iter()
                .any(|&HalfPlane { a: n, b: c }| n.dot(u) - c - 0.0 > tol)
        };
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
    for &HalfPlane { a: n, b: c } in rows.soft {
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
    for &HalfPlane { a: nj, b: cj } in rows {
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
const NEUTRAL: UnitRow = HalfPlane::new(Vec2::ZERO, f64::INFINITY);

/// Rows a program of at most this many rows normalizes into a buffer on the stack (larger ones
/// into a `Vec`).
const STACK_ROWS: usize = 128;

/// `f` called with a buffer of at least `n` rows (zeroed): on the stack, as small as `n` allows
/// (clearing the buffer is its price, so a program of 6 rows does not clear room for 32; a
/// buffer of up to 10 rows is cleared by inline stores, larger ones call `memset`), or on the
/// heap above [`STACK_ROWS`].
#[inline(always)]
fn with_unit_buffer<R>(n: usize, f: impl FnOnce(&mut [UnitRow]) -> R) -> R {
    const ZERO: UnitRow = HalfPlane::new(Vec2::ZERO, 0.0);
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
        let HalfPlane { a: nk, b: ck } = hard.rows[k];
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
                Some(r) => (r.a, r.b),
                None => {
                    unit[k] = NEUTRAL;
                    continue;
                }
            }
        };
        unit[k] = HalfPlane::new(nk, ck);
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

/// [`solve`] for rows already normalized by the caller: each row's normal is a unit vector
/// (to a few units of rounding) with `b` in units of it, or the neutral row `(0, +∞)`
/// ([`unit_row`]), which holds everywhere. The rows are used as they are, with no
/// normalization of their own: the 1-D steps read them directly. The solution is [`solve`]'s
/// for the same rows up to the rounding of that normalization (`‖a‖ = 1 ± ε` divided out).
#[inline]
pub fn solve_normalized(u_hat: Vec2, rows: &[HalfPlane]) -> QpSolution {
    let mut u = u_hat;
    let mut feasible = true;
    for k in 0..rows.len() {
        let HalfPlane { a: nk, b: ck } = rows[k];
        // (`+ 0.0` as in `project_into`'s slack: it turns a −0 offset into +0.)
        let ck = ck + 0.0;
        if nk.dot(u) <= ck {
            continue;
        }
        let tol = FEAS_TOL * (1.0 + ck.abs() + u_hat.norm());
        let prev = Rows {
            hard: Hard::NONE,
            soft: &rows[..k],
            slack: 0.0,
        };
        match line_step(u_hat, nk * ck, nk.perp(), prev, tol) {
            Some(next) => u = next,
            None => {
                feasible = false;
                break;
            }
        }
    }
    if feasible {
        QpSolution {
            u,
            status: QpStatus::Solved,
            relaxation: 0.0,
        }
    } else {
        solve_relaxed(u_hat, rows)
    }
}

/// `row` normalized as the solvers normalize it (`(a/‖a‖, b/‖a‖)`), or the neutral row
/// `(0, +∞)` for a zero or NaN normal: a row for [`solve_normalized`].
#[inline]
pub fn unit_row(row: &HalfPlane) -> HalfPlane {
    normalized(row).unwrap_or(NEUTRAL)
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
        if let Some(HalfPlane { b: c, .. }) = normalized(row) {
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

#[cfg(test)]
mod tests;
