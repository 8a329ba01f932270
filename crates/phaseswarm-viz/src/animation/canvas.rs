//! Colours and a small anti-aliased RGB rasterizer: the canvas animation frames are drawn on.

pub(super) type Rgb = [u8; 3];

pub(super) const WHITE: Rgb = [255, 255, 255];
pub(super) const BLACK: Rgb = [0, 0, 0];
pub(super) const FIELD_FILL: Rgb = [250, 250, 250];
pub(super) const FIELD_EDGE: Rgb = [200, 200, 200];
pub(super) const OBSTACLE_FILL: Rgb = [160, 160, 160];
pub(super) const OBSTACLE_EDGE: Rgb = [90, 90, 90];
pub(super) const PATH: Rgb = [60, 60, 60];
pub(super) const TEXT: Rgb = [20, 20, 20];
pub(super) const TARGET: Rgb = [217, 95, 2];
pub(super) const TARGET_FILL_ALPHA: f32 = 0.10;
pub(super) const LEADER_RING: Rgb = [230, 0, 0];
pub(super) const TRAIL: Rgb = [200, 40, 40];

pub(super) fn rgb(c: plotters::style::RGBColor) -> Rgb {
    [c.0, c.1, c.2]
}

pub(super) fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    let m = |p: u8, q: u8| (f32::from(p) + t * (f32::from(q) - f32::from(p))).round() as u8;
    [m(a[0], b[0]), m(a[1], b[1]), m(a[2], b[2])]
}

// ---------------------------------------------------------------------------------------------
// A small anti-aliased RGB rasterizer.

#[derive(Clone)]
pub(super) struct Canvas {
    pub(super) w: usize,
    pub(super) h: usize,
    pub(super) px: Vec<u8>,
}

pub(super) fn clamp01(v: f64) -> f32 {
    v.clamp(0.0, 1.0) as f32
}

impl Canvas {
    pub(super) fn new(w: usize, h: usize, c: Rgb) -> Canvas {
        let mut px = Vec::with_capacity(w * h * 3);
        for _ in 0..w * h {
            px.extend_from_slice(&c);
        }
        Canvas { w, h, px }
    }

    #[inline]
    pub(super) fn blend(&mut self, x: i64, y: i64, c: Rgb, a: f32) {
        if a <= 0.0 || x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 {
            return;
        }
        let i = (y as usize * self.w + x as usize) * 3;
        if a >= 1.0 {
            self.px[i..i + 3].copy_from_slice(&c);
            return;
        }
        for (p, &q) in self.px[i..i + 3].iter_mut().zip(&c) {
            *p = (f32::from(*p) + a * (f32::from(q) - f32::from(*p))).round() as u8;
        }
    }

    /// Pixel ranges covering `[x0, x1] × [y0, y1]` (clipped to the canvas).
    pub(super) fn span(&self, x0: f64, x1: f64, y0: f64, y1: f64) -> (i64, i64, i64, i64) {
        (
            (x0.floor() as i64).max(0),
            (x1.ceil() as i64).min(self.w as i64 - 1),
            (y0.floor() as i64).max(0),
            (y1.ceil() as i64).min(self.h as i64 - 1),
        )
    }

    /// Axis-aligned rectangle with exact fractional coverage at its edges.
    pub(super) fn fill_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb, alpha: f32) {
        let (ax, bx, ay, by) = self.span(x0, x1, y0, y1);
        for y in ay..=by {
            let cy = (y1.min(y as f64 + 1.0) - y0.max(y as f64)).clamp(0.0, 1.0);
            for x in ax..=bx {
                let cx = (x1.min(x as f64 + 1.0) - x0.max(x as f64)).clamp(0.0, 1.0);
                self.blend(x, y, c, alpha * (cx * cy) as f32);
            }
        }
    }

    /// Filled disc of radius `r` with an outline of width `ow` inside its edge (`ow = 0`: none).
    pub(super) fn disc(&mut self, cx: f64, cy: f64, r: f64, fill: Rgb, outline: Rgb, ow: f64) {
        let (ax, bx, ay, by) = self.span(cx - r - 1.0, cx + r + 1.0, cy - r - 1.0, cy + r + 1.0);
        for y in ay..=by {
            let dy = y as f64 + 0.5 - cy;
            for x in ax..=bx {
                let dx = x as f64 + 0.5 - cx;
                let d = (dx * dx + dy * dy).sqrt();
                let outer = clamp01(r - d + 0.5);
                if outer <= 0.0 {
                    continue;
                }
                let c = if ow > 0.0 {
                    let inner = clamp01(r - ow - d + 0.5);
                    mix(outline, fill, inner / outer)
                } else {
                    fill
                };
                self.blend(x, y, c, outer);
            }
        }
    }

    /// Circle of radius `r` stroked with width `w`, at opacity `alpha`.
    pub(super) fn ring(&mut self, cx: f64, cy: f64, r: f64, w: f64, c: Rgb, alpha: f32) {
        let e = r + w / 2.0 + 1.0;
        let (ax, bx, ay, by) = self.span(cx - e, cx + e, cy - e, cy + e);
        for y in ay..=by {
            let dy = y as f64 + 0.5 - cy;
            for x in ax..=bx {
                let dx = x as f64 + 0.5 - cx;
                let d = (dx * dx + dy * dy).sqrt();
                self.blend(x, y, c, alpha * clamp01(w / 2.0 - (d - r).abs() + 0.5));
            }
        }
    }

    /// Disc of radius `r` at opacity `alpha`, without outline.
    pub(super) fn soft_disc(&mut self, cx: f64, cy: f64, r: f64, c: Rgb, alpha: f32) {
        let (ax, bx, ay, by) = self.span(cx - r - 1.0, cx + r + 1.0, cy - r - 1.0, cy + r + 1.0);
        for y in ay..=by {
            let dy = y as f64 + 0.5 - cy;
            for x in ax..=bx {
                let dx = x as f64 + 0.5 - cx;
                let d = (dx * dx + dy * dy).sqrt();
                self.blend(x, y, c, alpha * clamp01(r - d + 0.5));
            }
        }
    }

    /// Straight line of width `w` with round ends.
    pub(super) fn segment(&mut self, a: (f64, f64), b: (f64, f64), w: f64, c: Rgb) {
        let e = w / 2.0 + 1.0;
        let (ax, bx, ay, by) = self.span(
            a.0.min(b.0) - e,
            a.0.max(b.0) + e,
            a.1.min(b.1) - e,
            a.1.max(b.1) + e,
        );
        let (vx, vy) = (b.0 - a.0, b.1 - a.1);
        let len2 = vx * vx + vy * vy;
        for y in ay..=by {
            let py = y as f64 + 0.5;
            for x in ax..=bx {
                let px = x as f64 + 0.5;
                let s = if len2 > 0.0 {
                    (((px - a.0) * vx + (py - a.1) * vy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (qx, qy) = (a.0 + s * vx - px, a.1 + s * vy - py);
                let d = (qx * qx + qy * qy).sqrt();
                self.blend(x, y, c, clamp01(w / 2.0 - d + 0.5));
            }
        }
    }

    /// Polyline of width `w`, dashed `(on, off)` along its length when `dash` is given.
    pub(super) fn polyline(
        &mut self,
        pts: &[(f64, f64)],
        w: f64,
        c: Rgb,
        dash: Option<(f64, f64)>,
    ) {
        let Some((on, off)) = dash else {
            for p in pts.windows(2) {
                self.segment(p[0], p[1], w, c);
            }
            return;
        };
        if !(on > 0.0 && off > 0.0) {
            return self.polyline(pts, w, c, None);
        }
        // The dash state, carried across the vertices: drawing or not, and the length left.
        let (mut drawing, mut left) = (true, on);
        for p in pts.windows(2) {
            let (a, b) = (p[0], p[1]);
            let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            let at = |s: f64| (a.0 + (b.0 - a.0) * s / len, a.1 + (b.1 - a.1) * s / len);
            let mut s = 0.0;
            while s < len {
                let e = (s + left).min(len);
                if e <= s {
                    break;
                }
                if drawing {
                    self.segment(at(s), at(e), w, c);
                }
                left -= e - s;
                s = e;
                if left <= 1e-6 {
                    drawing = !drawing;
                    left = if drawing { on } else { off };
                }
            }
        }
    }

    /// Polygon (any simple polygon, even-odd rule), 4×4 samples per pixel.
    pub(super) fn polygon(&mut self, pts: &[(f64, f64)], c: Rgb) {
        if pts.len() < 3 {
            return;
        }
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let inside = |x: f64, y: f64| {
            let mut odd = false;
            let mut j = pts.len() - 1;
            for i in 0..pts.len() {
                let (pi, pj) = (pts[i], pts[j]);
                if (pi.1 > y) != (pj.1 > y) && x < pj.0 + (y - pj.1) * (pi.0 - pj.0) / (pi.1 - pj.1)
                {
                    odd = !odd;
                }
                j = i;
            }
            odd
        };
        let (ax, bx, ay, by) = self.span(x0, x1, y0, y1);
        for y in ay..=by {
            for x in ax..=bx {
                let mut hits = 0;
                for sy in 0..4 {
                    for sx in 0..4 {
                        let (qx, qy) = (
                            x as f64 + (sx as f64 + 0.5) / 4.0,
                            y as f64 + (sy as f64 + 0.5) / 4.0,
                        );
                        hits += usize::from(inside(qx, qy));
                    }
                }
                self.blend(x, y, c, hits as f32 / 16.0);
            }
        }
    }
}
