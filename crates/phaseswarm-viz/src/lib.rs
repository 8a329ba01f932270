//! # phaseswarm-viz
//!
//! The figures of the paper *Control Input Design for a Robot Swarm Maintaining Safety Distances
//! in Crowded Environment* (Symmetry 13(3):478, 2021, doi:10.3390/sym13030478; figure numbers
//! are the paper's) and figures over many runs, drawn from recorded data only ([`SeriesRow`]s and [`Frame`]s, plus the
//! [`Scenario`] for the static scene). Every figure is written twice, as `STEM.png` and
//! `STEM.svg`, with [plotters](https://docs.rs/plotters); all text uses the embedded DejaVu Sans
//! ([`FONT_FAMILY`]), so nothing depends on the fonts of the machine, and the SVG files carry
//! real `<text>`.
//!
//! | function | paper | content |
//! | --- | --- | --- |
//! | [`min_distance_figure`] | Fig. 6 | minimum pair distance vs time per run, `r_s` and `r_c` lines |
//! | [`snapshot_figure`] | Figs. 7, 8 | 2×3 snapshots of the swarm, robots coloured by phase |
//! | [`center_distance_figure`] | Fig. 9 | swarm centre to target distance vs time, target radius (with [`center_distance_figure_marked`]: the stall or success time) |
//! | [`center_distance_seeds_figure`] | Fig. 9 over seeds | median, middle 50 % band and every run faint, per method |
//! | [`distribution_figure`] | — | one value per run (e.g. min pair distance) per group, with a reference line |
//! | [`convergence::convergence_figure`] | — | a parameter search's objective and best so far vs evaluations |
//! | [`mcap::write_mcap`] | — | a run as an MCAP file for Foxglove (JSON, Foxglove schemas) or ROS 2 (CDR markers and poses) |
//! | [`animate::render_animation`] | — | a run directory as a GIF, an MP4 (through `ffmpeg`) or one PNG still |
//! | [`export::export_mcap`] | — | a run directory as an MCAP file |
//! | [`viewer::write_viewer`] | — | a run directory as one self-contained interactive HTML page |
//!
//! Files are rendered to a hidden temporary name in the destination directory and renamed into
//! place once both are complete, so a failure never leaves a half-written figure; errors are
//! [`VizError`]s naming the figure's path.

pub mod animate;
pub mod animation;
mod colormap;
pub mod convergence;
pub mod export;
mod font;
mod lines;
pub mod mcap;
mod output;
mod seeds;
mod snapshot;
pub mod sweep_plots;
mod text;
pub mod viewer;

pub use font::FONT_FAMILY;
use lines::{LineFigure, REF_GREEN, REF_RED, RefLine};
use phaseswarm_core::{Frame, Scenario, SeriesRow};
use snapshot::SnapshotFigure;
use std::path::{Path, PathBuf};

/// Label of the time axis of the line figures.
pub const TIME_LABEL: &str = "time t (s)";
/// Label of the value axis of [`min_distance_figure`].
pub const MIN_DISTANCE_LABEL: &str = "minimum distance between robots (m)";
/// Label of the value axis of [`center_distance_figure`].
pub const CENTER_DISTANCE_LABEL: &str = "distance from swarm centre to target (m)";
/// Label of the colour bar of [`snapshot_figure`].
pub const PHASE_LABEL: &str = snapshot::PHASE_LABEL;
/// Most frames one [`snapshot_figure`] shows (a 2×3 grid).
pub const MAX_SNAPSHOTS: usize = snapshot::GRID.0 * snapshot::GRID.1;

/// Why a figure could not be written. Every variant names the file concerned.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VizError {
    /// The data given cannot make this figure (e.g. no panels, too many frames).
    #[error("cannot draw {}: {reason}", path.display())]
    Input {
        /// The figure file.
        path: PathBuf,
        /// What is wrong with the data.
        reason: String,
    },
    /// Drawing or encoding failed.
    #[error("cannot draw {}: {message}", path.display())]
    Draw {
        /// The figure file.
        path: PathBuf,
        /// The renderer's message.
        message: String,
    },
    /// The file could not be written (or its directory does not exist).
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The figure file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl VizError {
    /// The figure file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            VizError::Input { path, .. }
            | VizError::Draw { path, .. }
            | VizError::Io { path, .. } => path,
        }
    }
}

fn input_error(stem: &Path, reason: impl Into<String>) -> VizError {
    VizError::Input {
        path: output::with_ext(stem, "png"),
        reason: reason.into(),
    }
}

fn check_reference(stem: &Path, name: &str, v: f64) -> Result<(), VizError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(input_error(
            stem,
            format!("{name} must be a finite number >= 0, got {v}"),
        ))
    }
}

fn check_panels(stem: &Path, panels: &[(&str, &[SeriesRow])]) -> Result<(), VizError> {
    if panels.is_empty() {
        Err(input_error(
            stem,
            "no panels given (one run per panel is needed)",
        ))
    } else {
        Ok(())
    }
}

/// The paper's Fig. 6: one panel per run, side by side (e.g. `("(a) forces", rows)`,
/// `("(b) cbf", rows)`), each showing the minimum centre-to-centre distance between robots
/// against time (blue), the safety distance `r_s` (red line) and the standard distance `r_c`
/// (green line). Axes are shared between panels; a legend runs below them. Non-finite distances
/// (one robot) leave gaps.
///
/// Writes `stem.png` (1200×500) and `stem.svg` and returns both paths, PNG first.
pub fn min_distance_figure(
    stem: &Path,
    panels: &[(&str, &[SeriesRow])],
    r_s: f64,
    r_c: f64,
) -> Result<Vec<PathBuf>, VizError> {
    check_panels(stem, panels)?;
    check_reference(stem, "r_s", r_s)?;
    check_reference(stem, "r_c", r_c)?;
    let fig = LineFigure {
        panels,
        value: |r| r.min_pair_distance,
        x_desc: TIME_LABEL,
        y_desc: MIN_DISTANCE_LABEL,
        curve_label: "minimum distance between robots",
        refs: vec![
            RefLine {
                value: r_s,
                color: REF_RED,
                label: format!("safety distance r_s = {r_s} m"),
            },
            RefLine {
                value: r_c,
                color: REF_GREEN,
                label: format!("standard distance r_c = {r_c} m"),
            },
        ],
        marks: Vec::new(),
    };
    output::write_figure(stem, &fig)
}

/// The paper's Fig. 9: one panel per run, the distance from the swarm centre (mean position)
/// to the target against time (blue), and the target radius (red line) that the centre has to
/// get inside.
///
/// Writes `stem.png` (1200×500) and `stem.svg` and returns both paths, PNG first.
pub fn center_distance_figure(
    stem: &Path,
    panels: &[(&str, &[SeriesRow])],
    target_radius: f64,
) -> Result<Vec<PathBuf>, VizError> {
    center_distance_figure_marked(stem, panels, target_radius, &[])
}

/// An event on a time-series panel: a dotted vertical line at `t` labelled `label` (e.g.
/// `stalled from 27.0 s`, `reached the target at 64.9 s`).
#[derive(Debug, Clone, PartialEq)]
pub struct PanelMark {
    /// Time (s).
    pub t: f64,
    /// Label drawn next to the line.
    pub label: String,
}

impl PanelMark {
    /// The mark of a run's outcome: the success time when it reached the target, else the
    /// start of its stall (a deadlock), else none.
    pub fn outcome(success_time: Option<f64>, stall_time: Option<f64>) -> Option<PanelMark> {
        match (success_time, stall_time) {
            (Some(t), _) => Some(PanelMark {
                t,
                label: format!("reached the target at {t:.1} s"),
            }),
            (None, Some(t)) => Some(PanelMark {
                t,
                label: format!("deadlocked: stalled from {t:.1} s"),
            }),
            (None, None) => None,
        }
    }
}

/// [`center_distance_figure`] with an optional [`PanelMark`] per panel (`marks[k]` for
/// `panels[k]`; fewer marks than panels leave the rest unmarked).
pub fn center_distance_figure_marked(
    stem: &Path,
    panels: &[(&str, &[SeriesRow])],
    target_radius: f64,
    marks: &[Option<PanelMark>],
) -> Result<Vec<PathBuf>, VizError> {
    check_panels(stem, panels)?;
    check_reference(stem, "target_radius", target_radius)?;
    let fig = LineFigure {
        panels,
        value: |r| r.center_distance,
        x_desc: TIME_LABEL,
        y_desc: CENTER_DISTANCE_LABEL,
        curve_label: "swarm centre to target",
        refs: vec![RefLine {
            value: target_radius,
            color: REF_RED,
            label: format!("target radius = {target_radius} m"),
        }],
        marks: marks.to_vec(),
    };
    output::write_figure(stem, &fig)
}

/// Fig. 9 over many runs (e.g. jittered seeds): per panel (one per method, `(title, runs)`),
/// every run's centre-to-target distance as a faint line, the band between the 25 % and 75 %
/// quantiles at each recorded time, the median as a bold line, and the target radius (dashed
/// red). Runs must share their recording times.
///
/// Writes `stem.png` (1200×500) and `stem.svg` and returns both paths, PNG first.
pub fn center_distance_seeds_figure(
    stem: &Path,
    panels: &[(&str, &[&[SeriesRow]])],
    target_radius: f64,
) -> Result<Vec<PathBuf>, VizError> {
    if panels.is_empty() || panels.iter().any(|(_, runs)| runs.is_empty()) {
        return Err(input_error(
            stem,
            "needs at least one panel, each with at least one run",
        ));
    }
    check_reference(stem, "target_radius", target_radius)?;
    let fig = seeds::SeedLinesFigure {
        panels,
        value: |r| r.center_distance,
        y_desc: CENTER_DISTANCE_LABEL,
        reference: (target_radius, format!("target radius = {target_radius} m")),
    };
    output::write_figure(stem, &fig)
}

/// One value per run, per group (e.g. the minimum pair distance of every jittered run, per
/// method), as a strip plot: a dot per run, the median as a black bar, and a dashed red
/// reference line labelled `reference.1` (e.g. `r_s = 0.8 m`).
///
/// Writes `stem.png` and `stem.svg` and returns both paths, PNG first.
pub fn distribution_figure(
    stem: &Path,
    title: &str,
    subtitle: &str,
    y_desc: &str,
    groups: &[(&str, &[f64])],
    reference: (f64, &str),
) -> Result<Vec<PathBuf>, VizError> {
    if groups.is_empty() {
        return Err(input_error(stem, "no groups given"));
    }
    if !reference.0.is_finite() {
        return Err(input_error(stem, "the reference value must be finite"));
    }
    let fig = seeds::StripFigure {
        title,
        subtitle,
        y_desc,
        groups,
        reference: (reference.0, reference.1.to_string()),
    };
    output::write_figure(stem, &fig)
}

/// The paper's Figs. 7 and 8: a 2×3 grid of snapshots, one per frame (1 to
/// [`MAX_SNAPSHOTS`] frames, filled row by row), under `title`.
///
/// Each panel, titled `t = 12.0 s`, shows the field at equal aspect ratio (one metre is the same
/// length in x and y), the obstacles filled grey (segments as thick grey lines), the leader's
/// path dashed, the target area (circle of radius `target_radius`), and every robot as a disc of
/// radius `r_s/2` coloured by its phase relative to the leader's phase in that frame, on a
/// viridis scale shared by all panels (from the smallest to the largest relative phase over
/// the frames given; [`snapshot_figure_with`] takes a given scale). The leader is white, ringed
/// in red; robots whose QP was relaxed carry a small white dot (and the legend lists "QP
/// relaxed" only when some did). A colour bar labelled [`PHASE_LABEL`] is on the right, a
/// legend (stating the disc radius) on top.
///
/// Writes `stem.png` (1500×1000) and `stem.svg` and returns both paths, PNG first.
pub fn snapshot_figure(
    stem: &Path,
    scenario: &Scenario,
    frames: &[&Frame],
    title: &str,
) -> Result<Vec<PathBuf>, VizError> {
    snapshot_figure_with(stem, scenario, frames, title, &SnapshotOptions::default())
}

/// Options of [`snapshot_figure_with`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SnapshotOptions {
    /// The colour scale of φ_i − φ_leader (rad), e.g. one [`phase_range`] over the frames of
    /// several figures so the same colour means the same phase in all of them; `None`: the
    /// range of the frames shown.
    pub phase_range: Option<(f64, f64)>,
    /// The run's success time (s): panels at or after it say `target reached at … s`.
    pub success_time: Option<f64>,
    /// The run's stall time (s): panels at or after it (and before any success) say
    /// `stalled since … s`.
    pub stall_time: Option<f64>,
}

/// The smallest and largest phase relative to the leader over `frames` (the range a
/// [`snapshot_figure`] of them uses), `(-0.5, 0.5)` around a single value.
pub fn phase_range(frames: &[&Frame]) -> (f64, f64) {
    let s = colormap::Scale::covering(snapshot::relative_phases(frames));
    (s.lo, s.hi)
}

/// [`snapshot_figure`] with [`SnapshotOptions`]: a given colour scale, and panels marked with
/// the run's stall or success.
pub fn snapshot_figure_with(
    stem: &Path,
    scenario: &Scenario,
    frames: &[&Frame],
    title: &str,
    opts: &SnapshotOptions,
) -> Result<Vec<PathBuf>, VizError> {
    if let Some((lo, hi)) = opts.phase_range
        && !(lo.is_finite() && hi.is_finite() && lo < hi)
    {
        return Err(input_error(
            stem,
            format!("phase_range needs finite lo < hi, got ({lo}, {hi})"),
        ));
    }
    if frames.is_empty() || frames.len() > MAX_SNAPSHOTS {
        return Err(input_error(
            stem,
            format!("needs 1 to {MAX_SNAPSHOTS} frames, got {}", frames.len()),
        ));
    }
    for f in frames {
        if f.leader >= f.robots.len() {
            return Err(input_error(
                stem,
                format!(
                    "frame at t = {} s has leader index {} but {} robots",
                    f.t,
                    f.leader,
                    f.robots.len()
                ),
            ));
        }
    }
    let (lo, hi) = scenario.field;
    if !(lo.is_finite() && hi.is_finite() && lo.x < hi.x && lo.y < hi.y) {
        return Err(input_error(
            stem,
            "the scenario's field needs min < max in both coordinates",
        ));
    }
    let fig = SnapshotFigure {
        scenario,
        frames,
        title,
        scale: match opts.phase_range {
            Some((lo, hi)) => colormap::Scale { lo, hi },
            None => colormap::Scale::covering(snapshot::relative_phases(frames)),
        },
        success_time: opts.success_time,
        stall_time: opts.stall_time,
    };
    output::write_figure(stem, &fig)
}

/// `count` frames evenly spaced in time from the first frame to the last (frames in time order,
/// as recorded): for each of the `count` equally spaced times the nearest frame is taken, always
/// later than the previous pick, so the result is distinct frames in time order, starting with
/// the first and (for `count >= 2`) ending with the last. Fewer frames than `count` are all
/// returned; `count == 0` gives none.
pub fn pick_snapshot_frames(frames: &[Frame], count: usize) -> Vec<&Frame> {
    let n = frames.len();
    if count == 0 || n == 0 {
        return Vec::new();
    }
    if count >= n {
        return frames.iter().collect();
    }
    if count == 1 {
        return vec![&frames[0]];
    }
    let (t0, t1) = (frames[0].t, frames[n - 1].t);
    let mut out = Vec::with_capacity(count);
    let mut lo = 0;
    for k in 0..count {
        let target = t0 + (t1 - t0) * k as f64 / (count - 1) as f64;
        let hi = n - (count - k);
        let after = frames.partition_point(|f| f.t < target).min(n - 1);
        let nearest = if after > 0 && (target - frames[after - 1].t) <= (frames[after].t - target) {
            after - 1
        } else {
            after
        };
        let pick = nearest.clamp(lo, hi);
        out.push(&frames[pick]);
        lo = pick + 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(times: &[f64]) -> Vec<Frame> {
        times
            .iter()
            .enumerate()
            .map(|(k, &t)| Frame {
                step: k,
                t,
                leader: 0,
                robots: Vec::new(),
            })
            .collect()
    }

    fn times(v: &[&Frame]) -> Vec<f64> {
        v.iter().map(|f| f.t).collect()
    }

    #[test]
    fn picks_are_even_distinct_and_span_the_run() {
        let fs = frames(&(0..=200).map(|k| k as f64).collect::<Vec<_>>());
        assert_eq!(
            times(&pick_snapshot_frames(&fs, 6)),
            vec![0.0, 40.0, 80.0, 120.0, 160.0, 200.0]
        );
        assert_eq!(times(&pick_snapshot_frames(&fs, 1)), vec![0.0]);
        assert_eq!(times(&pick_snapshot_frames(&fs, 2)), vec![0.0, 200.0]);
        assert!(pick_snapshot_frames(&fs, 0).is_empty());
        assert!(pick_snapshot_frames(&[], 3).is_empty());
        let few = frames(&[0.0, 1.0, 2.0]);
        assert_eq!(pick_snapshot_frames(&few, 6).len(), 3);
        // Uneven recording: nearest in time, but never the same frame twice.
        let uneven = frames(&[0.0, 0.1, 0.2, 0.3, 10.0]);
        assert_eq!(
            times(&pick_snapshot_frames(&uneven, 4)),
            vec![0.0, 0.2, 0.3, 10.0]
        );
        let fs = frames(&(0..=10).map(|k| k as f64 * 0.5).collect::<Vec<_>>());
        assert_eq!(times(&pick_snapshot_frames(&fs, 3)), vec![0.0, 2.5, 5.0]);
    }
}
