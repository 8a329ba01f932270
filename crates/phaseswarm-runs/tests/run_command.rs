//! `phaseswarm run` through the library ([`phaseswarm_runs::policy::RunRequest`]): the run
//! directory, the overrides, the output-directory policy and the trajectory policy, in fresh
//! temporary directories on the scene `tests/fixtures/small-gap.toml` (5 robots, a wall with a
//! gap, 25 s: milliseconds per run). The arguments are those of the command line, parsed here
//! into a request as `phaseswarm run` parses them.

use phaseswarm_runs::outdir::Claimed;
use phaseswarm_runs::policy::{Overrides, PreparedRun, RunRequest, TrajectoryRequest};
use phaseswarm_runs::rundir::RunSummary;
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use tempfile::TempDir;

/// What a run did.
#[allow(dead_code)]
struct Ran {
    prepared: PreparedRun,
    claimed: Claimed,
    summary: RunSummary,
}

/// `phaseswarm run ARGS` in the working directory `cwd`, through the library.
fn run_args(cwd: &Path, args: &[&str]) -> phaseswarm_runs::Result<Ran> {
    assert_eq!(args[0], "run");
    let path = |a: &str| cwd.join(a);
    let (mut scenario, mut method, mut seed, mut jitter, mut set) =
        (None, None, None, None, vec![]);
    let mut req = TrajectoryRequest {
        none: false,
        all: false,
        budget_mb: 200,
    };
    let (mut robots, mut gap, mut threads, mut out, mut force) = (None, None, None, None, false);
    let mut it = args[1..].iter();
    while let Some(&a) = it.next() {
        let mut value = || it.next().expect("a flag's value").to_string();
        match a {
            "--method" => method = Some(value()),
            "--seed" => seed = Some(value().parse().expect("a seed")),
            "--jitter" => jitter = Some(value().parse().expect("a jitter")),
            "--set" => set.push(value()),
            "--no-trajectories" => req.none = true,
            "--trajectories" => req.all = true,
            "--trajectory-budget" => req.budget_mb = value().parse().expect("MB"),
            "--robots" => robots = Some(value().parse().expect("N")),
            "--gap" => gap = Some(value().parse().expect("W")),
            "--threads" => threads = Some(value().parse().expect("T")),
            "--out" => out = Some(path(&value())),
            "--force" => force = true,
            f if f.starts_with("--") => panic!("unknown flag {f}"),
            s => scenario = Some(path(s)),
        }
    }
    let request = RunRequest {
        scenario: scenario.as_deref(),
        robots,
        gap,
        overrides: Overrides {
            method: method.as_deref(),
            seed,
            jitter,
            set: &set,
        },
        trajectories: req,
        threads,
        out,
        force,
    };
    let prepared = request.prepare()?;
    let claimed = prepared.claim()?;
    let summary = prepared.execute(&phaseswarm_runs::NoProgress)?.summary;
    Ok(Ran {
        prepared,
        claimed,
        summary,
    })
}

/// Run and require success.
fn ok(cwd: &Path, args: &[&str]) -> Ran {
    run_args(cwd, args).unwrap_or_else(|e| panic!("{args:?}: {e}"))
}

/// Run and require an error naming each of `needles`; returns its message.
fn bad(cwd: &Path, args: &[&str], needles: &[&str]) -> String {
    let e = match run_args(cwd, args) {
        Ok(_) => panic!("{args:?} succeeded"),
        Err(e) => e.to_string(),
    };
    for n in needles {
        assert!(
            e.contains(n),
            "{args:?}: the error does not mention {n:?}: {e}"
        );
    }
    e
}

/// The small scene's values the tests rely on.
const SMALL_ROBOTS: usize = 5;
const SMALL_STEPS: usize = 1250; // 25 s / 0.02 s
const SMALL_EVERY: usize = 10;
const SMALL_TARGET_RADIUS: f64 = 2.0;

const SERIES_HEADER: &str =
    "t,min_pair_distance,min_obstacle_clearance,center_distance,mean_speed,followers_ahead";
const TRAJECTORY_HEADER: &str = "t,robot,role,x,y,vx,vy,phase,ux,uy,qp";

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("fixtures")
        .join(name)
}

/// The file marking a directory as one command's output ([`phaseswarm_runs::outdir::MARKER`]).
const MARKER: &str = ".phaseswarm-output.json";

fn small() -> PathBuf {
    fixture("small-gap.toml")
}

/// Every file under `dir`, recursively, sorted.
fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap_or_else(|e| panic!("cannot list {}: {e}", d.display())) {
            let p = e.expect("directory entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// No temporary file is left in `dir`: every file is written under a hidden temporary name
/// (run files, reports and MP4s as `.NAME.partial`, figures and GIFs by the viz crate as
/// `.NAME.tmp-…`) and renamed into place, so any hidden file but the output marker is one left
/// behind. Returns the figures (PNG, SVG) and GIFs seen, so a caller can check they were there.
fn assert_no_partial_files(dir: &Path) -> usize {
    let files = walk(dir);
    let partial: Vec<&PathBuf> = files
        .iter()
        .filter(|p| {
            p.file_name().is_some_and(|n| {
                let n = n.to_string_lossy();
                (n.starts_with('.') && n != ".phaseswarm-output.json")
                    || n.contains(".partial")
                    || n.contains(".tmp-")
            })
        })
        .collect();
    assert!(partial.is_empty(), "temporary files left: {partial:?}");
    files
        .iter()
        .filter(|p| {
            p.extension()
                .is_some_and(|e| e == "png" || e == "svg" || e == "gif")
        })
        .count()
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

fn read_bytes(path: &Path) -> Vec<u8> {
    fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

fn summary(dir: &Path) -> Value {
    let s = read(&dir.join("summary.json"));
    serde_json::from_str(&s).unwrap_or_else(|e| panic!("summary.json does not parse: {e}\n{s}"))
}

/// summary.json without its one run-dependent line (`wall_clock_s`).
fn summary_without_wall_clock(dir: &Path) -> String {
    read(&dir.join("summary.json"))
        .lines()
        .filter(|l| !l.contains("\"wall_clock_s\""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A CSV file without quoting: header and rows of cells.
struct Csv {
    header: String,
    rows: Vec<Vec<String>>,
}

impl Csv {
    fn read(path: &Path) -> Csv {
        let s = read(path);
        assert!(
            s.ends_with('\n'),
            "{} does not end with a newline",
            path.display()
        );
        let mut lines = s.lines();
        let header = lines
            .next()
            .unwrap_or_else(|| panic!("{} is empty", path.display()))
            .to_string();
        let width = header.split(',').count();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(
                r.len(),
                width,
                "{} row {} has {} cells, the header {width}",
                path.display(),
                i + 1,
                r.len()
            );
        }
        Csv { header, rows }
    }

    fn col(&self, name: &str) -> usize {
        self.header
            .split(',')
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {}", self.header))
    }

    /// Column `name` as numbers; empty cells (inf/NaN) as infinity.
    fn floats(&self, name: &str) -> Vec<f64> {
        let c = self.col(name);
        self.rows
            .iter()
            .map(|r| {
                if r[c].is_empty() {
                    f64::INFINITY
                } else {
                    r[c].parse()
                        .unwrap_or_else(|e| panic!("{name} = {:?} is not a number: {e}", r[c]))
                }
            })
            .collect()
    }
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("summary.{key} is not a number: {}", v[key]))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

/// The start positions in a resolved scenario file (the `positions = [...]` block).
fn resolved_positions(dir: &Path) -> String {
    let s = read(&dir.join("scenario.resolved.toml"));
    let start = s
        .find("positions = [")
        .expect("resolved file has positions");
    let end = start + s[start..].find("\n]").expect("positions block ends");
    s[start..end].to_string()
}

/// The visible files of `dir` (the hidden output marker `.phaseswarm-output.json` left out).
fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .expect("list run dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n != MARKER)
        .collect();
    names.sort();
    names
}

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

// ---------------------------------------------------------------------------------------------
// run: the run directory
// ---------------------------------------------------------------------------------------------

#[test]
fn run_writes_a_complete_consistent_run_directory() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    let ran = ok(tmp.path(), &["run", p(&small()), "--out", p(&out)]);
    let sum = &ran.summary;
    assert_eq!(
        (sum.scenario.as_str(), sum.method.as_str(), sum.seed),
        ("small-gap", "cbf-cos", 0)
    );

    assert_eq!(
        files_in(&out),
        [
            "scenario.resolved.toml",
            "series.csv",
            "summary.json",
            "trajectories.csv"
        ]
    );
    assert!(out.join(MARKER).is_file(), "no output marker");
    assert_no_partial_files(&out);

    // summary.json
    let s = summary(&out);
    assert_eq!(s["scenario"], "small-gap");
    assert_eq!(s["method"], "cbf-cos");
    assert_eq!(s["seed"], 0);
    assert_eq!(num(&s, "jitter"), 0.0);
    assert_eq!(s["integrator"], "zoh");
    assert_eq!(s["obstacle_cbf"], "surface");
    assert_eq!(s["robots"], SMALL_ROBOTS);
    assert_eq!(num(&s, "duration"), 25.0);
    assert_eq!(s["steps"], SMALL_STEPS);
    assert_eq!(s["termination"], "completed");
    assert_eq!(num(&s["params"], "gamma"), 4.0);
    assert_eq!(num(&s["params"], "tc"), 0.02);
    assert!(num(&s, "wall_clock_s") >= 0.0);
    assert!(s["version"].is_string());
    // The diagnosis (docs/failure-modes.md): present, typed, and consistent.
    let mode = s["failure_mode"].as_str().expect("failure_mode");
    assert!(
        [
            "reached",
            "leader-encircled",
            "jammed-at-gap",
            "split",
            "stalled-other",
            "timeout-moving"
        ]
        .contains(&mode),
        "{mode}"
    );
    let arrived = s["arrived_and_stayed"]
        .as_bool()
        .expect("arrived_and_stayed");
    assert_eq!(arrived, mode == "reached");
    assert_eq!(num(&s, "hold"), 30.0);
    assert_eq!(num(&s["params"], "hold"), 30.0);
    if arrived {
        assert!(close(
            num(&s, "hold_check_time"),
            num(&s, "success_time") + 30.0
        ));
    } else {
        // 25 s is shorter than the hold: no run of this scene can arrive and stay.
        assert!(s["hold_check_time"].is_null());
    }
    assert!(s["final_components"].as_u64().unwrap() >= 1);
    for k in [
        "end_center_excursion",
        "end_followers_ahead_share",
        "end_followers_ahead_mean",
        "end_leader_blocked_share",
        "narrow_width",
    ] {
        assert!(num(&s, k) >= 0.0, "{k}");
    }
    assert!(s["end_stalled"].is_boolean());
    assert!(s["constriction_width"].is_null() || num(&s, "constriction_width") >= 0.0);

    // series.csv: one row per `every` steps plus step 0.
    let series = Csv::read(&out.join("series.csv"));
    assert_eq!(series.header, SERIES_HEADER);
    let frames = SMALL_STEPS / SMALL_EVERY + 1;
    assert_eq!(series.rows.len(), frames);
    let t = series.floats("t");
    assert_eq!(t[0], 0.0);
    assert!(
        close(*t.last().unwrap(), 25.0),
        "last t = {}",
        t.last().unwrap()
    );
    for (k, w) in t.windows(2).enumerate() {
        assert!(
            close(w[1] - w[0], 0.2),
            "series t step {k}: {} -> {}",
            w[0],
            w[1]
        );
    }

    // The summary is over every step, the series over every 10th: its minima are no lower.
    let min_pair = num(&s, "min_pair_distance");
    let series_min_pair = series
        .floats("min_pair_distance")
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    assert!(
        series_min_pair >= min_pair - 1e-12,
        "series min {series_min_pair} < summary min {min_pair}"
    );
    assert!(min_pair >= 0.8 - 1e-9, "cbf-cos went below r_s: {min_pair}");
    let min_clear = num(&s, "min_obstacle_clearance");
    let series_min_clear = series
        .floats("min_obstacle_clearance")
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    assert!(
        series_min_clear >= min_clear - 1e-12,
        "series min clearance {series_min_clear} < summary {min_clear}"
    );
    assert!(
        min_clear >= 0.4 - 1e-9,
        "cbf-cos went below r_so: {min_clear}"
    );
    // Where the minimum falls on a recorded row, the row shows it.
    for (key, col) in [
        ("min_pair_distance", "min_pair_distance"),
        ("min_obstacle_clearance", "min_obstacle_clearance"),
    ] {
        let at = num(&s, &format!("{key}_time"));
        assert!((0.0..=25.0 + 1e-9).contains(&at), "{key}_time = {at}");
        if let Some(i) = t.iter().position(|&x| close(x, at)) {
            assert!(
                close(series.floats(col)[i], num(&s, key)),
                "{key} at t = {at} differs from the series"
            );
        }
    }
    // The last step is always recorded.
    let centre = series.floats("center_distance");
    assert!(close(
        *centre.last().unwrap(),
        num(&s, "final_center_distance")
    ));
    // Success: the centre enters the target circle at success_time, not before.
    if let Some(ts) = s["success_time"].as_f64() {
        for (&ti, &c) in t.iter().zip(&centre) {
            if ti < ts - 1e-9 {
                assert!(
                    c >= SMALL_TARGET_RADIUS - 1e-12,
                    "centre within the target at t = {ti} before success at {ts}"
                );
            }
        }
        let i = t
            .iter()
            .position(|&x| x >= ts - 1e-9)
            .expect("a row after success");
        if close(t[i], ts) {
            assert!(centre[i] <= SMALL_TARGET_RADIUS + 1e-12);
        }
    }
    for v in series.floats("mean_speed") {
        assert!(v.is_finite() && v >= 0.0);
    }
    let ahead = series.col("followers_ahead");
    for r in &series.rows {
        let n: usize = r[ahead].parse().expect("followers_ahead is a count");
        assert!(n < SMALL_ROBOTS);
    }

    // trajectories.csv: frames × robots, robots in order, the leader first here.
    let traj = Csv::read(&out.join("trajectories.csv"));
    assert_eq!(traj.header, TRAJECTORY_HEADER);
    assert_eq!(traj.rows.len(), frames * SMALL_ROBOTS);
    let (tc, rc, rolec, qpc) = (
        traj.col("t"),
        traj.col("robot"),
        traj.col("role"),
        traj.col("qp"),
    );
    for (k, frame) in traj.rows.chunks(SMALL_ROBOTS).enumerate() {
        for (i, r) in frame.iter().enumerate() {
            assert_eq!(
                r[tc], series.rows[k][0],
                "frame {k} robot {i}: t differs from the series"
            );
            assert_eq!(r[rc], i.to_string());
            assert_eq!(r[rolec], if i == 0 { "leader" } else { "follower" });
            assert!(!r[qpc].is_empty());
        }
    }
    // The first frame is the start layout of the file.
    let (xc, yc) = (traj.col("x"), traj.col("y"));
    let start: Vec<(f64, f64)> = traj.rows[..SMALL_ROBOTS]
        .iter()
        .map(|r| (r[xc].parse().unwrap(), r[yc].parse().unwrap()))
        .collect();
    assert_eq!(
        start,
        [(3.0, 5.0), (2.0, 5.0), (2.0, 4.0), (2.0, 6.0), (1.0, 5.0)]
    );

    // scenario.resolved.toml is a valid scenario.
    let resolved = read(&out.join("scenario.resolved.toml"));
    assert!(resolved.contains("version = 1"));
    assert!(resolved.contains("name = \"small-gap\""));
    let spec = phaseswarm_scenario::load_spec(&out.join("scenario.resolved.toml")).unwrap();
    assert!(spec.resolve().is_ok());
}

#[test]
fn run_without_trajectories_skips_trajectories_csv() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    ok(
        tmp.path(),
        &["run", p(&small()), "--no-trajectories", "--out", p(&out)],
    );
    assert_eq!(
        files_in(&out),
        ["scenario.resolved.toml", "series.csv", "summary.json"]
    );
    assert_eq!(
        Csv::read(&out.join("series.csv")).rows.len(),
        SMALL_STEPS / SMALL_EVERY + 1
    );
}

#[test]
fn run_without_a_scenario_uses_the_builtin_narrow_passage() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    // Relative --out: resolved against the working directory.
    ok(tmp.path(), &["run", "--no-trajectories", "--out", "out"]);
    let s = summary(&out);
    assert_eq!(s["scenario"], "narrow-passage");
    assert_eq!(s["method"], "cbf-cos");
    assert_eq!(s["robots"], 20);
    assert_eq!(s["steps"], 10_000);
    assert_eq!(
        Csv::read(&out.join("series.csv")).rows.len(),
        10_000 / 10 + 1
    );
    // ... which is the shipped file.
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/narrow-passage.toml");
    let out2 = tmp.path().join("out2");
    ok(
        tmp.path(),
        &["run", p(&shipped), "--no-trajectories", "--out", p(&out2)],
    );
    assert_eq!(
        read_bytes(&out.join("series.csv")),
        read_bytes(&out2.join("series.csv"))
    );
}

#[test]
fn run_into_a_directory_of_another_run_is_refused_and_force_replaces_it() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    ok(
        tmp.path(),
        &["run", p(&small()), "--method", "cbf", "--out", p(&out)],
    );
    let before = read_bytes(&out.join("series.csv"));
    // Another scenario (method) into the same directory: refused, nothing touched.
    bad(
        tmp.path(),
        &["run", p(&small()), "--method", "forces", "--out", p(&out)],
        &["holds the output of another `phaseswarm run`", "--force"],
    );
    assert_eq!(summary(&out)["method"], "cbf");
    assert_eq!(read_bytes(&out.join("series.csv")), before);
    // --force replaces it whole: the files equal a fresh run's.
    ok(
        tmp.path(),
        &[
            "run",
            p(&small()),
            "--method",
            "forces",
            "--force",
            "--out",
            p(&out),
        ],
    );
    assert_eq!(summary(&out)["method"], "forces");
    let fresh = tmp.path().join("fresh");
    ok(
        tmp.path(),
        &["run", p(&small()), "--method", "forces", "--out", p(&fresh)],
    );
    for f in ["series.csv", "trajectories.csv", "scenario.resolved.toml"] {
        assert_eq!(read_bytes(&out.join(f)), read_bytes(&fresh.join(f)), "{f}");
    }
    assert_no_partial_files(&out);
}

#[test]
fn rerunning_the_same_run_replaces_its_directory_whole() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    ok(
        tmp.path(),
        &["run", p(&small()), "--method", "cbf", "--out", p(&out)],
    );
    fs::write(out.join("animation.gif"), "stale").unwrap();
    // The same scenario again: its own directory, replaced whole (the stale file is gone) and
    // said so.
    let o = ok(
        tmp.path(),
        &[
            "run",
            p(&small()),
            "--method",
            "cbf",
            "--no-trajectories",
            "--out",
            p(&out),
        ],
    );
    assert_eq!(o.claimed, Claimed::ReplacedOwn);
    let note = o.claimed.note(&out, "run").unwrap();
    assert!(note.contains("replacing the earlier output"), "{note}");
    assert_eq!(
        files_in(&out),
        ["scenario.resolved.toml", "series.csv", "summary.json"]
    );
}

#[test]
fn run_into_a_directory_of_other_files_is_refused_and_left_alone() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("mine");
    fs::create_dir_all(&out).unwrap();
    fs::write(out.join("notes.txt"), "keep me").unwrap();
    bad(
        tmp.path(),
        &["run", p(&small()), "--out", p(&out)],
        &["already holds files", "`notes.txt`", "--force"],
    );
    assert_eq!(read(&out.join("notes.txt")), "keep me");
    assert_eq!(files_in(&out), ["notes.txt"]);
}

#[test]
fn trajectories_above_the_budget_are_thinned_with_a_note() {
    let tmp = TempDir::new().unwrap();
    let full = tmp.path().join("full");
    ok(tmp.path(), &["run", p(&small()), "--out", p(&full)]);
    let all = Csv::read(&full.join("trajectories.csv")).rows.len();
    // Budget 0 MB: every frame is over it, so only the first frame is kept.
    let thin = tmp.path().join("thin");
    let o = ok(
        tmp.path(),
        &[
            "run",
            p(&small()),
            "--trajectory-budget",
            "0",
            "--out",
            p(&thin),
        ],
    );
    let tp = o.prepared.trajectories;
    assert!(tp.stride > 1 && tp.full_bytes > tp.budget, "{tp:?}");
    let kept = Csv::read(&thin.join("trajectories.csv")).rows.len();
    let robots = Csv::read(&full.join("trajectories.csv"))
        .rows
        .iter()
        .filter(|r| r[0] == "0")
        .count();
    assert_eq!(kept, robots, "one frame of {robots} robots expected");
    assert!(kept < all);
    // series.csv is not thinned.
    assert_eq!(
        read_bytes(&thin.join("series.csv")),
        read_bytes(&full.join("series.csv"))
    );
    // --trajectories keeps every frame whatever the budget.
    let every = tmp.path().join("every");
    ok(
        tmp.path(),
        &[
            "run",
            p(&small()),
            "--trajectory-budget",
            "0",
            "--trajectories",
            "--out",
            p(&every),
        ],
    );
    assert_eq!(Csv::read(&every.join("trajectories.csv")).rows.len(), all);
    // A budget that fits keeps every frame, no note.
    let fits = tmp.path().join("fits");
    let o = ok(tmp.path(), &["run", p(&small()), "--out", p(&fits)]);
    assert_eq!(o.prepared.trajectories.stride, 1);
    assert!(o.prepared.trajectories.full_bytes <= o.prepared.trajectories.budget);
    assert_eq!(Csv::read(&fits.join("trajectories.csv")).rows.len(), all);
}

// ---------------------------------------------------------------------------------------------
// run: options
// ---------------------------------------------------------------------------------------------

#[test]
fn set_overrides_show_in_summary_and_resolved_file() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    ok(
        tmp.path(),
        &[
            "run",
            p(&small()),
            "--set",
            "gamma=2",
            "--set",
            "c=0.5",
            "--out",
            p(&out),
        ],
    );
    let s = summary(&out);
    assert_eq!(num(&s["params"], "gamma"), 2.0);
    assert_eq!(num(&s["params"], "c"), 0.5);
    assert_eq!(
        num(&s["params"], "r_s"),
        0.8,
        "other parameters keep their defaults"
    );
    let resolved = read(&out.join("scenario.resolved.toml"));
    assert!(
        resolved.lines().any(|l| l.starts_with("gamma = 2.0")),
        "{resolved}"
    );
    assert!(
        resolved.lines().any(|l| l.starts_with("c = 0.5")),
        "{resolved}"
    );
    // The override changes the run.
    let plain = tmp.path().join("plain");
    ok(tmp.path(), &["run", p(&small()), "--out", p(&plain)]);
    assert_ne!(
        read_bytes(&out.join("series.csv")),
        read_bytes(&plain.join("series.csv"))
    );
}

#[test]
fn method_flag_shows_in_summary() {
    let tmp = TempDir::new().unwrap();
    for m in ["forces", "cbf", "cbf-cos", "cbf-perturb"] {
        let out = tmp.path().join(m);
        let ran = ok(
            tmp.path(),
            &["run", p(&small()), "--method", m, "--out", p(&out)],
        );
        assert_eq!((ran.summary.method.as_str(), ran.summary.seed), (m, 0));
        assert_eq!(summary(&out)["method"], m);
        assert!(read(&out.join("scenario.resolved.toml")).contains(&format!("method = \"{m}\"")));
    }
    // Without CBF nothing keeps r_s; with it, the pair distance never goes below r_s.
    assert!(num(&summary(&tmp.path().join("cbf")), "min_pair_distance") >= 0.8 - 1e-9);
}

#[test]
fn seed_and_jitter_flags_show_in_summary() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    ok(
        tmp.path(),
        &[
            "run",
            p(&small()),
            "--seed",
            "42",
            "--jitter",
            "0.1",
            "--out",
            p(&out),
        ],
    );
    let s = summary(&out);
    assert_eq!(s["seed"], 42);
    assert_eq!(num(&s, "jitter"), 0.1);
    assert!(read(&out.join("scenario.resolved.toml")).contains("seed = 42"));
}

// ---------------------------------------------------------------------------------------------
// Determinism and reproducibility
// ---------------------------------------------------------------------------------------------

fn assert_same_run(a: &Path, b: &Path) {
    for f in ["series.csv", "trajectories.csv", "scenario.resolved.toml"] {
        assert!(
            read_bytes(&a.join(f)) == read_bytes(&b.join(f)),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
    assert_eq!(summary_without_wall_clock(a), summary_without_wall_clock(b));
}

#[test]
fn same_arguments_give_identical_outputs() {
    let tmp = TempDir::new().unwrap();
    for (name, extra) in [
        ("exact", &[][..]),
        ("jitter", &["--seed", "3", "--jitter", "0.1"][..]),
        // cbf-perturb draws random perturbations from the seed every step.
        (
            "perturb",
            &[
                "--method",
                "cbf-perturb",
                "--seed",
                "5",
                "--jitter",
                "0.05",
                "--set",
                "gamma=3",
            ][..],
        ),
    ] {
        let a = tmp.path().join(format!("{name}-a"));
        let b = tmp.path().join(format!("{name}-b"));
        for dir in [&a, &b] {
            let scene = small();
            let mut args = vec!["run", p(&scene)];
            args.extend_from_slice(extra);
            args.extend_from_slice(&["--out", p(dir)]);
            ok(tmp.path(), &args);
        }
        assert_same_run(&a, &b);
    }
}

#[test]
fn a_different_seed_with_jitter_moves_the_start_positions() {
    let tmp = TempDir::new().unwrap();
    let run = |name: &str, seed: &str, jitter: &str| {
        let out = tmp.path().join(name);
        ok(
            tmp.path(),
            &[
                "run",
                p(&small()),
                "--seed",
                seed,
                "--jitter",
                jitter,
                "--out",
                p(&out),
            ],
        );
        out
    };
    let s1 = run("s1", "1", "0.1");
    let s2 = run("s2", "2", "0.1");
    assert_ne!(resolved_positions(&s1), resolved_positions(&s2));
    assert_ne!(
        read_bytes(&s1.join("series.csv")),
        read_bytes(&s2.join("series.csv"))
    );
    let first_frame =
        |d: &Path| Csv::read(&d.join("trajectories.csv")).rows[..SMALL_ROBOTS].to_vec();
    assert_ne!(first_frame(&s1), first_frame(&s2));
    // Each coordinate moves by at most the jitter.
    let base = run("base", "0", "0");
    for d in [&s1, &s2] {
        for (r0, r) in first_frame(&base).iter().zip(first_frame(d)) {
            for c in [3, 4] {
                let (a, b): (f64, f64) = (r0[c].parse().unwrap(), r[c].parse().unwrap());
                assert!(
                    (a - b).abs() <= 0.1 + 1e-12,
                    "moved by {} > 0.1",
                    (a - b).abs()
                );
            }
        }
    }
    // Without jitter the seed does not move anything (cbf-cos draws nothing else).
    let z1 = run("z1", "1", "0");
    let z2 = run("z2", "2", "0");
    assert_eq!(resolved_positions(&z1), resolved_positions(&z2));
    assert_eq!(resolved_positions(&z1), resolved_positions(&base));
    assert_eq!(
        read_bytes(&z1.join("series.csv")),
        read_bytes(&z2.join("series.csv"))
    );
}

#[test]
fn rerunning_the_resolved_scenario_reproduces_the_run() {
    let tmp = TempDir::new().unwrap();
    for (name, extra) in [
        ("exact", &["--method", "cbf"][..]),
        (
            "jitter",
            &["--seed", "9", "--jitter", "0.1", "--set", "gamma=2"][..],
        ),
        (
            "perturb",
            &["--method", "cbf-perturb", "--seed", "4", "--jitter", "0.08"][..],
        ),
    ] {
        let first = tmp.path().join(format!("{name}-first"));
        let scene = small();
        let mut args = vec!["run", p(&scene)];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", p(&first)]);
        ok(tmp.path(), &args);

        let again = tmp.path().join(format!("{name}-again"));
        let resolved = first.join("scenario.resolved.toml");
        ok(tmp.path(), &["run", p(&resolved), "--out", p(&again)]);
        for f in ["series.csv", "trajectories.csv", "scenario.resolved.toml"] {
            assert!(
                read_bytes(&first.join(f)) == read_bytes(&again.join(f)),
                "{name}: {f} differs on re-run"
            );
        }
        let (a, b) = (summary(&first), summary(&again));
        for key in [
            "method",
            "seed",
            "params",
            "min_pair_distance",
            "min_obstacle_clearance",
            "success_time",
            "steps",
        ] {
            assert_eq!(a[key], b[key], "{name}: summary.{key}");
        }
    }
}

#[test]
fn set_numerics_fast() {
    let tmp = TempDir::new().unwrap();
    let (exact, fast) = (tmp.path().join("exact"), tmp.path().join("fast"));
    ok(tmp.path(), &["run", p(&small()), "--out", p(&exact)]);
    ok(
        tmp.path(),
        &[
            "run",
            p(&small()),
            "--set",
            "numerics=fast",
            "--out",
            p(&fast),
        ],
    );
    assert_eq!(summary(&fast)["numerics"], "fast");
    assert!(summary(&exact).get("numerics").is_none());
    let resolved = read(&fast.join("scenario.resolved.toml"));
    assert!(
        resolved.lines().any(|l| l == "numerics = \"fast\""),
        "{resolved}"
    );
    let trajectory = |dir: &Path| read(&dir.join("trajectories.csv"));
    assert!(trajectory(&fast) != trajectory(&exact), "no bit changed");
}

#[test]
fn set_fault_keys() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    ok(
        tmp.path(),
        &[
            "run",
            p(&small()),
            "--set",
            "faults.input_limit.u_max=1.5",
            "--set",
            "faults.noise.model=uniform",
            "--set",
            "faults.noise.position=0.01",
            "--out",
            p(&out),
        ],
    );
    let s = summary(&out);
    assert!(s["input_limited_count"].as_u64().unwrap() > 0, "{s}");
    let resolved = read(&out.join("scenario.resolved.toml"));
    for line in [
        "[faults.noise]",
        "model = \"uniform\"",
        "position = 0.01",
        "u_max = 1.5",
    ] {
        assert!(resolved.lines().any(|l| l == line), "{line}: {resolved}");
    }
}

/// A scenario whose target or waypoint lies inside an obstacle, or whose target circle covers
/// the field, is valid but warned about (`phaseswarm check` prints the warnings), naming the
/// file, line and key.
#[test]
fn warnings_about_targets_and_waypoints_in_obstacles() {
    let tmp = TempDir::new().unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/narrow-passage.toml");
    let text = fs::read_to_string(&shipped).unwrap();
    let warnings = |path: &Path| {
        let spec = phaseswarm_scenario::load_spec(path).unwrap();
        let s = spec.resolve().unwrap();
        let w: Vec<String> = spec.warnings(&s).iter().map(|e| e.to_string()).collect();
        w.join("\n")
    };
    assert_eq!(warnings(&shipped), "");
    let bad = text
        .replace("point = [12.0, 8.0]", "point = [8.0, 3.0]")
        .replace("[9.5, 8.0], [12.0, 8.0]]", "[8.0, 12.0], [12.0, 8.0]]");
    assert_ne!(bad, text);
    let path = tmp.path().join("bad.toml");
    fs::write(&path, &bad).unwrap();
    let err = warnings(&path);
    let line_of = |needle: &str| 1 + bad.lines().position(|l| l.starts_with(needle)).unwrap();
    assert!(
        err.contains(&format!(
            "bad.toml:{}: target.point: the target (8, 3) is inside obstacle",
            line_of("point =")
        )),
        "{err}"
    );
    assert!(
        err.contains(&format!(
            "bad.toml:{}: leader.waypoints[2]: waypoint 2 (8, 12) is inside obstacle",
            line_of("waypoints =")
        )),
        "{err}"
    );
    let huge = text.replace("radius = 2.0", "radius = 30.0");
    fs::write(&path, &huge).unwrap();
    let err = warnings(&path);
    assert!(
        err.contains("target.radius: the target radius 30 m covers the whole field"),
        "{err}"
    );
}

/// `--robots N --gap W` build the scene a sweep's `robots` and `gap` axes build
/// (`phaseswarm_core::scenes::passage`), `--set leader=…` picks the leader, and bad values are
/// refused before anything is written.
#[test]
fn robots_gap_and_leader_build_the_sweeps_scene() {
    let tmp = TempDir::new().unwrap();
    let ran = ok(
        tmp.path(),
        &[
            "run",
            "--robots",
            "3",
            "--gap",
            "2.0",
            "--set",
            "leader=back",
            "--set",
            "duration=2",
            "--out",
            "r",
        ],
    );
    let mut want = phaseswarm_core::scenes::passage(3, 2.0).unwrap();
    // Of the two rearmost robots, (4, 8) and (4, 7), the one on the path's line.
    want.leader = 1;
    want.duration = 2.0;
    assert_eq!(ran.prepared.resolved, want);
    let big = run_args(
        tmp.path(),
        &[
            "run",
            "--robots",
            "150",
            "--set",
            "duration=0.02",
            "--out",
            "b",
        ],
    )
    .unwrap();
    assert_eq!(big.prepared.resolved, {
        let mut s = phaseswarm_core::scenes::passage(150, 2.5).unwrap();
        s.duration = 0.02;
        s
    });
    bad(
        tmp.path(),
        &["run", "--robots", "0", "--out", "z"],
        &["--robots 0"],
    );
    bad(
        tmp.path(),
        &["run", "--gap", "16", "--out", "z"],
        &["--gap: must be between 0 and 16 m"],
    );
    bad(
        tmp.path(),
        &["run", "--set", "leader=left", "--out", "z"],
        &["--set leader=left: expected front, middle, back"],
    );
    assert!(!tmp.path().join("z").exists());
}
