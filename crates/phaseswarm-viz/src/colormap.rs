//! A perceptually uniform colormap (viridis) as a small lookup table, and the value scale that
//! maps data onto it.

use plotters::style::RGBColor;

/// Viridis sampled at 0, 0.1, …, 1 (matplotlib's table); linear interpolation in between.
const VIRIDIS: [(u8, u8, u8); 11] = [
    (68, 1, 84),
    (72, 36, 117),
    (65, 68, 135),
    (53, 95, 141),
    (42, 120, 142),
    (33, 145, 140),
    (34, 168, 132),
    (68, 191, 112),
    (122, 209, 81),
    (189, 223, 38),
    (253, 231, 37),
];

/// Viridis at `u` ∈ [0, 1] (clamped; NaN maps to the low end).
pub(crate) fn viridis(u: f64) -> RGBColor {
    let u = if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) };
    let s = u * (VIRIDIS.len() - 1) as f64;
    let k = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |p: u8, q: u8| (p as f64 + f * (q as f64 - p as f64)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A fixed linear scale `[lo, hi]` onto the colormap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Scale {
    pub lo: f64,
    pub hi: f64,
}

impl Scale {
    /// The smallest scale holding every finite value; a degenerate or empty set gets a scale of
    /// width 1 around its value (or around 0).
    pub fn covering(values: impl IntoIterator<Item = f64>) -> Scale {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.into_iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return Scale { lo: -0.5, hi: 0.5 };
        }
        if hi - lo < 1e-9 * (1.0 + lo.abs().max(hi.abs())) {
            let mid = 0.5 * (lo + hi);
            return Scale {
                lo: mid - 0.5,
                hi: mid + 0.5,
            };
        }
        Scale { lo, hi }
    }

    /// The colour of `v` on this scale (clamped to the ends).
    pub fn color(&self, v: f64) -> RGBColor {
        viridis((v - self.lo) / (self.hi - self.lo))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_and_clamping() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(0.5), RGBColor(33, 145, 140));
        let RGBColor(_, g, _) = viridis(0.05);
        assert!(g > 1 && g < 36);
    }

    #[test]
    fn scale_covers_finite_values() {
        let s = Scale::covering([0.2, -1.0, f64::NAN, 3.0, f64::INFINITY]);
        assert_eq!(s, Scale { lo: -1.0, hi: 3.0 });
        assert_eq!(s.color(-1.0), viridis(0.0));
        assert_eq!(s.color(3.0), viridis(1.0));
        let d = Scale::covering([2.0, 2.0]);
        assert_eq!(d, Scale { lo: 1.5, hi: 2.5 });
        assert_eq!(Scale::covering([]), Scale { lo: -0.5, hi: 0.5 });
    }
}
