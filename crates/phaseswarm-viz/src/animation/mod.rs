//! Animated replays of recorded runs: the swarm moving through the field.
//!
//! Every animation frame shows the field at equal aspect ratio (one metre is the same number of
//! pixels in x and y) with metre ticks; the walls and obstacles filled grey; the target circle;
//! the leader's planned path (dashed) and the path it has travelled so far (solid red); every
//! robot as a disc of radius `r_s/2` coloured by its phase relative to the leader's phase, on a
//! viridis scale fixed for the whole animation (the smallest to the largest relative phase over
//! all recorded frames, or [`AnimationOptions::phase_range`]) and drawn as a colour bar with its ticks; the leader ringed in red; a white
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
    /// The colour scale of the phase relative to the leader, `(lo, hi)` in rad, so that several
    /// animations and figures can share one; `None`: the smallest to the largest relative phase
    /// over all recorded frames. Phases outside it take the end colours.
    pub phase_range: Option<(f64, f64)>,
}

impl Default for AnimationOptions {
    fn default() -> Self {
        AnimationOptions {
            size: DEFAULT_SIZE,
            fps: DEFAULT_FPS,
            speed: DEFAULT_SPEED,
            title: String::new(),
            phase_range: None,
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
        if let Some((lo, hi)) = self.phase_range
            && !(lo.is_finite() && hi.is_finite() && lo < hi)
        {
            return Err(format!(
                "phase range needs finite lo < hi (rad), got {lo},{hi}"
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

mod canvas;
mod glyphs;
mod layout;
mod palette;
mod renderer;
#[cfg(test)]
mod tests;
mod writers;

use canvas::*;
use glyphs::*;
use layout::*;
use palette::*;
use renderer::*;
pub use writers::{render_rgb_frame, render_rgb_frames, write_gif, write_png_frame};
