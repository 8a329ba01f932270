//! Input limits ([`InputLimit`], [`LimitSet`], [`solve_limited`]): the hard rows of the QP.
//!
//! Hard rows that are never relaxed: the box `|u_x|, |u_y| ≤ u_max` (four rows, exact), or the disc `‖u‖ ≤ u_max` by the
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

use super::*;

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
        let inner = unit_rows.iter().map(|r| r.b).fold(f64::INFINITY, f64::min);
        let c_max = unit_rows.iter().map(|r| r.b).fold(0.0, f64::max);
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
    pub(super) fn hard(&self) -> Hard<'_> {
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
                .map(|&HalfPlane { a: n, b: c }| n.dot(u) - c - 0.0)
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
            let HalfPlane { a: ni, b: ci } = soft[i];
            for j in (i + 1)..n {
                let HalfPlane { a: nj, b: cj } = soft[j];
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
                for &HalfPlane { a: nl, b: cl } in &soft[(j + 1)..] {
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
