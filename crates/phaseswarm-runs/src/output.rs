//! Run directories: `summary.json`, `series.csv`, `trajectories.csv`, `scenario.resolved.toml`.
//!
//! Every file is written through [`crate::atomic`] (a hidden `.NAME.partial` in the same
//! directory, renamed into place when complete), so a file under its final name is never half
//! written.

use crate::Progress;
use crate::atomic::{AtomicFile, write_atomic};
use crate::error::{Context, Result};
use crate::rundir::RunSummary;
use crate::single::{Finished, SingleRun};
use phaseswarm_core::{Frame, Observer, Role, Scenario, SeriesRow};
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::Path;

/// What a run directory contains besides the summary and series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputSelection {
    /// Write `trajectories.csv`.
    pub trajectories: bool,
}

pub use crate::format::{SERIES_HEADER, TRAJECTORY_HEADER};

/// Append one `series.csv` line (without newline) to `out`: the same bytes as `Num` through
/// `format!` (the reference in the tests), written by [`crate::numfmt`] (no `core::fmt`, no allocation).
pub fn push_series_line(out: &mut Vec<u8>, r: &SeriesRow) {
    use crate::numfmt::{push_cell, push_usize};
    push_cell(out, r.t);
    for v in [
        r.min_pair_distance,
        r.min_obstacle_clearance,
        r.center_distance,
        r.mean_speed,
    ] {
        out.push(b',');
        push_cell(out, v);
    }
    out.push(b',');
    push_usize(out, r.followers_ahead);
}

/// Append the `trajectories.csv` lines of one frame to `out` (the bytes `format!` with `Num`
/// would write, checked in the tests; see [`crate::numfmt`]).
pub fn push_frame(out: &mut Vec<u8>, f: &Frame) {
    push_frame_with(out, f, |out, _, v| crate::numfmt::push_cell(out, v));
}

/// The float columns of a `trajectories.csv` line (x, y, vx, vy, phase, ux, uy).
const FRAME_FLOATS: usize = 7;

/// [`push_frame`] with the float cells written by `cell(out, k, v)`, `k` numbering the frame's
/// float cells (robot-major, [`FRAME_FLOATS`] per robot).
fn push_frame_with(out: &mut Vec<u8>, f: &Frame, mut cell: impl FnMut(&mut Vec<u8>, usize, f64)) {
    use crate::numfmt::{push_cell, push_usize};
    // `t` is the same on every line: format it once.
    let mut t = Vec::with_capacity(24);
    push_cell(&mut t, f.t);
    for (i, r) in f.robots.iter().enumerate() {
        let role = if i == f.leader {
            Role::Leader
        } else {
            Role::Follower
        };
        out.extend_from_slice(&t);
        out.push(b',');
        push_usize(out, i);
        out.push(b',');
        out.extend_from_slice(role.name().as_bytes());
        let values = [
            r.position.x,
            r.position.y,
            r.velocity.x,
            r.velocity.y,
            r.phase,
            r.input.x,
            r.input.y,
        ];
        for (c, v) in values.into_iter().enumerate() {
            out.push(b',');
            cell(out, i * FRAME_FLOATS + c, v);
        }
        out.push(b',');
        out.extend_from_slice(r.qp.name().as_bytes());
        out.push(b'\n');
    }
}

/// Writes frames as [`push_frame`] does, reusing the text of a cell whose value has the same
/// bits as the same cell (robot and column) of the previous frame: a stalled swarm keeps most
/// positions, velocities and inputs bit for bit from one frame to the next, and copying their
/// text costs a fraction of formatting it again. Formatting is a function of the bits alone,
/// so the bytes are [`push_frame`]'s (tested).
#[derive(Debug, Default)]
pub struct FrameText {
    /// The frame being written.
    cur: Vec<u8>,
    /// The previous frame's text, which `cells` point into.
    prev: Vec<u8>,
    /// Per float cell of the previous frame: its bits and the range of its text in `prev`.
    cells: Vec<(u64, usize, usize)>,
}

impl FrameText {
    /// The lines of frame `f` (valid until the next call).
    pub fn write(&mut self, f: &Frame) -> &[u8] {
        std::mem::swap(&mut self.cur, &mut self.prev);
        self.cur.clear();
        // A fresh cell holds NaN and an empty range: the text of NaN (an empty cell) is empty.
        // A frame of another size starts afresh (no cell may point into an older frame).
        let n = f.robots.len() * FRAME_FLOATS;
        if self.cells.len() != n {
            self.cells.clear();
            self.cells.resize(n, (f64::NAN.to_bits(), 0, 0));
        }
        let (prev, cells) = (&self.prev, &mut self.cells);
        push_frame_with(&mut self.cur, f, |out, k, v| {
            let bits = v.to_bits();
            let start = out.len();
            let (old_bits, a, b) = cells[k];
            if old_bits == bits {
                out.extend_from_slice(&prev[a..b]);
            } else {
                crate::numfmt::push_cell(out, v);
            }
            cells[k] = (bits, start, out.len());
        });
        &self.cur
    }
}

/// Streams outputs into a run directory while the simulation runs.
pub struct RunWriter<'p> {
    series: AtomicFile,
    trajectories: Option<AtomicFile>,
    error: Option<std::io::Error>,
    /// Series rows, also kept in memory (small) for figures.
    pub rows: Vec<SeriesRow>,
    /// Frames kept in memory when asked (for figures).
    pub frames: Vec<Frame>,
    keep_frames: bool,
    /// Write every `trajectory_stride`-th recorded frame to `trajectories.csv` (1: every one).
    trajectory_stride: usize,
    /// Recorded frames seen so far.
    recorded: usize,
    /// Told the step reached at every recorded row.
    progress: &'p dyn Progress,
    /// Control period (s), to turn a row's time into a step for the progress bar.
    control_period: f64,
    /// Line buffer, reused.
    buf: Vec<u8>,
    /// The trajectory text of the frames, reusing unchanged cells.
    frame_text: FrameText,
}

impl<'p> RunWriter<'p> {
    /// Open the streamed files of a run directory (which must exist).
    pub fn new(dir: &Path, sel: OutputSelection, keep_frames: bool) -> Result<Self> {
        let mut series = AtomicFile::create(&dir.join("series.csv"))?;
        writeln!(series.writer(), "{SERIES_HEADER}").context("cannot write series.csv")?;
        let trajectories = if sel.trajectories {
            let mut t = AtomicFile::create(&dir.join("trajectories.csv"))?;
            writeln!(t.writer(), "{TRAJECTORY_HEADER}").context("cannot write trajectories.csv")?;
            Some(t)
        } else {
            None
        };
        Ok(RunWriter {
            series,
            trajectories,
            error: None,
            rows: Vec::new(),
            frames: Vec::new(),
            keep_frames,
            trajectory_stride: 1,
            recorded: 0,
            progress: &crate::NoProgress,
            control_period: 1.0,
            buf: Vec::new(),
            frame_text: FrameText::default(),
        })
    }

    fn write_frame(
        w: &mut BufWriter<File>,
        f: &Frame,
        text: &mut FrameText,
    ) -> std::io::Result<()> {
        w.write_all(text.write(f))
    }

    /// Flush and rename every streamed file into place.
    pub fn finish(self) -> Result<(Vec<SeriesRow>, Vec<Frame>)> {
        if let Some(e) = self.error {
            return Err(e).context("cannot write run outputs");
        }
        self.series.commit()?;
        if let Some(t) = self.trajectories {
            t.commit()?;
        }
        Ok((self.rows, self.frames))
    }
}

impl Observer for RunWriter<'_> {
    fn wants_frames(&self) -> bool {
        self.trajectories.is_some() || self.keep_frames
    }
    fn record(&mut self, row: &SeriesRow, frame: Option<&Frame>) {
        if self.error.is_some() {
            return;
        }
        self.rows.push(*row);
        self.buf.clear();
        push_series_line(&mut self.buf, row);
        self.buf.push(b'\n');
        let mut res = self.series.writer().write_all(&self.buf);
        let due = self.recorded % self.trajectory_stride.max(1) == 0;
        self.recorded += 1;
        if let (Some(t), Some(f), true) = (self.trajectories.as_mut(), frame, due) {
            res = res.and_then(|_| Self::write_frame(t.writer(), f, &mut self.frame_text));
        }
        self.progress
            .set_position((row.t / self.control_period).round() as u64);
        if let Some(f) = frame.filter(|_| self.keep_frames) {
            self.frames.push(f.clone());
        }
        if let Err(e) = res {
            self.error = Some(e);
        }
    }
}

/// The result of [`run_to_dir`].
pub struct RunOutput {
    /// The summary written.
    pub summary: RunSummary,
    /// Series rows.
    pub rows: Vec<SeriesRow>,
    /// Frames, if kept.
    pub frames: Vec<Frame>,
}

/// Run `scenario` on `threads` threads and write its directory `dir` (created if missing).
pub fn run_to_dir(
    scenario: &Scenario,
    jitter: f64,
    dir: &Path,
    sel: OutputSelection,
    keep_frames: bool,
    threads: usize,
) -> Result<RunOutput> {
    run_to_dir_with(
        scenario,
        jitter,
        dir,
        sel,
        keep_frames,
        threads,
        &RunOptions::default(),
        &crate::NoProgress,
    )
}

/// Bytes one robot takes in one frame of `trajectories.csv`, a generous estimate (measured:
/// 80 to 90 bytes for the narrow passage; shortest round-trip floats are at most 24 bytes).
pub const TRAJECTORY_ROW_BYTES: u64 = 90;

/// The estimated size (bytes) of `trajectories.csv` when every `stride`-th recorded frame of
/// `scenario` is written.
pub fn trajectory_bytes(scenario: &Scenario, stride: usize) -> u64 {
    let frames = (scenario.steps() / scenario.output_every.max(1)) / stride.max(1) + 1;
    frames as u64 * scenario.robots.len() as u64 * TRAJECTORY_ROW_BYTES
}

/// The smallest stride (every k-th recorded frame) keeping `trajectories.csv` of `scenario`
/// within `budget` bytes by [`trajectory_bytes`]'s estimate (1 when it fits as is). Even a
/// single frame may exceed the budget for huge swarms; the stride then keeps only the first.
pub fn trajectory_stride(scenario: &Scenario, budget: u64) -> usize {
    let recorded = scenario.steps() / scenario.output_every.max(1) + 1;
    (1..=recorded.max(1))
        .find(|&k| trajectory_bytes(scenario, k) <= budget)
        .unwrap_or(recorded.max(1))
}

/// A byte count for people: `1.7 GB`, `180 MB`, `12 kB`.
pub fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.0} MB", b / 1e6)
    } else if b >= 1e3 {
        format!("{:.0} kB", b / 1e3)
    } else {
        format!("{b:.0} B")
    }
}

/// Options of [`run_to_dir_with`] beyond what is written.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// Write every `trajectory_stride`-th recorded frame to `trajectories.csv`.
    pub trajectory_stride: usize,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            trajectory_stride: 1,
        }
    }
}

/// [`run_to_dir`] with [`RunOptions`], reporting the steps done to `progress`.
#[allow(clippy::too_many_arguments)]
pub fn run_to_dir_with(
    scenario: &Scenario,
    jitter: f64,
    dir: &Path,
    sel: OutputSelection,
    keep_frames: bool,
    threads: usize,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunOutput> {
    let run = SingleRun::new(scenario, jitter, threads)?;
    write_run(run, dir, sel, keep_frames, opts, progress)
}

/// Run `run` ([`SingleRun::run`]) and write its directory `dir` (created if missing): the
/// one writer of a run directory, used by `phaseswarm run` and by Python's `run(out=...)`.
/// The streamed files go through `.NAME.partial` names while the run goes on, and
/// `summary.json` is written last; a run that fails or is stopped writes no file (its partial
/// files are removed) and leaves no `summary.json`.
pub fn write_run(
    run: SingleRun<'_>,
    dir: &Path,
    sel: OutputSelection,
    keep_frames: bool,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunOutput> {
    let scenario = run.scenario();
    fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    // summary.json is written last: until then a directory being (re)written has none, so a run
    // directory with a summary is always complete.
    let summary_path = dir.join("summary.json");
    if summary_path.is_file() {
        fs::remove_file(&summary_path)
            .with_context(|| format!("cannot replace {}", summary_path.display()))?;
    }
    let mut writer = RunWriter::new(dir, sel, keep_frames)?;
    writer.progress = progress;
    writer.trajectory_stride = opts.trajectory_stride.max(1);
    writer.control_period = scenario.params.control_period;
    let Finished { summary, .. } = run.run(&mut writer, progress)?;
    let (rows, frames) = writer.finish()?;
    if !sel.trajectories {
        // A trajectories.csv left by an earlier run in this directory would not belong to this one.
        let stale = dir.join("trajectories.csv");
        if stale.exists() {
            fs::remove_file(&stale)
                .with_context(|| format!("cannot remove stale {}", stale.display()))?;
        }
    }
    write_atomic(
        &dir.join("scenario.resolved.toml"),
        phaseswarm_scenario::to_toml(scenario).as_bytes(),
    )?;
    write_atomic(&dir.join("summary.json"), summary.to_json().as_bytes())?;
    Ok(RunOutput {
        summary,
        rows,
        frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use phaseswarm_core::{QpTag, RobotSample, Vec2};

    /// The reference: a float for CSV in its shortest round-trip form through `core::fmt`
    /// (`{}` for decimal exponents −4 to 15, `{:e}` in Python's layout beyond);
    /// `inf`/`NaN` as empty cells. The fast writers must produce exactly these bytes.
    struct Num(f64);

    impl std::fmt::Display for Num {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            let v = self.0;
            if !v.is_finite() {
                return Ok(());
            }
            let sci = format!("{v:e}");
            let (mant, exp) = sci.split_once('e').unwrap();
            let exp: i32 = exp.parse().unwrap();
            if v == 0.0 || (-4..=15).contains(&exp) {
                write!(f, "{v}")
            } else {
                let sign = if exp < 0 { '-' } else { '+' };
                write!(f, "{mant}e{sign}{:02}", exp.abs())
            }
        }
    }

    fn series_reference(r: &SeriesRow) -> String {
        format!(
            "{},{},{},{},{},{}",
            Num(r.t),
            Num(r.min_pair_distance),
            Num(r.min_obstacle_clearance),
            Num(r.center_distance),
            Num(r.mean_speed),
            r.followers_ahead
        )
    }

    fn frame_reference(f: &Frame) -> String {
        let mut s = String::new();
        for (i, r) in f.robots.iter().enumerate() {
            let role = if i == f.leader {
                Role::Leader
            } else {
                Role::Follower
            };
            s += &format!(
                "{},{},{},{},{},{},{},{},{},{},{}\n",
                Num(f.t),
                i,
                role.name(),
                Num(r.position.x),
                Num(r.position.y),
                Num(r.velocity.x),
                Num(r.velocity.y),
                Num(r.phase),
                Num(r.input.x),
                Num(r.input.y),
                r.qp.name()
            );
        }
        s
    }

    /// The rows and frames of a narrow-passage run of `duration` s.
    fn recorded(duration: f64) -> phaseswarm_core::Recorder {
        let mut s = phaseswarm_core::scenario::narrow_passage();
        s.duration = duration;
        let mut rec = phaseswarm_core::Recorder::new(true);
        phaseswarm_core::Simulation::new(&s).unwrap().run(&mut rec);
        rec
    }

    #[test]
    fn fast_csv_lines_match_the_formatted_reference() {
        // A real run's rows and frames, plus awkward values.
        let rec = recorded(4.0);
        let mut rows = rec.series.clone();
        rows.push(SeriesRow {
            t: 1e-7,
            min_pair_distance: f64::INFINITY,
            min_obstacle_clearance: f64::NAN,
            center_distance: -0.0,
            mean_speed: 1e22,
            followers_ahead: 12,
        });
        for r in &rows {
            let mut out = Vec::new();
            push_series_line(&mut out, r);
            assert_eq!(String::from_utf8(out).unwrap(), series_reference(r));
        }
        let mut frames = rec.frames.clone();
        frames.push(Frame {
            step: 3,
            t: 0.06,
            leader: 1,
            robots: vec![
                RobotSample {
                    position: Vec2::new(f64::NAN, -1e-300),
                    velocity: Vec2::new(f64::INFINITY, 123456789.0),
                    phase: -0.0,
                    input: Vec2::new(1.0, 0.1 + 0.2),
                    qp: QpTag::Relaxed,
                };
                2
            ],
        });
        for f in &frames {
            let mut out = Vec::new();
            push_frame(&mut out, f);
            assert_eq!(String::from_utf8(out).unwrap(), frame_reference(f));
        }
    }

    #[test]
    fn frame_text_reuses_unchanged_cells_and_writes_push_frame_bytes() {
        let mut frames = recorded(2.0).frames;
        // Repeated frames (every cell reused), a frame with NaN, ±0 and a changed value, a
        // smaller and a larger swarm (the cells start afresh), and the same frame again.
        let last = frames.last().unwrap().clone();
        frames.push(last.clone());
        frames.push(last.clone());
        let mut odd = last.clone();
        odd.robots[0].position.x = f64::NAN;
        odd.robots[1].velocity.y = -0.0;
        odd.robots[2].phase += 1e-12;
        odd.robots[3].input.x = f64::INFINITY;
        frames.push(odd.clone());
        frames.push(last.clone());
        let mut small = last.clone();
        small.robots.truncate(3);
        small.leader = 0;
        frames.push(small);
        frames.push(odd);
        frames.push(last);
        let mut text = FrameText::default();
        let mut reused = 0;
        for (k, f) in frames.iter().enumerate() {
            let mut out = Vec::new();
            push_frame(&mut out, f);
            assert_eq!(text.write(f), &out[..], "frame {k}");
            reused += usize::from(k > 0 && f == &frames[k - 1]);
        }
        assert!(reused >= 2);
    }

    // Written here, read back by `crate::rundir`.
    #[test]
    fn summaries_name_fast_numerics_and_leave_the_default_out() {
        let tmp = tempfile::tempdir().unwrap();
        let mut s = phaseswarm_core::scenario::narrow_passage();
        s.duration = 2.0;
        let sel = OutputSelection { trajectories: true };
        let exact = run_to_dir(&s, 0.0, &tmp.path().join("e"), sel, false, 1);
        s.numerics = phaseswarm_core::Numerics::Fast;
        let fast = run_to_dir(&s, 0.0, &tmp.path().join("f"), sel, false, 1);
        let (exact, fast) = (exact.unwrap(), fast.unwrap());
        let (e, f) = (
            crate::rundir::RunDir::open(&tmp.path().join("e")).unwrap(),
            crate::rundir::RunDir::open(&tmp.path().join("f")).unwrap(),
        );
        assert!(e.json.get("numerics").is_none());
        assert_eq!(e.summary.numerics, phaseswarm_core::Numerics::Exact);
        assert_eq!(f.json["numerics"], "fast");
        assert_eq!(f.summary, fast.summary);
        assert_eq!(e.summary, exact.summary);
        // The resolved scenario re-runs the same numerics.
        let resolved = |d: &str| {
            std::fs::read_to_string(tmp.path().join(d).join("scenario.resolved.toml")).unwrap()
        };
        assert!(resolved("f").contains("\nnumerics = \"fast\"\n"));
        assert!(!resolved("e").contains("numerics"));
    }

    #[test]
    fn summaries_read_back_with_their_diagnosis() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        let mut s = phaseswarm_core::scenario::narrow_passage();
        s.duration = 4.0;
        let sel = OutputSelection { trajectories: true };
        let out = run_to_dir(&s, 0.0, &dir, sel, false, 1).unwrap();
        let back = crate::rundir::RunDir::open(&dir).unwrap();
        assert_eq!(
            out.summary.failure_mode,
            Some(phaseswarm_core::diagnosis::FailureMode::TimeoutMoving)
        );
        // Written and read by the same type: what was written comes back.
        assert_eq!(back.summary, out.summary);
        assert_eq!(back.summary.arrived_and_stayed, Some(false));
        assert_eq!(back.json["hold"], 30.0);
        assert_eq!(back.json["final_components"], 1);
        assert!(back.json["hold_check_time"].is_null());
        // A damaged mode is an error naming the field; a summary without one reads as None.
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path).unwrap();
        let bad = text.replace("\"timeout-moving\"", "\"lost\"");
        std::fs::write(&path, bad).unwrap();
        let e = crate::rundir::RunDir::open(&dir).unwrap_err().to_string();
        assert!(
            e.contains("`failure_mode`") && e.contains("leader-encircled"),
            "{e}"
        );
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v.as_object_mut().unwrap().remove("failure_mode");
        v.as_object_mut().unwrap().remove("arrived_and_stayed");
        std::fs::write(&path, v.to_string()).unwrap();
        let old = crate::rundir::RunDir::open(&dir).unwrap();
        assert_eq!(
            (old.summary.failure_mode, old.summary.arrived_and_stayed),
            (None, None)
        );
    }
}
