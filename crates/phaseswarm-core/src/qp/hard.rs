//! The hard rows of a projection ([`Hard`]): the normalized rows of a
//! [`LimitSet`](super::LimitSet) with the disc they all contain, and the two ways the 1-D steps
//! pass over them without a change of result: [`Hard::deep_inside`] (a point so far inside that
//! no hard row can tell) and [`Hard::window`] (only the rows facing a point, found by the
//! approximate angle [`approx_atan2`]).

use super::UnitRow;
use crate::geometry::Vec2;

/// Relative margin of [`Hard::deep_inside`]: 4,500 units of rounding, far above the rounding
/// error of any quantity it covers (a few units of rounding each).
const DEEP: f64 = 1e-12;

/// The hard rows of a [`LimitSet`](super::LimitSet) (or a prefix of them), with the disc every
/// one of them contains: `inner = min_j c_j` and `c_max = max_j c_j` (unit normals, so a point
/// with `‖u‖ < inner` satisfies them all).
#[derive(Clone, Copy)]
pub(super) struct Hard<'a> {
    pub(super) rows: &'a [UnitRow],
    pub(super) inner: f64,
    pub(super) c_max: f64,
    /// Rows of the whole polygon: row `j` has its normal at the angle `2πj/sides` (the box's
    /// four rows too); `rows` may be a prefix of them.
    pub(super) sides: usize,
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
pub(super) fn approx_atan2(y: f64, x: f64) -> f64 {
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
pub(super) struct Window {
    pub(super) first: std::ops::Range<usize>,
    pub(super) second: std::ops::Range<usize>,
}

impl Window {
    /// The first row of the window at or after `k`, or `n` (the number of rows) if none.
    pub(super) fn next(&self, k: usize, n: usize) -> usize {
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
    pub(super) const NONE: Hard<'static> = Hard {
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
    pub(super) fn window(&self, q: Vec2, scale: f64) -> Option<Window> {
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
    pub(super) fn deep_inside(&self, r: f64, scale: f64) -> bool {
        r <= self.inner - DEEP * (scale + self.c_max + self.inner)
    }
}
