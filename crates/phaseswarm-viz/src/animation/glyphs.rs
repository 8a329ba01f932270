//! Text on the canvas, with the embedded DejaVu Sans.

use super::*;

/// Cap height of DejaVu Sans in em (1493 / 2048 font units).
pub(super) const CAP_HEIGHT_EM: f32 = 0.729;

pub(super) struct Text {
    pub(super) font: FontRef<'static>,
}

impl Text {
    pub(super) fn new() -> Option<Text> {
        FontRef::try_from_slice(dejavu::sans::regular())
            .ok()
            .map(|font| Text { font })
    }

    pub(super) fn width(&self, s: &str, size: f64) -> f64 {
        let font = self.font.as_scaled(PxScale::from(size as f32));
        f64::from(crate::text::advance_width(&font, s))
    }

    /// Lay out `s` with its left end at x = 0 and capital letters centred on y = 0; every
    /// covered pixel goes to `sink(x, y, coverage)` (offsets from that origin, whole pixels
    /// once `x0`, `y0` (the fractional part of the origin) are added).
    pub(super) fn raster(
        &self,
        s: &str,
        size: f64,
        x0: f64,
        y0: f64,
        mut sink: impl FnMut(i64, i64, f32),
    ) {
        let scale = PxScale::from(size as f32);
        let font = self.font.as_scaled(scale);
        let em =
            size as f32 * self.font.units_per_em().unwrap_or(2048.0) / self.font.height_unscaled();
        let baseline = y0 as f32 + 0.5 * CAP_HEIGHT_EM * em;
        let mut pen = x0 as f32;
        let mut prev = None;
        for c in s.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                pen += font.kern(p, id);
            }
            prev = Some(id);
            let glyph = id.with_scale_and_position(scale, point(pen, baseline));
            pen += font.h_advance(id);
            if let Some(outline) = self.font.outline_glyph(glyph) {
                let b = outline.px_bounds();
                let (bx, by) = (b.min.x as i64, b.min.y as i64);
                outline.draw(|x, y, cov| {
                    if cov > 1.0 / 255.0 {
                        sink(bx + i64::from(x), by + i64::from(y), cov.min(1.0));
                    }
                });
            }
        }
    }

    /// Draw `s` with capitals centred on `y`; `anchor` 0 puts its left end at `x`, 0.5 its
    /// centre, 1 its right end.
    pub(super) fn draw(
        &self,
        cv: &mut Canvas,
        s: &str,
        size: f64,
        at: (f64, f64),
        anchor: f64,
        c: Rgb,
    ) {
        let (x, y) = at;
        let left = x - anchor * self.width(s, size);
        let (ix, iy) = (left.floor(), y.floor());
        self.raster(s, size, left - ix, y - iy, |px, py, cov| {
            cv.blend(ix as i64 + px, iy as i64 + py, c, cov)
        });
    }

    /// Draw `s` reading upwards (rotated 90° counter-clockwise), centred on `(x, y)`.
    pub(super) fn draw_up(&self, cv: &mut Canvas, s: &str, size: f64, x: f64, y: f64, c: Rgb) {
        let half = (self.width(s, size) / 2.0).round() as i64;
        let (ix, iy) = (x.round() as i64, y.round() as i64);
        // Laid out horizontally around (0, 0); (dx, dy) goes to (dy, −dx).
        self.raster(s, size, 0.0, 0.0, |px, py, cov| {
            cv.blend(ix + py, iy - (px - half), c, cov)
        });
    }
}
