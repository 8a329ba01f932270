//! Animated replays of recorded runs: the swarm moving through the field.
//!
//! Every animation frame shows the field at equal aspect ratio (one metre is the same number of
//! pixels in x and y) with metre ticks; the walls and obstacles filled grey; the target circle;
//! the leader's planned path (dashed) and the path it has travelled so far (solid red); every
//! robot as a disc of radius `r_s/2` coloured by its phase relative to the leader's phase, on a
//! viridis scale fixed for the whole animation (the smallest to the largest relative phase over
//! all recorded frames) and drawn as a colour bar with its ticks; the leader ringed in red; a white
//! dot ringed in black on every robot whose QP was relaxed in a recorded frame within that
//! animation frame's time slot (so no relaxation is skipped when frames are skipped); the title,
//! the time `t = … s` and the speed-up.
//!
//! Animation frame `k` shows the simulated time `t_0 + k · speed / fps` (see [`frame_times`]);
//! positions and phases are interpolated linearly between the two recorded frames around that
//! time (recordings are usually 0.2 s apart). Three outputs:
//!
//! - [`write_gif`]: an animated GIF, encoded here (the `gif` crate, no external program), with a
//!   fixed 256-colour palette (viridis ramp, greys and the few colours of the drawing, so no
//!   per-frame quantizer is needed) and each frame stored as the rectangle that changed since the
//!   previous one, unchanged pixels transparent;
//! - [`write_png_frame`]: one frame as a PNG still;
//! - [`render_rgb_frames`]: the frames as raw RGB bytes, for an external video encoder.
//!
//! Files are written under a hidden temporary name in the destination directory and renamed into
//! place when complete: a failure leaves no partial file.

use crate::VizError;
use crate::colormap::{Scale, viridis};
use crate::output::{format_tick, temp_sibling};
use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use phaseswarm_core::{Frame, Obstacle, QpTag, Scenario, Vec2};
use std::borrow::Cow;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Default picture size (pixels).
pub const DEFAULT_SIZE: (u32, u32) = (720, 600);
/// Default animation frames per second.
pub const DEFAULT_FPS: f64 = 15.0;
/// Default speed-up: simulated seconds per second of animation.
pub const DEFAULT_SPEED: f64 = 10.0;
/// Smallest picture size accepted.
pub const MIN_SIZE: (u32, u32) = (240, 180);
/// Largest picture size accepted.
pub const MAX_SIZE: (u32, u32) = (3840, 2160);
/// Highest frame rate accepted.
pub const MAX_FPS: f64 = 60.0;
/// Highest frame rate of a GIF: its frame delays are whole centiseconds and viewers treat delays
/// under 2 cs as 10 cs.
pub const MAX_GIF_FPS: f64 = 50.0;
/// Highest speed-up accepted.
pub const MAX_SPEED: f64 = 10_000.0;
/// Most animation frames one animation may have.
pub const MAX_FRAMES: usize = 20_000;
/// How long a GIF holds its last frame before looping (centiseconds).
pub const GIF_END_HOLD_CS: u16 = 150;

/// How an animation is rendered.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimationOptions {
    /// Picture size in pixels (width, height).
    pub size: (u32, u32),
    /// Animation frames per second.
    pub fps: f64,
    /// Speed-up: simulated seconds per second of animation.
    pub speed: f64,
    /// Title drawn at the top left (e.g. scenario, method and seed); may be empty.
    pub title: String,
}

impl Default for AnimationOptions {
    fn default() -> Self {
        AnimationOptions {
            size: DEFAULT_SIZE,
            fps: DEFAULT_FPS,
            speed: DEFAULT_SPEED,
            title: String::new(),
        }
    }
}

impl AnimationOptions {
    /// Check the size, the frame rate and the speed-up; the message names the option and the
    /// accepted range.
    pub fn check(&self) -> Result<(), String> {
        let (w, h) = self.size;
        if !(MIN_SIZE.0..=MAX_SIZE.0).contains(&w) || !(MIN_SIZE.1..=MAX_SIZE.1).contains(&h) {
            return Err(format!(
                "size {w}x{h} is out of range: width {}..={}, height {}..={} pixels",
                MIN_SIZE.0, MAX_SIZE.0, MIN_SIZE.1, MAX_SIZE.1
            ));
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= MAX_FPS) {
            return Err(format!(
                "fps must be a number > 0 and <= {MAX_FPS}, got {}",
                self.fps
            ));
        }
        if !(self.speed.is_finite() && self.speed > 0.0 && self.speed <= MAX_SPEED) {
            return Err(format!(
                "speed must be a number > 0 and <= {MAX_SPEED}, got {}",
                self.speed
            ));
        }
        Ok(())
    }
}

/// What was written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimationInfo {
    /// Animation frames.
    pub frames: usize,
    /// Picture size (pixels).
    pub size: (u32, u32),
    /// Length of the animation (s), without the final hold.
    pub duration: f64,
    /// File size in bytes (0 for [`render_rgb_frames`]).
    pub bytes: u64,
}

/// Simulated times of the animation frames from `first` to `last`: `first + k · speed / fps`
/// for every such time not after `last`, plus `last` itself if the step does not land on it, so
/// the animation always ends on the final state. Empty when the arguments are not finite,
/// `speed / fps` is not > 0 or `last < first`.
pub fn frame_times(first: f64, last: f64, fps: f64, speed: f64) -> Vec<f64> {
    let step = speed / fps;
    if !(first.is_finite() && last.is_finite() && step.is_finite() && step > 0.0 && last >= first) {
        return Vec::new();
    }
    let n = ((last - first) / step + 1e-9).floor() as usize;
    let mut t: Vec<f64> = (0..=n).map(|k| first + k as f64 * step).collect();
    if last - t[n] > 1e-9 * step.max(1.0) {
        t.push(last);
    }
    t
}

// ---------------------------------------------------------------------------------------------
// Colours.

type Rgb = [u8; 3];

const WHITE: Rgb = [255, 255, 255];
const BLACK: Rgb = [0, 0, 0];
const FIELD_FILL: Rgb = [250, 250, 250];
const FIELD_EDGE: Rgb = [200, 200, 200];
const OBSTACLE_FILL: Rgb = [160, 160, 160];
const OBSTACLE_EDGE: Rgb = [90, 90, 90];
const PATH: Rgb = [60, 60, 60];
const TEXT: Rgb = [20, 20, 20];
const TARGET: Rgb = [217, 95, 2];
const TARGET_FILL_ALPHA: f32 = 0.10;
const LEADER_RING: Rgb = [230, 0, 0];
const TRAIL: Rgb = [200, 40, 40];

fn rgb(c: plotters::style::RGBColor) -> Rgb {
    [c.0, c.1, c.2]
}

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    let m = |p: u8, q: u8| (f32::from(p) + t * (f32::from(q) - f32::from(p))).round() as u8;
    [m(a[0], b[0]), m(a[1], b[1]), m(a[2], b[2])]
}

// ---------------------------------------------------------------------------------------------
// A small anti-aliased RGB rasterizer.

#[derive(Clone)]
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

fn clamp01(v: f64) -> f32 {
    v.clamp(0.0, 1.0) as f32
}

impl Canvas {
    fn new(w: usize, h: usize, c: Rgb) -> Canvas {
        let mut px = Vec::with_capacity(w * h * 3);
        for _ in 0..w * h {
            px.extend_from_slice(&c);
        }
        Canvas { w, h, px }
    }

    #[inline]
    fn blend(&mut self, x: i64, y: i64, c: Rgb, a: f32) {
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
    fn span(&self, x0: f64, x1: f64, y0: f64, y1: f64) -> (i64, i64, i64, i64) {
        (
            (x0.floor() as i64).max(0),
            (x1.ceil() as i64).min(self.w as i64 - 1),
            (y0.floor() as i64).max(0),
            (y1.ceil() as i64).min(self.h as i64 - 1),
        )
    }

    /// Axis-aligned rectangle with exact fractional coverage at its edges.
    fn fill_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb, alpha: f32) {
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
    fn disc(&mut self, cx: f64, cy: f64, r: f64, fill: Rgb, outline: Rgb, ow: f64) {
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
    fn ring(&mut self, cx: f64, cy: f64, r: f64, w: f64, c: Rgb, alpha: f32) {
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
    fn soft_disc(&mut self, cx: f64, cy: f64, r: f64, c: Rgb, alpha: f32) {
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
    fn segment(&mut self, a: (f64, f64), b: (f64, f64), w: f64, c: Rgb) {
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
    fn polyline(&mut self, pts: &[(f64, f64)], w: f64, c: Rgb, dash: Option<(f64, f64)>) {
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
    fn polygon(&mut self, pts: &[(f64, f64)], c: Rgb) {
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

// ---------------------------------------------------------------------------------------------
// Text with the embedded DejaVu Sans.

/// Cap height of DejaVu Sans in em (1493 / 2048 font units).
const CAP_HEIGHT_EM: f32 = 0.729;

struct Text {
    font: FontRef<'static>,
}

impl Text {
    fn new() -> Option<Text> {
        FontRef::try_from_slice(dejavu::sans::regular())
            .ok()
            .map(|font| Text { font })
    }

    fn width(&self, s: &str, size: f64) -> f64 {
        let font = self.font.as_scaled(PxScale::from(size as f32));
        f64::from(crate::text::advance_width(&font, s))
    }

    /// Lay out `s` with its left end at x = 0 and capital letters centred on y = 0; every
    /// covered pixel goes to `sink(x, y, coverage)` (offsets from that origin, whole pixels
    /// once `x0`, `y0` (the fractional part of the origin) are added).
    fn raster(&self, s: &str, size: f64, x0: f64, y0: f64, mut sink: impl FnMut(i64, i64, f32)) {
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
    fn draw(&self, cv: &mut Canvas, s: &str, size: f64, at: (f64, f64), anchor: f64, c: Rgb) {
        let (x, y) = at;
        let left = x - anchor * self.width(s, size);
        let (ix, iy) = (left.floor(), y.floor());
        self.raster(s, size, left - ix, y - iy, |px, py, cov| {
            cv.blend(ix as i64 + px, iy as i64 + py, c, cov)
        });
    }

    /// Draw `s` reading upwards (rotated 90° counter-clockwise), centred on `(x, y)`.
    fn draw_up(&self, cv: &mut Canvas, s: &str, size: f64, x: f64, y: f64, c: Rgb) {
        let half = (self.width(s, size) / 2.0).round() as i64;
        let (ix, iy) = (x.round() as i64, y.round() as i64);
        // Laid out horizontally around (0, 0); (dx, dy) goes to (dy, −dx).
        self.raster(s, size, 0.0, 0.0, |px, py, cov| {
            cv.blend(ix + py, iy - (px - half), c, cov)
        });
    }
}

// ---------------------------------------------------------------------------------------------
// Layout.

/// Round tick values in `[lo, hi]`, about `target` of them, and the decimals that show them.
fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, usize) {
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

struct Layout {
    w: usize,
    h: usize,
    /// Font and line scale (1 at 720×600).
    u: f64,
    /// Field rectangle in pixels: left, top, right, bottom.
    fx0: f64,
    fy0: f64,
    fx1: f64,
    fy1: f64,
    /// World coordinates of the field rectangle's lower-left corner, and pixels per metre.
    wlo: Vec2,
    s: f64,
    /// Colour bar rectangle.
    bar: (f64, f64, f64, f64),
}

impl Layout {
    fn new(sc: &Scenario, size: (u32, u32)) -> Layout {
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
    fn px(&self, p: Vec2) -> (f64, f64) {
        (
            self.fx0 + (p.x - self.wlo.x) * self.s,
            self.fy1 - (p.y - self.wlo.y) * self.s,
        )
    }
}

// ---------------------------------------------------------------------------------------------
// The frame renderer.

/// Draws animation frames of one recording.
struct Renderer<'a> {
    frames: &'a [Frame],
    lay: Layout,
    scale: Scale,
    text: Text,
    /// Robot disc radius (px).
    disc: f64,
    /// Half of one animation frame's slot of simulated time (relaxed-QP markers).
    half_slot: f64,
    speed: f64,
    /// The static picture.
    background: Canvas,
    /// The static picture plus the leader's trail up to recorded frame `trail_upto − 1`.
    base: Canvas,
    trail_upto: usize,
    trail_last: (f64, f64),
    out: Canvas,
}

fn check_input(path: &Path, sc: &Scenario, frames: &[Frame]) -> Result<(), VizError> {
    let err = |reason: String| VizError::Input {
        path: path.to_path_buf(),
        reason,
    };
    let Some(first) = frames.first() else {
        return Err(err("the recording has no frames".into()));
    };
    let n = first.robots.len();
    if n == 0 {
        return Err(err("the recording has no robots".into()));
    }
    let mut prev = f64::NEG_INFINITY;
    for f in frames {
        if f.robots.len() != n {
            return Err(err(format!(
                "the frame at t = {} s has {} robots, the first frame {n}",
                f.t,
                f.robots.len()
            )));
        }
        if f.leader >= n {
            return Err(err(format!(
                "the frame at t = {} s has leader index {} but {n} robots",
                f.t, f.leader
            )));
        }
        if !(f.t.is_finite() && f.t >= prev) {
            return Err(err(format!(
                "frame times must be finite and in order; t = {} s follows t = {prev} s",
                f.t
            )));
        }
        prev = f.t;
    }
    let (lo, hi) = sc.field;
    if !(lo.is_finite() && hi.is_finite() && lo.x < hi.x && lo.y < hi.y) {
        return Err(err(
            "the scenario's field needs min < max in both coordinates".into(),
        ));
    }
    let r = sc.params.safety_distance;
    if !(r.is_finite() && r > 0.0) {
        return Err(err(format!("r_s must be a finite number > 0, got {r}")));
    }
    Ok(())
}

impl<'a> Renderer<'a> {
    fn new(
        path: &Path,
        sc: &Scenario,
        frames: &'a [Frame],
        opts: &AnimationOptions,
    ) -> Result<Renderer<'a>, VizError> {
        opts.check().map_err(|reason| VizError::Input {
            path: path.to_path_buf(),
            reason,
        })?;
        check_input(path, sc, frames)?;
        let text = Text::new().ok_or_else(|| VizError::Draw {
            path: path.to_path_buf(),
            message: "the embedded DejaVu Sans font could not be loaded".into(),
        })?;
        let lay = Layout::new(sc, opts.size);
        let scale = Scale::covering(frames.iter().flat_map(|f| {
            let lead = f.robots[f.leader].phase;
            f.robots.iter().map(move |r| r.phase - lead)
        }));
        let disc = 0.5 * sc.params.safety_distance * lay.s;
        let mut r = Renderer {
            frames,
            scale,
            text,
            disc,
            half_slot: 0.5 * opts.speed / opts.fps,
            speed: opts.speed,
            background: Canvas::new(lay.w, lay.h, WHITE),
            base: Canvas::new(1, 1, WHITE),
            trail_upto: 0,
            trail_last: (0.0, 0.0),
            out: Canvas::new(lay.w, lay.h, WHITE),
            lay,
        };
        r.draw_background(sc, &opts.title);
        r.base = r.background.clone();
        Ok(r)
    }

    fn draw_background(&mut self, sc: &Scenario, title: &str) {
        let lay = &self.lay;
        let u = lay.u;
        let cv = &mut self.background;
        let (lo, hi) = sc.field;
        let (ax, ay) = lay.px(Vec2::new(lo.x, hi.y));
        let (bx, by) = lay.px(Vec2::new(hi.x, lo.y));
        cv.fill_rect(ax, ay, bx, by, FIELD_FILL, 1.0);
        for (p, q) in [
            ((ax, ay), (bx, ay)),
            ((bx, ay), (bx, by)),
            ((bx, by), (ax, by)),
            ((ax, by), (ax, ay)),
        ] {
            cv.segment(p, q, 1.0, FIELD_EDGE);
        }

        // Target area and the planned path.
        let (tx, ty) = lay.px(sc.target);
        let tr = sc.target_radius * lay.s;
        cv.soft_disc(tx, ty, tr, TARGET, TARGET_FILL_ALPHA);
        cv.ring(tx, ty, tr, 2.0 * u, TARGET, 1.0);
        let path: Vec<(f64, f64)> = sc.waypoints.iter().map(|&p| lay.px(p)).collect();
        cv.polyline(&path, 1.6 * u, PATH, Some((7.0 * u, 5.0 * u)));

        // Obstacles, filled.
        for o in &sc.obstacles {
            match o {
                Obstacle::Rect { min, max } => {
                    let pts = [
                        Vec2::new(min.x, min.y),
                        Vec2::new(max.x, min.y),
                        Vec2::new(max.x, max.y),
                        Vec2::new(min.x, max.y),
                    ]
                    .map(|p| lay.px(p));
                    cv.polygon(&pts, OBSTACLE_FILL);
                    let mut ring = pts.to_vec();
                    ring.push(pts[0]);
                    cv.polyline(&ring, 1.0, OBSTACLE_EDGE, None);
                }
                Obstacle::Polygon { vertices } => {
                    let pts: Vec<(f64, f64)> = vertices.iter().map(|&p| lay.px(p)).collect();
                    cv.polygon(&pts, OBSTACLE_FILL);
                    let mut ring = pts.clone();
                    ring.push(pts[0]);
                    cv.polyline(&ring, 1.0, OBSTACLE_EDGE, None);
                }
                Obstacle::Circle { center, radius } => {
                    let (cx, cy) = lay.px(*center);
                    cv.disc(cx, cy, radius * lay.s, OBSTACLE_FILL, OBSTACLE_EDGE, 1.0);
                }
                Obstacle::Segment { a, b } => {
                    cv.segment(lay.px(*a), lay.px(*b), (3.0 * u).max(2.0), OBSTACLE_EDGE);
                }
            }
        }

        // Metre ticks below and left of the field.
        let tick = 10.0 * u;
        let (xt, xd) = nice_ticks(lo.x, hi.x, 8);
        for v in xt {
            let (x, _) = lay.px(Vec2::new(v, lo.y));
            cv.segment((x, lay.fy1), (x, lay.fy1 + 4.0 * u), 1.0, TEXT);
            let label = format_tick(v, xd);
            self.text
                .draw(cv, &label, tick, (x, lay.fy1 + 12.0 * u), 0.5, TEXT);
        }
        let (yt, yd) = nice_ticks(lo.y, hi.y, 8);
        for v in yt {
            let (_, y) = lay.px(Vec2::new(lo.x, v));
            cv.segment((lay.fx0 - 4.0 * u, y), (lay.fx0, y), 1.0, TEXT);
            let label = format_tick(v, yd);
            self.text
                .draw(cv, &label, tick, (lay.fx0 - 6.0 * u, y), 1.0, TEXT);
        }
        let cx = 0.5 * (lay.fx0 + lay.fx1);
        self.text
            .draw(cv, "x (m)", 11.0 * u, (cx, lay.fy1 + 26.0 * u), 0.5, TEXT);
        self.text.draw_up(
            cv,
            "y (m)",
            11.0 * u,
            lay.fx0 - 36.0 * u,
            0.5 * (lay.fy0 + lay.fy1),
            TEXT,
        );

        // The colour bar with its scale.
        let (bx0, by0, bx1, by1) = lay.bar;
        let (lo_v, hi_v) = (self.scale.lo, self.scale.hi);
        let rows = (by1 - by0).ceil() as i64;
        for k in 0..rows {
            let y = by0 + k as f64;
            let f = 1.0 - (k as f64 + 0.5) / (by1 - by0);
            let c = rgb(viridis(f));
            cv.fill_rect(bx0, y, bx1, (y + 1.0).min(by1), c, 1.0);
        }
        // The outline on the pixels just outside the bar.
        let (ox0, oy0, ox1, oy1) = (bx0 - 0.5, by0 - 0.5, bx1 + 0.5, by1 + 0.5);
        for (p, q) in [
            ((ox0, oy0), (ox1, oy0)),
            ((ox1, oy0), (ox1, oy1)),
            ((ox1, oy1), (ox0, oy1)),
            ((ox0, oy1), (ox0, oy0)),
        ] {
            cv.segment(p, q, 1.0, BLACK);
        }
        let (ticks, dec) = nice_ticks(lo_v, hi_v, 6);
        let mut label_w: f64 = 0.0;
        for v in ticks {
            let y = by1 - (v - lo_v) / (hi_v - lo_v) * (by1 - by0);
            cv.segment((bx1, y), (bx1 + 4.0 * u, y), 1.0, BLACK);
            let label = format_tick(v, dec);
            label_w = label_w.max(self.text.width(&label, tick));
            self.text
                .draw(cv, &label, tick, (bx1 + 6.0 * u, y), 0.0, TEXT);
        }
        self.text.draw_up(
            cv,
            crate::snapshot::PHASE_LABEL,
            11.0 * u,
            bx1 + 6.0 * u + label_w + 12.0 * u,
            0.5 * (by0 + by1),
            TEXT,
        );

        // Title, in the room the time label leaves (smaller, or left out, if need be).
        let last_t = self.frames.last().map_or(0.0, |f| f.t);
        let time_w = self.text.width(&time_label(last_t, self.speed), 14.0 * u);
        let room = lay.w as f64 - time_w - 30.0 * u;
        let mut size = 14.0 * u;
        while size > 7.0 && self.text.width(title, size) > room {
            size -= 0.5;
        }
        if !title.is_empty() && self.text.width(title, size) <= room {
            self.text
                .draw(cv, title, size, (10.0 * u, 18.0 * u), 0.0, TEXT);
        }

        // Legend along the bottom.
        let y = lay.h as f64 - 14.0 * u;
        let labels = [
            "leader".to_string(),
            "planned path".into(),
            "leader's trail".into(),
            format!("target (radius {} m)", sc.target_radius),
            "obstacle".into(),
            "QP relaxed".into(),
        ];
        let sample = 22.0 * u;
        let (gap, spacing) = (5.0 * u, 16.0 * u);
        let mut size = 11.0 * u;
        let total = |size: f64| {
            labels
                .iter()
                .map(|l| sample + gap + self.text.width(l, size))
                .sum::<f64>()
                + spacing * (labels.len() - 1) as f64
        };
        while total(size) > lay.w as f64 - 8.0 && size > 7.0 {
            size -= 0.5;
        }
        if total(size) > lay.w as f64 {
            return; // No room for a legend.
        }
        let mut x = 0.5 * (lay.w as f64 - total(size));
        let r = 6.0 * u;
        let mid = viridis(0.5);
        for (k, l) in labels.iter().enumerate() {
            let c = (x + sample / 2.0, y);
            match k {
                0 => {
                    cv.disc(c.0, c.1, r, rgb(mid), BLACK, 1.0);
                    cv.ring(c.0, c.1, r * 1.35, 2.0 * u, LEADER_RING, 1.0);
                }
                1 => cv.polyline(
                    &[(x, y), (x + sample, y)],
                    1.6 * u,
                    PATH,
                    Some((5.0 * u, 3.0 * u)),
                ),
                2 => cv.segment((x, y), (x + sample, y), 1.8 * u, TRAIL),
                3 => cv.ring(c.0, c.1, r * 1.2, 2.0 * u, TARGET, 1.0),
                4 => cv.fill_rect(
                    x + 3.0 * u,
                    y - 6.0 * u,
                    x + sample - 3.0 * u,
                    y + 6.0 * u,
                    OBSTACLE_FILL,
                    1.0,
                ),
                _ => {
                    cv.disc(c.0, c.1, r, rgb(mid), BLACK, 1.0);
                    cv.disc(c.0, c.1, 2.5 * u, WHITE, BLACK, 1.0);
                }
            }
            self.text
                .draw(cv, l, size, (x + sample + gap, y), 0.0, TEXT);
            x += sample + gap + self.text.width(l, size) + spacing;
        }
    }

    /// Index `k` of the last recorded frame at or before `t` (0 before the first), and the weight
    /// of frame `k + 1` for the interpolation.
    fn locate(&self, t: f64) -> (usize, f64) {
        let n = self.frames.len();
        let after = self.frames.partition_point(|f| f.t <= t);
        if after == 0 {
            return (0, 0.0);
        }
        let k = after - 1;
        if k + 1 >= n {
            return (n - 1, 0.0);
        }
        let (a, b) = (self.frames[k].t, self.frames[k + 1].t);
        let w = if b > a {
            ((t - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (k, w)
    }

    fn extend_trail(&mut self, upto: usize) {
        if upto + 1 < self.trail_upto {
            self.base = self.background.clone();
            self.trail_upto = 0;
        }
        let w = 1.8 * self.lay.u;
        for j in self.trail_upto..=upto {
            let f = &self.frames[j];
            let p = self.lay.px(f.robots[f.leader].position);
            if j == 0 {
                self.trail_last = p;
            } else if (p.0 - self.trail_last.0).hypot(p.1 - self.trail_last.1) >= 2.0 {
                self.base.segment(self.trail_last, p, w, TRAIL);
                self.trail_last = p;
            }
        }
        self.trail_upto = self.trail_upto.max(upto + 1);
    }

    /// Draw the animation frame at simulated time `t`; `slot`: mark QP relaxations of recorded
    /// frames within `t ± half_slot` (otherwise only those of the nearest recorded frame).
    fn render(&mut self, t: f64, slot: bool) -> &Canvas {
        let (k, w) = self.locate(t);
        self.extend_trail(k);
        self.out.px.copy_from_slice(&self.base.px);
        let frames = self.frames;
        let f0 = &frames[k];
        let f1 = &frames[(k + 1).min(frames.len() - 1)];
        let lerp = |a: f64, b: f64| a + w * (b - a);
        let pos = |i: usize| {
            let (a, b) = (f0.robots[i].position, f1.robots[i].position);
            Vec2::new(lerp(a.x, b.x), lerp(a.y, b.y))
        };
        let lead = f0.leader;
        let lead_phase = lerp(f0.robots[lead].phase, f1.robots[lead].phase);

        // The trail's last piece, to the leader's current position.
        let lp = self.lay.px(pos(lead));
        self.out
            .segment(self.trail_last, lp, 1.8 * self.lay.u, TRAIL);

        // Which robots had a relaxed QP in this frame's slot.
        let n = f0.robots.len();
        let mut relaxed = vec![false; n];
        let (lo, hi) = if slot {
            (
                frames.partition_point(|f| f.t <= t - self.half_slot),
                frames.partition_point(|f| f.t <= t + self.half_slot),
            )
        } else {
            let near = if w > 0.5 { k + 1 } else { k }.min(frames.len() - 1);
            (near, near + 1)
        };
        for f in &frames[lo..hi.max(lo)] {
            for (i, r) in f.robots.iter().enumerate() {
                relaxed[i] |= r.qp == QpTag::Relaxed;
            }
        }

        let u = self.lay.u;
        let ow = (1.0 * u).max(1.0);
        for i in 0..n {
            let (x, y) = self.lay.px(pos(i));
            let phase = lerp(f0.robots[i].phase, f1.robots[i].phase) - lead_phase;
            let c = rgb(self.scale.color(phase));
            self.out.disc(x, y, self.disc, c, BLACK, ow);
        }
        self.out.ring(
            lp.0,
            lp.1,
            (self.disc * 1.35).max(self.disc + 3.0),
            2.5 * u,
            LEADER_RING,
            1.0,
        );
        let dot = (0.25 * self.disc).min(4.0 * u).max(2.0);
        for (i, &r) in relaxed.iter().enumerate() {
            if r {
                let (x, y) = self.lay.px(pos(i));
                self.out.disc(x, y, dot, WHITE, BLACK, 1.0);
            }
        }

        // A still has no speed-up to show.
        let label = if slot {
            time_label(t, self.speed)
        } else {
            format!("t = {t:.1} s")
        };
        self.text.draw(
            &mut self.out,
            &label,
            14.0 * u,
            (self.lay.w as f64 - 10.0 * u, 18.0 * u),
            1.0,
            TEXT,
        );
        &self.out
    }
}

fn time_label(t: f64, speed: f64) -> String {
    format!("t = {t:.1} s   ({}× real time)", fmt_speed(speed))
}

fn fmt_speed(s: f64) -> String {
    if (s - s.round()).abs() < 1e-9 {
        format!("{}", s.round())
    } else {
        format!("{s}")
    }
}

// ---------------------------------------------------------------------------------------------
// The GIF palette.

/// The fixed GIF palette: index 0 is the transparent colour of the difference frames (never a
/// drawing colour), then the exact colours of the drawing, greys, a 128-step viridis ramp, viridis
/// darkened (disc outlines), and the red and orange blends of the rings.
fn palette() -> Vec<Rgb> {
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
struct Quantizer {
    colors: Vec<Rgb>,
    lut: Vec<u8>,
}

impl Quantizer {
    fn new() -> Quantizer {
        Quantizer {
            colors: palette(),
            lut: vec![0; 1 << 18],
        }
    }

    fn flat_palette(&self) -> Vec<u8> {
        self.colors.iter().flatten().copied().collect()
    }

    fn nearest(&self, c: Rgb) -> u8 {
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
    fn index(&mut self, c: Rgb) -> u8 {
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

    fn quantize(&mut self, rgb: &[u8], out: &mut Vec<u8>) {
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

// ---------------------------------------------------------------------------------------------
// Files.

/// A temporary sibling of the output, removed unless committed.
struct TempFile {
    tmp: PathBuf,
    dest: PathBuf,
    done: bool,
}

impl TempFile {
    fn new(dest: &Path) -> Result<TempFile, VizError> {
        if dest.file_name().is_none() {
            return Err(VizError::Input {
                path: dest.to_path_buf(),
                reason: "the output path has no file name".into(),
            });
        }
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(VizError::Io {
                path: dest.to_path_buf(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!("directory {} does not exist", dir.display()),
                ),
            });
        }
        let ext = dest
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_else(|| "tmp".into());
        Ok(TempFile {
            tmp: temp_sibling(dest, &ext),
            dest: dest.to_path_buf(),
            done: false,
        })
    }

    fn io(&self, source: std::io::Error) -> VizError {
        VizError::Io {
            path: self.dest.clone(),
            source,
        }
    }

    fn create(&self) -> Result<BufWriter<File>, VizError> {
        File::create(&self.tmp)
            .map(|f| BufWriter::with_capacity(1 << 16, f))
            .map_err(|e| self.io(e))
    }

    fn commit(mut self, w: BufWriter<File>) -> Result<u64, VizError> {
        let f = w.into_inner().map_err(|e| self.io(e.into_error()))?;
        f.sync_all().ok();
        let bytes = f.metadata().map(|m| m.len()).unwrap_or(0);
        drop(f);
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| self.io(e))?;
        self.done = true;
        Ok(bytes)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

fn gif_error(path: &Path, e: gif::EncodingError) -> VizError {
    match e {
        gif::EncodingError::Io(source) => VizError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => VizError::Draw {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    }
}

fn times_for(path: &Path, frames: &[Frame], opts: &AnimationOptions) -> Result<Vec<f64>, VizError> {
    let (first, last) = match (frames.first(), frames.last()) {
        (Some(a), Some(b)) => (a.t, b.t),
        _ => (0.0, 0.0),
    };
    let span = last - first;
    let n = (span * opts.fps / opts.speed).floor() + 2.0;
    if n > MAX_FRAMES as f64 {
        return Err(VizError::Input {
            path: path.to_path_buf(),
            reason: format!(
                "{span} s of recording at speed {} and {} fps would make about {n:.0} frames, more than {MAX_FRAMES}: raise the speed or lower the frame rate",
                opts.speed, opts.fps
            ),
        });
    }
    Ok(frame_times(first, last, opts.fps, opts.speed))
}

/// Write the recording `frames` of `scenario` as an animated GIF at `path` (looping forever,
/// holding the last frame [`GIF_END_HOLD_CS`] centiseconds). Frame delays are whole centiseconds,
/// alternating so the average matches `opts.fps` (at most [`MAX_GIF_FPS`]).
pub fn write_gif(
    path: &Path,
    scenario: &Scenario,
    frames: &[Frame],
    opts: &AnimationOptions,
) -> Result<AnimationInfo, VizError> {
    if opts.fps > MAX_GIF_FPS {
        return Err(VizError::Input {
            path: path.to_path_buf(),
            reason: format!(
                "a GIF plays at most {MAX_GIF_FPS} frames per second (its delays are whole centiseconds), got fps {}",
                opts.fps
            ),
        });
    }
    let mut r = Renderer::new(path, scenario, frames, opts)?;
    let times = times_for(path, frames, opts)?;
    let tmp = TempFile::new(path)?;
    let (w, h) = opts.size;
    let mut q = Quantizer::new();
    let mut enc = gif::Encoder::new(tmp.create()?, w as u16, h as u16, &q.flat_palette())
        .map_err(|e| gif_error(path, e))?;
    enc.set_repeat(gif::Repeat::Infinite)
        .map_err(|e| gif_error(path, e))?;
    let (wu, hu) = (w as usize, h as usize);
    let mut prev: Vec<u8> = Vec::new();
    let mut cur: Vec<u8> = Vec::with_capacity(wu * hu);
    let mut sub: Vec<u8> = Vec::new();
    let cs = |k: usize| (k as f64 * 100.0 / opts.fps).round() as u64;
    for (k, &t) in times.iter().enumerate() {
        let canvas = r.render(t, true);
        q.quantize(&canvas.px, &mut cur);
        let mut delay = (cs(k + 1) - cs(k)).clamp(2, 65535) as u16;
        if k + 1 == times.len() {
            delay = delay.saturating_add(GIF_END_HOLD_CS);
        }
        let mut frame = gif::Frame {
            delay,
            dispose: gif::DisposalMethod::Keep,
            ..gif::Frame::default()
        };
        if k == 0 {
            frame.width = w as u16;
            frame.height = h as u16;
            frame.buffer = Cow::Borrowed(&cur);
        } else {
            // The rectangle that changed; unchanged pixels inside it transparent.
            let (mut x0, mut x1, mut y0, mut y1) = (usize::MAX, 0, usize::MAX, 0);
            for y in 0..hu {
                let (a, b) = (&prev[y * wu..(y + 1) * wu], &cur[y * wu..(y + 1) * wu]);
                if a == b {
                    continue;
                }
                let first = a.iter().zip(b).position(|(p, q)| p != q).unwrap_or(0);
                let last = wu
                    - 1
                    - a.iter()
                        .rev()
                        .zip(b.iter().rev())
                        .position(|(p, q)| p != q)
                        .unwrap_or(0);
                x0 = x0.min(first);
                x1 = x1.max(last);
                y0 = y0.min(y);
                y1 = y;
            }
            sub.clear();
            if x0 == usize::MAX {
                sub.push(0);
                frame.width = 1;
                frame.height = 1;
            } else {
                for y in y0..=y1 {
                    let row = y * wu;
                    sub.extend((x0..=x1).map(|x| {
                        if cur[row + x] == prev[row + x] {
                            0
                        } else {
                            cur[row + x]
                        }
                    }));
                }
                frame.left = x0 as u16;
                frame.top = y0 as u16;
                frame.width = (x1 - x0 + 1) as u16;
                frame.height = (y1 - y0 + 1) as u16;
            }
            frame.transparent = Some(0);
            frame.buffer = Cow::Borrowed(&sub);
        }
        enc.write_frame(&frame).map_err(|e| gif_error(path, e))?;
        std::mem::swap(&mut prev, &mut cur);
    }
    let writer = enc.into_inner().map_err(|e| gif_error(path, e))?;
    let bytes = tmp.commit(writer)?;
    Ok(AnimationInfo {
        frames: times.len(),
        size: opts.size,
        duration: times.len() as f64 / opts.fps,
        bytes,
    })
}

/// Write the animation frame at simulated time `t` (clamped to the recording) as a PNG still
/// at `path`. Relaxed-QP markers are those of the recorded frame nearest to `t`.
pub fn write_png_frame(
    path: &Path,
    scenario: &Scenario,
    frames: &[Frame],
    t: f64,
    opts: &AnimationOptions,
) -> Result<AnimationInfo, VizError> {
    if !t.is_finite() {
        return Err(VizError::Input {
            path: path.to_path_buf(),
            reason: format!("the time of the frame must be a finite number, got {t}"),
        });
    }
    let mut r = Renderer::new(path, scenario, frames, opts)?;
    let (first, last) = (frames[0].t, frames[frames.len() - 1].t);
    let canvas = r.render(t.clamp(first, last), false);
    let tmp = TempFile::new(path)?;
    let mut file = tmp.create()?;
    let png_error = |e: png::EncodingError| match e {
        png::EncodingError::IoError(source) => VizError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => VizError::Draw {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    };
    {
        let mut enc = png::Encoder::new(&mut file, opts.size.0, opts.size.1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(png_error)?;
        w.write_image_data(&canvas.px).map_err(png_error)?;
        w.finish().map_err(png_error)?;
    }
    file.flush().map_err(|e| tmp.io(e))?;
    let bytes = tmp.commit(file)?;
    Ok(AnimationInfo {
        frames: 1,
        size: opts.size,
        duration: 0.0,
        bytes,
    })
}

/// Render every animation frame as raw RGB bytes (`width × height × 3`, rows top to bottom) and
/// hand each to `sink`, in order — for an external video encoder. `video` is the file the frames
/// are for (named in errors). Returns what was rendered (`bytes` 0).
pub fn render_rgb_frames(
    video: &Path,
    scenario: &Scenario,
    frames: &[Frame],
    opts: &AnimationOptions,
    mut sink: impl FnMut(&[u8]) -> std::io::Result<()>,
) -> Result<AnimationInfo, VizError> {
    let mut r = Renderer::new(video, scenario, frames, opts)?;
    let times = times_for(video, frames, opts)?;
    for &t in &times {
        let canvas = r.render(t, true);
        sink(&canvas.px).map_err(|source| VizError::Io {
            path: video.to_path_buf(),
            source,
        })?;
    }
    Ok(AnimationInfo {
        frames: times.len(),
        size: opts.size,
        duration: times.len() as f64 / opts.fps,
        bytes: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use phaseswarm_core::RobotSample;

    fn recording(relaxed_at: Option<usize>) -> (Scenario, Vec<Frame>) {
        let sc = phaseswarm_core::scenario::narrow_passage();
        let frames = (0..=50)
            .map(|k| {
                let t = k as f64 * 0.2;
                Frame {
                    step: k * 10,
                    t,
                    leader: sc.leader,
                    robots: sc
                        .robots
                        .iter()
                        .enumerate()
                        .map(|(i, &p)| RobotSample {
                            position: Vec2::new(p.x + 0.1 * t, p.y),
                            velocity: Vec2::new(0.1, 0.0),
                            phase: 0.4 * t + 0.01 * i as f64 * t,
                            input: Vec2::new(0.0, 0.0),
                            qp: if Some(k) == relaxed_at && i == 3 {
                                QpTag::Relaxed
                            } else {
                                QpTag::Solved
                            },
                        })
                        .collect(),
                }
            })
            .collect();
        (sc, frames)
    }

    #[test]
    fn frame_times_cover_the_recording() {
        assert_eq!(frame_times(0.0, 2.0, 1.0, 1.0), vec![0.0, 1.0, 2.0]);
        assert_eq!(frame_times(0.0, 2.5, 1.0, 1.0), vec![0.0, 1.0, 2.0, 2.5]);
        assert_eq!(frame_times(0.0, 0.0, 15.0, 10.0), vec![0.0]);
        let t = frame_times(0.0, 200.0, 15.0, 10.0);
        assert_eq!(t.len(), 301);
        assert!((t[300] - 200.0).abs() < 1e-9);
        assert!(frame_times(1.0, 0.0, 1.0, 1.0).is_empty());
        assert!(frame_times(0.0, 1.0, 0.0, 1.0).is_empty());
    }

    #[test]
    fn ticks_are_round() {
        let (t, d) = nice_ticks(0.0, 16.0, 8);
        assert_eq!(t, vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0]);
        assert_eq!(d, 0);
        let (t, d) = nice_ticks(-0.48, 0.1, 6);
        assert_eq!(d, 1);
        assert_eq!(t.len(), 6);
        assert!((t[0] + 0.4).abs() < 1e-12);
    }

    #[test]
    fn palette_is_full_and_never_picks_transparent() {
        let mut q = Quantizer::new();
        assert_eq!(q.colors.len(), 256);
        for c in [WHITE, BLACK, [255, 0, 255], [1, 2, 3], TARGET] {
            assert_ne!(q.index(c), 0);
        }
        let w = q.index(WHITE);
        assert_eq!(q.colors[usize::from(w)], WHITE);
        let r = q.index(LEADER_RING);
        assert_eq!(q.colors[usize::from(r)], LEADER_RING);
        // Every viridis colour maps to a close palette colour.
        for k in 0..=100 {
            let c = rgb(viridis(k as f64 / 100.0));
            let i = q.index(c);
            let p = q.colors[usize::from(i)];
            let err: i32 = (0..3)
                .map(|i| (i32::from(c[i]) - i32::from(p[i])).abs())
                .max()
                .unwrap();
            assert!(err <= 6, "viridis({k}%) = {c:?} maps to {p:?}");
        }
    }

    #[test]
    fn options_are_checked() {
        let ok = AnimationOptions::default();
        assert!(ok.check().is_ok());
        for bad in [
            AnimationOptions {
                fps: 0.0,
                ..ok.clone()
            },
            AnimationOptions {
                fps: f64::NAN,
                ..ok.clone()
            },
            AnimationOptions {
                speed: -1.0,
                ..ok.clone()
            },
            AnimationOptions {
                size: (10, 10),
                ..ok.clone()
            },
        ] {
            assert!(bad.check().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn gif_decodes_with_the_expected_frames_and_no_leftovers() {
        let dir = tempfile::tempdir().unwrap();
        let (sc, frames) = recording(Some(20));
        let path = dir.path().join("a.gif");
        let opts = AnimationOptions {
            size: (320, 240),
            fps: 10.0,
            speed: 2.0,
            title: "test".into(),
        };
        let info = write_gif(&path, &sc, &frames, &opts).unwrap();
        assert_eq!(info.frames, 51);
        let mut opt = gif::DecodeOptions::new();
        opt.set_color_output(gif::ColorOutput::Indexed);
        let mut dec = opt.read_info(File::open(&path).unwrap()).unwrap();
        assert_eq!((dec.width(), dec.height()), (320, 240));
        let mut n = 0;
        while dec.read_next_frame().unwrap().is_some() {
            n += 1;
        }
        assert_eq!(n, 51);
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "only the GIF is left");
        // Bad input: a message, and nothing written.
        let bad = AnimationOptions { fps: 55.0, ..opts };
        assert!(write_gif(&dir.path().join("b.gif"), &sc, &frames, &bad).is_err());
        assert!(
            write_gif(
                &dir.path().join("c.gif"),
                &sc,
                &[],
                &AnimationOptions::default()
            )
            .is_err()
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn png_still_shows_the_leader_ring_and_the_relaxed_marker() {
        let dir = tempfile::tempdir().unwrap();
        let (sc, frames) = recording(Some(10));
        let path = dir.path().join("f.png");
        let opts = AnimationOptions::default();
        write_png_frame(&path, &sc, &frames, 2.0, &opts).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), DEFAULT_SIZE);
        let lay = Layout::new(&sc, DEFAULT_SIZE);
        let has_near = |p: Vec2, c: Rgb, reach: f64| {
            let (cx, cy) = lay.px(p);
            let r = reach as i64;
            (-r..=r).any(|dy| {
                (-r..=r).any(|dx| {
                    let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                    img.get_pixel(x as u32, y as u32).0 == c
                })
            })
        };
        let f = &frames[10];
        let disc = 0.5 * sc.params.safety_distance * lay.s;
        assert!(has_near(
            f.robots[f.leader].position,
            LEADER_RING,
            disc * 1.6
        ));
        assert!(has_near(f.robots[3].position, WHITE, 2.0));
        assert!(!has_near(f.robots[4].position, WHITE, 2.0));
    }

    #[test]
    fn rgb_frames_have_the_picture_size() {
        let (sc, frames) = recording(None);
        let opts = AnimationOptions {
            size: (240, 180),
            fps: 5.0,
            speed: 5.0,
            title: String::new(),
        };
        let mut n = 0;
        let info = render_rgb_frames(Path::new("x.mp4"), &sc, &frames, &opts, |b| {
            assert_eq!(b.len(), 240 * 180 * 3);
            n += 1;
            Ok(())
        })
        .unwrap();
        assert_eq!((info.frames, n), (11, 11));
    }
}
