//! The QP solver as it was at 7fd33bd (before the performance work made it cheaper), kept verbatim below
//! this header as the test-only reference of `tests/qp_bits.rs`: the optimized
//! `phaseswarm_core::qp` must return exactly the same bits for every input. Only its module
//! documentation and unit tests are left out. Do not edit the code: it is the oracle.
#![allow(dead_code)]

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

/// `(a/‖a‖, b/‖a‖)`, or `None` for a zero (or NaN) normal.
#[inline]
fn normalized(row: &HalfPlane) -> Option<(Vec2, f64)> {
    let s = row.a.x * row.a.x + row.a.y * row.a.y;
    if (f64::MIN_POSITIVE..=f64::MAX).contains(&s) {
        // The common case, as `Vec2::norm` computes it.
        let n = s.sqrt();
        return (n > ZERO_NORMAL).then(|| (row.a / n, row.b / n));
    }
    normalized_rescaled(row)
}

/// [`normalized`] for a normal whose squared length overflows or underflows (or is NaN): scale
/// by the larger coordinate first.
#[cold]
fn normalized_rescaled(row: &HalfPlane) -> Option<(Vec2, f64)> {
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

/// Rows as the 1-D step and the checks see them: `hard` rows as given (already normalized,
/// once, by [`LimitSet::new`]), `soft` rows relaxed by `slack`. With no hard rows this is exactly
/// the slice of rows of the unlimited solver.
#[derive(Clone, Copy)]
struct Rows<'a> {
    hard: &'a [(Vec2, f64)],
    soft: &'a [HalfPlane],
    slack: f64,
}

impl<'a> Rows<'a> {
    /// Normalized rows `(n, c, slack)`: hard ones with slack 0.
    #[inline]
    fn iter(self) -> impl Iterator<Item = (Vec2, f64, f64)> + 'a {
        let slack = self.slack;
        self.hard.iter().map(|&(n, c)| (n, c, 0.0)).chain(
            self.soft
                .iter()
                .filter_map(normalized)
                .map(move |(n, c)| (n, c, slack)),
        )
    }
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
///
/// Written as two plain loops (the same arithmetic as [`Rows::iter`]: a hard row's slack is
/// 0): the chained iterator was left out of line by the compiler in some builds, which cost
/// about 1 % of a narrow-passage run.
#[inline]
fn all_within(rows: Rows<'_>, u: Vec2, tol: f64) -> bool {
    for &(n, c) in rows.hard {
        if n.dot(u) - c - 0.0 > tol {
            return false;
        }
    }
    for row in rows.soft {
        if let Some((n, c)) = normalized(row) {
            if n.dot(u) - c - rows.slack > tol {
                return false;
            }
        }
    }
    true
}

/// The 1-D step: the point of the line `u = p0 + s d` nearest `u_hat` that satisfies `prev`
/// (its soft rows relaxed by their slack), within `tol` in violation; `None` if no point of the
/// line does.
///
/// Bounds are intersections `s_j`; their rounding error grows like `1/|n_j · d|` for rows nearly
/// parallel to the line, so feasibility is judged by violation, never by the `s` interval alone:
/// a row is used as a bound only if ignoring it would violate it by more than `tol` at the
/// unconstrained optimum, an interval that is empty by rounding is resolved at the point of least
/// violation, and the result is verified against every row. An optimum pushed more than
/// [`FAR`] times the problem's scale away along the line (or not a number) is taken as
/// infeasible.
fn line_step(u_hat: Vec2, p0: Vec2, d: Vec2, prev: Rows<'_>, tol: f64) -> Option<Vec2> {
    let s_opt = (u_hat - p0).dot(d);
    let scale = 1.0 + s_opt.abs() + p0.norm();
    // A change of violation this small is rounding: such a row says nothing about s.
    let negligible = 8.0 * f64::EPSILON * scale;
    for skip_negligible in [true, false] {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        let (mut lo_w, mut hi_w) = (0.0, 0.0);
        for (nj, cj, slack) in prev.iter() {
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
        let shift = (s - s_opt).abs();
        if shift.is_nan() || shift > FAR * scale {
            // Only a row nearly parallel to the line can push the optimum this far: the line is
            // infeasible for every practical purpose (an inconsistent strip, up to rounding).
            return None;
        }
        let u = p0 + d * s;
        if all_within(prev, u, tol) {
            return Some(u);
        }
    }
    None
}

/// Project `u_hat` onto `{u : hard rows hold, n_k · u ≤ c_k + slack for the soft rows}`; `None`
/// if that set is empty (beyond the rounding tolerance). Hard rows are taken first.
fn project(u_hat: Vec2, hard: &[(Vec2, f64)], soft: &[HalfPlane], slack: f64) -> Option<Vec2> {
    let mut u = u_hat;
    let all = hard.len() + soft.len();
    for k in 0..all {
        let (row, prev, row_slack) = if k < hard.len() {
            let prev = Rows {
                hard: &hard[..k],
                soft: &[],
                slack,
            };
            (Some(hard[k]), prev, 0.0)
        } else {
            let j = k - hard.len();
            let prev = Rows {
                hard,
                soft: &soft[..j],
                slack,
            };
            (normalized(&soft[j]), prev, slack)
        };
        let Some((nk, ck)) = row else {
            continue;
        };
        let ck = ck + row_slack;
        if nk.dot(u) <= ck {
            continue;
        }
        // The optimum is on the line n_k · u = c_k: u = p0 + s d.
        let tol = FEAS_TOL * (1.0 + ck.abs() + u_hat.norm());
        u = line_step(u_hat, nk * ck, nk.perp(), prev, tol)?;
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
///
/// For finite rows and a finite `u_hat` (what the controller builds); the output for anything
/// else is unspecified (a row with a NaN normal is ignored, a non-finite `u_hat` gives a
/// non-finite `u`). [`try_solve`] checks its input and returns the same result.
pub fn solve(u_hat: Vec2, rows: &[HalfPlane]) -> QpSolution {
    if let Some(u) = project(u_hat, &[], rows, 0.0) {
        return QpSolution {
            u,
            status: QpStatus::Solved,
            relaxation: 0.0,
        };
    }
    let t_star = min_relaxation(rows).max(0.0);
    relax(u_hat, &[], rows, t_star).unwrap_or_else(|| {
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
fn relax(u_hat: Vec2, hard: &[(Vec2, f64)], soft: &[HalfPlane], t_star: f64) -> Option<QpSolution> {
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
    unit_rows: Vec<(Vec2, f64)>,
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
        let unit_rows = rows.iter().filter_map(normalized).collect();
        Ok(LimitSet {
            limit,
            rows,
            unit_rows,
            vertices,
        })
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
        let f = |u: Vec2| max_violation(soft, u, 0.0);
        let inside_tol =
            FEAS_TOL * (1.0 + self.vertices.iter().map(|v| v.norm()).fold(0.0, f64::max));
        let inside = |u: Vec2| {
            u.is_finite()
                && all_within(
                    Rows {
                        hard: &self.unit_rows,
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
            let Some((ni, ci)) = normalized(&soft[i]) else {
                continue;
            };
            for j in (i + 1)..n {
                let Some((nj, cj)) = normalized(&soft[j]) else {
                    continue;
                };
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
                for row_l in &soft[(j + 1)..] {
                    let Some((nl, cl)) = normalized(row_l) else {
                        continue;
                    };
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
        if n == 0 { f64::NEG_INFINITY } else { best }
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
    let hard = &limits.unit_rows[..];
    if hard.is_empty() {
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
