//! Reading a run directory back: `summary.json`, `series.csv`, `trajectories.csv` and
//! `scenario.resolved.toml`, as written by [`crate::output`].
//!
//! [`RunDir::open`] checks what every reader needs before anything is read in bulk: the
//! directory exists and holds the four files (naming each one missing), `summary.json` was
//! written by this major.minor version of phaseswarm, and the resolved scenario loads and
//! agrees with the summary. The CSV files are then parsed strictly (their headers must be the
//! ones this version writes); an error names the file, the line and the column.

use crate::error::{Result, bail, invalid};
use phaseswarm_core::diagnosis::FailureMode;
use phaseswarm_core::{Frame, QpTag, RobotSample, Scenario, SeriesRow, Vec2};
use serde::Deserialize;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

mod summary;
pub use summary::{FaultSummary, RunSummary};

/// Header of `series.csv`.
pub const SERIES_HEADER: &str =
    "t,min_pair_distance,min_obstacle_clearance,center_distance,mean_speed,followers_ahead";
/// Header of `trajectories.csv`.
pub const TRAJECTORY_HEADER: &str = "t,robot,role,x,y,vx,vy,phase,ux,uy,qp";

/// The files of a run directory, in the order they are reported when missing.
pub const RUN_FILES: [&str; 4] = [
    "summary.json",
    "series.csv",
    "trajectories.csv",
    "scenario.resolved.toml",
];

/// An opened run directory (metadata read and checked; the CSV files not read yet).
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The directory.
    pub dir: PathBuf,
    /// Its summary.
    pub summary: RunSummary,
    /// The summary as written, every field (for displays that list them all).
    pub json: serde_json::Value,
    /// Its resolved scenario.
    pub scenario: Scenario,
}

/// Which recorded frames and robots to keep while reading `trajectories.csv`.
#[derive(Debug, Clone, Default)]
pub struct FrameSelection {
    /// Keep every `stride`-th recorded frame (0 or 1: all), always the last one too.
    pub stride: usize,
    /// Keep these robots only, in this order (`None`: all). The kept frames' `leader` is the
    /// leader's position in this list (the list must hold it).
    pub robots: Option<Vec<usize>>,
}

/// `major.minor` of a version string (`0.1.3` → `0.1`).
fn major_minor(v: &str) -> Option<(u64, u64)> {
    let mut it = v.trim().split('.');
    let major = it.next()?.parse().ok()?;
    let minor = it.next()?.split(['-', '+']).next()?.parse().ok()?;
    Some((major, minor))
}

impl RunDir {
    /// Open and check the run directory `dir` (see the module docs).
    pub fn open(dir: &Path) -> Result<RunDir> {
        if !dir.exists() {
            bail!("run directory {} does not exist", dir.display());
        }
        if !dir.is_dir() {
            bail!(
                "{} is not a directory (a run directory is what `phaseswarm run --out DIR` writes)",
                dir.display()
            );
        }
        let missing: Vec<&str> = RUN_FILES
            .into_iter()
            .filter(|f| !dir.join(f).is_file())
            .collect();
        if !missing.is_empty() {
            let mut msg = format!(
                "{} is not a complete run directory: missing {} (a run directory holds {}; `phaseswarm run --out DIR` writes one)",
                dir.display(),
                missing.join(", "),
                RUN_FILES.join(", ")
            );
            if missing == ["trajectories.csv"] {
                msg.push_str(
                    "; trajectories.csv is left out by `--no-trajectories`: re-run without it (scenario.resolved.toml re-runs the same run)",
                );
            }
            bail!(msg);
        }
        let (summary, json) = read_summary(&dir.join("summary.json"))?;
        let scenario_path = dir.join("scenario.resolved.toml");
        let scenario = phaseswarm_scenario::load(&scenario_path).map_err(|e| invalid!("{e}"))?;
        if scenario.robots.len() != summary.robots {
            bail!(
                "{}: summary.json says {} robots but scenario.resolved.toml has {}: the files are not from the same run",
                dir.display(),
                summary.robots,
                scenario.robots.len()
            );
        }
        if scenario.method.name() != summary.method {
            bail!(
                "{}: summary.json says method {} but scenario.resolved.toml has {}: the files are not from the same run",
                dir.display(),
                summary.method,
                scenario.method.name()
            );
        }
        Ok(RunDir {
            dir: dir.to_path_buf(),
            summary,
            json,
            scenario,
        })
    }

    /// How many frames `trajectories.csv` holds at most: one per `output_every` steps plus the
    /// first.
    pub fn expected_frames(&self) -> usize {
        self.scenario.steps() / self.scenario.output_every.max(1) + 1
    }

    /// A title for pictures: `narrow-passage — cbf-cos, seed 0`.
    pub fn title(&self) -> String {
        format!(
            "{} — {}, seed {}",
            self.summary.scenario, self.summary.method, self.summary.seed
        )
    }

    /// Read `series.csv`. Empty cells (non-finite values) read as NaN.
    pub fn read_series(&self) -> Result<Vec<SeriesRow>> {
        let path = self.dir.join("series.csv");
        let mut lines = open_lines(&path, SERIES_HEADER)?;
        let mut rows = Vec::new();
        let mut line = String::new();
        let mut no = 1;
        while read_line(&mut lines, &mut line, &path)? {
            no += 1;
            if line.is_empty() {
                continue;
            }
            let mut c = Cells::new(&line, &path, no, SERIES_HEADER);
            let row = SeriesRow {
                t: c.num()?,
                min_pair_distance: c.num_or_nan()?,
                min_obstacle_clearance: c.num_or_nan()?,
                center_distance: c.num_or_nan()?,
                mean_speed: c.num_or_nan()?,
                followers_ahead: c.int()?,
            };
            c.end()?;
            rows.push(row);
        }
        if rows.is_empty() {
            bail!("{}: no rows after the header", path.display());
        }
        Ok(rows)
    }

    /// Read `trajectories.csv`, keeping the frames and robots `sel` asks for. Every frame must
    /// list robots 0..N−1 in order, N being the scenario's, with the scenario's leader. A run
    /// stopped by a non-finite state is read up to its last finite frame.
    pub fn read_frames(&self, sel: &FrameSelection) -> Result<Vec<Frame>> {
        let path = self.dir.join("trajectories.csv");
        let mut lines = open_lines(&path, TRAJECTORY_HEADER)?;
        let n = self.scenario.robots.len();
        let leader = self.scenario.leader;
        let keep: Vec<usize> = match &sel.robots {
            Some(r) => r.clone(),
            None => (0..n).collect(),
        };
        let kept_leader = keep
            .iter()
            .position(|&i| i == leader)
            .ok_or_else(|| invalid!("the robot selection must hold the leader {leader}"))?;
        // Where each robot goes in a kept frame (usize::MAX: dropped).
        let mut slot = vec![usize::MAX; n];
        for (k, &i) in keep.iter().enumerate() {
            if i >= n {
                bail!("robot {i} selected, but the run has {n} robots");
            }
            slot[i] = k;
        }
        let stride = sel.stride.max(1);
        let tc = self.scenario.params.control_period;

        let mut frames: Vec<Frame> = Vec::new();
        // The frame being read, and whether it is kept.
        let mut cur: Option<(Frame, bool)> = None;
        let mut index = 0usize; // recorded frames seen
        let mut next_robot = 0usize;
        let mut last_t = f64::NEG_INFINITY;
        let mut line = String::new();
        let mut no = 1;
        let placeholder = RobotSample {
            position: Vec2::new(0.0, 0.0),
            velocity: Vec2::new(0.0, 0.0),
            phase: 0.0,
            input: Vec2::new(0.0, 0.0),
            qp: QpTag::None,
        };
        // The last frame read, kept aside when not selected so the recording's end is kept.
        let mut last_dropped: Option<Frame> = None;
        while read_line(&mut lines, &mut line, &path)? {
            no += 1;
            if line.is_empty() {
                continue;
            }
            let mut c = Cells::new(&line, &path, no, TRAJECTORY_HEADER);
            let t = c.num()?;
            let robot: usize = c.int()?;
            if robot == 0 {
                if let Some((f, kept)) = cur.take() {
                    if next_robot != n {
                        bail!(
                            "{}:{no}: the frame at t = {} s lists {next_robot} robots, the scenario has {n}",
                            path.display(),
                            f.t
                        );
                    }
                    if kept {
                        frames.push(f);
                        last_dropped = None;
                    } else {
                        last_dropped = Some(f);
                    }
                }
                if t <= last_t {
                    bail!(
                        "{}:{no}: t = {t} s does not follow t = {last_t} s (frames must be in time order)",
                        path.display()
                    );
                }
                last_t = t;
                let kept = index % stride == 0;
                index += 1;
                next_robot = 0;
                cur = Some((
                    Frame {
                        step: (t / tc).round() as usize,
                        t,
                        leader: kept_leader,
                        robots: vec![placeholder; keep.len()],
                    },
                    kept,
                ));
            }
            let Some((frame, _)) = cur.as_mut() else {
                bail!(
                    "{}:{no}: expected robot 0 to start a frame, found robot {robot}",
                    path.display()
                );
            };
            if robot != next_robot || robot >= n {
                bail!(
                    "{}:{no}: expected robot {next_robot} of the frame at t = {} s, found robot {robot} (the scenario has {n} robots)",
                    path.display(),
                    frame.t
                );
            }
            if t != frame.t {
                bail!(
                    "{}:{no}: robot {robot} has t = {t} s inside the frame at t = {} s",
                    path.display(),
                    frame.t
                );
            }
            next_robot += 1;
            let role = c.text()?;
            let expected = if robot == leader {
                "leader"
            } else {
                "follower"
            };
            if role != expected {
                return Err(c.error(
                    "role",
                    format!(
                        "`{role}`, but the scenario's leader is robot {leader} (expected `{expected}`)"
                    ),
                ));
            }
            let s = RobotSample {
                position: Vec2::new(c.num_or_nan()?, c.num_or_nan()?),
                velocity: Vec2::new(c.num_or_nan()?, c.num_or_nan()?),
                phase: c.num_or_nan()?,
                input: Vec2::new(c.num_or_nan()?, c.num_or_nan()?),
                qp: match c.text()? {
                    "none" => QpTag::None,
                    "solved" => QpTag::Solved,
                    "relaxed" => QpTag::Relaxed,
                    "failed" => QpTag::Failed,
                    other => {
                        return Err(c.error(
                            "qp",
                            format!("`{other}` is not one of none, solved, relaxed, failed"),
                        ));
                    }
                },
            };
            c.end()?;
            if !(s.position.is_finite() && s.phase.is_finite()) {
                // A run stopped by a non-finite state (summary.json's `termination`): the
                // recording ends with the last complete, finite frame.
                cur = None;
                break;
            }
            if slot[robot] != usize::MAX {
                frame.robots[slot[robot]] = s;
            }
        }
        if let Some((f, kept)) = cur.take() {
            if next_robot != n {
                bail!(
                    "{}: the last frame (t = {} s) lists {next_robot} robots, the scenario has {n}: the file is cut short",
                    path.display(),
                    f.t
                );
            }
            if kept {
                last_dropped = None;
                frames.push(f);
            } else {
                last_dropped = Some(f);
            }
        }
        if let Some(f) = last_dropped {
            frames.push(f);
        }
        if frames.is_empty() {
            bail!("{}: no rows after the header", path.display());
        }
        Ok(frames)
    }
}

/// Read `summary.json`: the version first (same major.minor as this build), then the fields.
fn read_summary(path: &Path) -> Result<(RunSummary, serde_json::Value)> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| invalid!("cannot read {}: {e}", path.display()))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| invalid!("{}: not valid JSON: {e}", path.display()))?;
    let this = env!("CARGO_PKG_VERSION");
    let Some(version) = json.get("version").and_then(|v| v.as_str()) else {
        bail!(
            "{}: no `version` field: not written by phaseswarm {this} (re-run the scenario with this version)",
            path.display()
        );
    };
    match (major_minor(version), major_minor(this)) {
        (Some(a), Some(b)) if a == b => {}
        _ => bail!(
            "{}: written by phaseswarm {version}, but this is phaseswarm {this} (run directories are read by the same major.minor version): re-run its scenario.resolved.toml with this version",
            path.display()
        ),
    }
    if let Some(v) = json.get("failure_mode") {
        if v.as_str().and_then(FailureMode::from_name).is_none() {
            bail!(
                "{}: `failure_mode` is {v}, not one of {}",
                path.display(),
                FailureMode::ALL.map(|m| m.name()).join(", ")
            );
        }
    }
    let summary =
        RunSummary::deserialize(&json).map_err(|e| invalid!("{}: {e}", path.display()))?;
    Ok((summary, json))
}

fn open_lines(path: &Path, header: &str) -> Result<BufReader<File>> {
    let file = File::open(path).map_err(|e| invalid!("cannot read {}: {e}", path.display()))?;
    let mut r = BufReader::with_capacity(1 << 16, file);
    let mut first = String::new();
    read_line(&mut r, &mut first, path)?;
    if first != header {
        bail!(
            "{}:1: header `{first}` is not `{header}`: not written by this version of phaseswarm",
            path.display()
        );
    }
    Ok(r)
}

/// Read one line into `buf` without its line end; false at the end of the file.
fn read_line(r: &mut impl BufRead, buf: &mut String, path: &Path) -> Result<bool> {
    buf.clear();
    let n = r
        .read_line(buf)
        .map_err(|e| invalid!("cannot read {}: {e}", path.display()))?;
    while buf.ends_with(['\n', '\r']) {
        buf.pop();
    }
    Ok(n > 0)
}

/// The cells of one CSV line, read in order; errors name file, line and column.
struct Cells<'a> {
    it: std::str::Split<'a, char>,
    path: &'a Path,
    line: usize,
    columns: Vec<&'a str>,
    k: usize,
}

impl<'a> Cells<'a> {
    fn new(text: &'a str, path: &'a Path, line: usize, header: &'a str) -> Cells<'a> {
        Cells {
            it: text.split(','),
            path,
            line,
            columns: header.split(',').collect(),
            k: 0,
        }
    }

    fn error(&self, column: &str, what: String) -> crate::Error {
        invalid!(
            "{}:{}: column `{column}`: {what}",
            self.path.display(),
            self.line
        )
    }

    fn text(&mut self) -> Result<&'a str> {
        let col = self.columns.get(self.k).copied().unwrap_or("?");
        self.k += 1;
        self.it.next().ok_or_else(|| {
            invalid!(
                "{}:{}: the line ends before column `{col}` ({} columns expected)",
                self.path.display(),
                self.line,
                self.columns.len()
            )
        })
    }

    fn column(&self) -> &'a str {
        self.columns.get(self.k - 1).copied().unwrap_or("?")
    }

    fn num(&mut self) -> Result<f64> {
        let s = self.text()?;
        match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.error(self.column(), format!("`{s}` is not a finite number"))),
        }
    }

    fn num_or_nan(&mut self) -> Result<f64> {
        let s = self.text()?;
        if s.trim().is_empty() {
            return Ok(f64::NAN);
        }
        s.trim()
            .parse::<f64>()
            .map_err(|_| self.error(self.column(), format!("`{s}` is not a number")))
    }

    fn int<T: std::str::FromStr>(&mut self) -> Result<T> {
        let s = self.text()?;
        s.trim().parse::<T>().map_err(|_| {
            self.error(
                self.column(),
                format!("`{s}` is not a non-negative integer"),
            )
        })
    }

    fn end(&mut self) -> Result<()> {
        if self.it.next().is_some() {
            bail!(
                "{}:{}: more than {} columns",
                self.path.display(),
                self.line,
                self.columns.len()
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summaries_name_fast_numerics_and_leave_the_default_out() {
        let tmp = tempfile::tempdir().unwrap();
        let mut s = phaseswarm_core::scenario::narrow_passage();
        s.duration = 2.0;
        let sel = crate::output::OutputSelection { trajectories: true };
        let exact = crate::output::run_to_dir(&s, 0.0, &tmp.path().join("e"), sel, false, 1);
        s.numerics = phaseswarm_core::Numerics::Fast;
        let fast = crate::output::run_to_dir(&s, 0.0, &tmp.path().join("f"), sel, false, 1);
        let (exact, fast) = (exact.unwrap(), fast.unwrap());
        let (e, f) = (
            RunDir::open(&tmp.path().join("e")).unwrap(),
            RunDir::open(&tmp.path().join("f")).unwrap(),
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
        let sel = crate::output::OutputSelection { trajectories: true };
        let out = crate::output::run_to_dir(&s, 0.0, &dir, sel, false, 1).unwrap();
        let back = RunDir::open(&dir).unwrap();
        assert_eq!(out.summary.failure_mode, Some(FailureMode::TimeoutMoving));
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
        let e = RunDir::open(&dir).unwrap_err().to_string();
        assert!(
            e.contains("`failure_mode`") && e.contains("leader-encircled"),
            "{e}"
        );
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v.as_object_mut().unwrap().remove("failure_mode");
        v.as_object_mut().unwrap().remove("arrived_and_stayed");
        std::fs::write(&path, v.to_string()).unwrap();
        let old = RunDir::open(&dir).unwrap();
        assert_eq!(
            (old.summary.failure_mode, old.summary.arrived_and_stayed),
            (None, None)
        );
    }

    #[test]
    fn versions_compare_by_major_minor() {
        assert_eq!(major_minor("0.1.0"), Some((0, 1)));
        assert_eq!(major_minor("1.22.3-beta"), Some((1, 22)));
        assert_eq!(major_minor("2.0-rc1"), Some((2, 0)));
        assert_eq!(major_minor("x"), None);
        assert_eq!(major_minor("3"), None);
    }
}
