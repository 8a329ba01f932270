//! The fixed GIF palette and the quantizer that maps drawn colours onto it.

use super::*;

/// The fixed GIF palette: index 0 is the transparent colour of the difference frames (never a
/// drawing colour), then the exact colours of the drawing, greys, a 128-step viridis ramp, viridis
/// darkened (disc outlines), and the red and orange blends of the rings.
pub(super) fn palette() -> Vec<Rgb> {
    let mut p: Vec<Rgb> = vec![[255, 0, 255]];
    p.extend([
        WHITE,
        BLACK,
        FIELD_FILL,
        FIELD_EDGE,
        OBSTACLE_FILL,
        OBSTACLE_EDGE,
        PATH,
        TEXT,
        TARGET,
        mix(FIELD_FILL, TARGET, TARGET_FILL_ALPHA),
        LEADER_RING,
        TRAIL,
    ]);
    for k in 0..40 {
        let g = (k as f64 * 255.0 / 39.0).round() as u8;
        p.push([g, g, g]);
    }
    for k in 0..128 {
        p.push(rgb(viridis(k as f64 / 127.0)));
    }
    for k in 0..24 {
        let c = rgb(viridis(k as f64 / 23.0));
        p.push(mix(c, BLACK, 0.35));
        p.push(mix(c, BLACK, 0.7));
    }
    for k in 1..=8 {
        let t = k as f32 / 9.0;
        p.push(mix(FIELD_FILL, TARGET, t));
        p.push(mix(FIELD_FILL, LEADER_RING, t));
    }
    for k in 1..=4 {
        p.push(mix(LEADER_RING, BLACK, k as f32 / 5.0));
    }
    while p.len() < 256 {
        let k = p.len();
        p.push(mix(LEADER_RING, rgb(viridis((k % 8) as f64 / 7.0)), 0.5));
    }
    p.truncate(256);
    p
}

/// Maps RGB colours to the nearest palette entry (never index 0), through a lazily filled
/// 6-bits-per-channel table.
pub(super) struct Quantizer {
    pub(super) colors: Vec<Rgb>,
    pub(super) lut: Vec<u8>,
}

impl Quantizer {
    pub(super) fn new() -> Quantizer {
        Quantizer {
            colors: palette(),
            lut: vec![0; 1 << 18],
        }
    }

    pub(super) fn flat_palette(&self) -> Vec<u8> {
        self.colors.iter().flatten().copied().collect()
    }

    pub(super) fn nearest(&self, c: Rgb) -> u8 {
        let mut best = (u32::MAX, 1u8);
        for (k, p) in self.colors.iter().enumerate().skip(1) {
            let d = |a: u8, b: u8| (i32::from(a) - i32::from(b)).pow(2) as u32;
            let e = 3 * d(c[0], p[0]) + 4 * d(c[1], p[1]) + 2 * d(c[2], p[2]);
            if e < best.0 {
                best = (e, k as u8);
            }
        }
        best.1
    }

    #[inline]
    pub(super) fn index(&mut self, c: Rgb) -> u8 {
        let key =
            (usize::from(c[0] >> 2) << 12) | (usize::from(c[1] >> 2) << 6) | usize::from(c[2] >> 2);
        let v = self.lut[key];
        if v != 0 {
            return v;
        }
        // The centre of the table cell, so the result does not depend on drawing order.
        let centre = [(c[0] & !3) | 2, (c[1] & !3) | 2, (c[2] & !3) | 2];
        let v = self.nearest(centre);
        self.lut[key] = v;
        v
    }

    pub(super) fn quantize(&mut self, rgb: &[u8], out: &mut Vec<u8>) {
        out.clear();
        let mut last: Option<(Rgb, u8)> = None;
        for p in rgb.chunks_exact(3) {
            let c = [p[0], p[1], p[2]];
            let v = match last {
                Some((lc, lv)) if lc == c => lv,
                _ => self.index(c),
            };
            last = Some((c, v));
            out.push(v);
        }
    }
}
