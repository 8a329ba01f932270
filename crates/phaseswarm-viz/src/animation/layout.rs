//! Where the field, the colour bar and the labels go in a frame, and the metre ticks.

use super::*;

/// Round tick values in `[lo, hi]`, about `target` of them, and the decimals that show them.
pub(super) fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, usize) {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return (vec![lo], 0);
    }
    let raw = (hi - lo) / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let (step, extra) = [(1.0, 0), (2.0, 0), (2.5, 1), (5.0, 0), (10.0, 0)]
        .into_iter()
        .find(|(m, _)| m * mag >= raw * (1.0 - 1e-9))
        .map(|(m, e)| (m * mag, e))
        .unwrap_or((10.0 * mag, 0));
    let decimals = ((-step.log10().floor()).max(0.0) as usize + extra).min(9);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    ((first..=last).map(|k| k as f64 * step).collect(), decimals)
}

pub(super) struct Layout {
    pub(super) w: usize,
    pub(super) h: usize,
    /// Font and line scale (1 at 720×600).
    pub(super) u: f64,
    /// Field rectangle in pixels: left, top, right, bottom.
    pub(super) fx0: f64,
    pub(super) fy0: f64,
    pub(super) fx1: f64,
    pub(super) fy1: f64,
    /// World coordinates of the field rectangle's lower-left corner, and pixels per metre.
    pub(super) wlo: Vec2,
    pub(super) s: f64,
    /// Colour bar rectangle.
    pub(super) bar: (f64, f64, f64, f64),
}

impl Layout {
    pub(super) fn new(sc: &Scenario, size: (u32, u32)) -> Layout {
        let (w, h) = (size.0 as usize, size.1 as usize);
        // Never below 0.7, so text stays readable in small pictures (the field shrinks instead).
        let u = (size.0 as f64 / 720.0).min(size.1 as f64 / 600.0).max(0.7);
        let (left, right, top, bottom) = (48.0 * u, 122.0 * u, 36.0 * u, 60.0 * u);
        let (lo, hi) = sc.field;
        let pad = 0.02 * (hi.x - lo.x).max(hi.y - lo.y);
        let (bw, bh) = (hi.x - lo.x + 2.0 * pad, hi.y - lo.y + 2.0 * pad);
        let (aw, ah) = (w as f64 - left - right, h as f64 - top - bottom);
        let s = (aw / bw).min(ah / bh);
        let (pw, ph) = (bw * s, bh * s);
        let fx0 = left + 0.5 * (aw - pw);
        let fy0 = top + 0.5 * (ah - ph);
        let bar_x = fx0 + pw + 22.0 * u;
        let bar_h = 0.8 * ph;
        let bar_y = fy0 + 0.5 * (ph - bar_h);
        Layout {
            w,
            h,
            u,
            fx0,
            fy0,
            fx1: fx0 + pw,
            fy1: fy0 + ph,
            wlo: Vec2::new(lo.x - pad, lo.y - pad),
            s,
            // Whole pixels, so every row of the bar is one colour.
            bar: (
                bar_x.round(),
                bar_y.round(),
                (bar_x + 14.0 * u).round(),
                (bar_y + bar_h).round(),
            ),
        }
    }

    #[inline]
    pub(super) fn px(&self, p: Vec2) -> (f64, f64) {
        (
            self.fx0 + (p.x - self.wlo.x) * self.s,
            self.fy1 - (p.y - self.wlo.y) * self.s,
        )
    }
}
