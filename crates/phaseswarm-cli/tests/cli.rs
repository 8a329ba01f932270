//! Integration tests of the `phaseswarm` binary: every test runs the real executable in a fresh
//! temporary directory and checks exit codes, messages and the files it writes. The run
//! directory itself is tested through the library (phaseswarm-runs' tests/run_command.rs).
//!
//! The scene `tests/fixtures/small-gap.toml` (5 robots, a wall with a gap, 25 s) keeps the runs
//! to milliseconds; `reproduce` runs the built-in narrow passage with one seed per method.

use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use tempfile::TempDir;

mod common;
use common::{describe, phaseswarm, text};

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("fixtures")
        .join(name)
}

fn small() -> PathBuf {
    fixture("small-gap.toml")
}

/// Run and require exit code 0; returns stdout.
fn ok(cwd: &Path, args: &[&str]) -> String {
    let out = phaseswarm(cwd, args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "expected success:\n{}",
        describe(args, &out)
    );
    text(&out.stdout)
}

/// Run and require exit code 2, no panic, and a stderr naming each of `needles`; returns stderr.
fn bad(cwd: &Path, args: &[&str], needles: &[&str]) -> String {
    let out = phaseswarm(cwd, args);
    let stderr = text(&out.stderr);
    assert!(
        !stderr.contains("panicked"),
        "the binary panicked:\n{}",
        describe(args, &out)
    );
    assert_eq!(
        out.status.code(),
        Some(2),
        "expected exit code 2:\n{}",
        describe(args, &out)
    );
    for n in needles {
        assert!(
            stderr.contains(n),
            "stderr does not mention {n:?}:\n{}",
            describe(args, &out)
        );
    }
    stderr
}

/// `dir` is absent, or an empty directory.
fn assert_no_output(dir: &Path) {
    if dir.exists() {
        let left: Vec<PathBuf> = walk(dir);
        assert!(
            left.is_empty(),
            "{} was left behind with {left:?}",
            dir.display()
        );
        assert!(dir.is_dir(), "{} was left behind as a file", dir.display());
    }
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
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("summary.{key} is not a number: {}", v[key]))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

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

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

// ---------------------------------------------------------------------------------------------
// check and params
// ---------------------------------------------------------------------------------------------

#[test]
fn check_accepts_good_files() {
    let tmp = TempDir::new().unwrap();
    let out = phaseswarm(tmp.path(), &["check", p(&small())]);
    assert_eq!(out.status.code(), Some(0));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("small-gap.toml: ok"), "stdout: {stdout}");
    assert!(stdout.contains("5 robots"), "stdout: {stdout}");
    assert!(stdout.contains("1250 steps"), "stdout: {stdout}");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/narrow-passage.toml");
    let stdout = ok(tmp.path(), &["check", p(&shipped)]);
    assert!(
        stdout.contains("ok") && stdout.contains("20 robots"),
        "stdout: {stdout}"
    );
    assert!(
        walk(tmp.path()).is_empty(),
        "check wrote files: {:?}",
        walk(tmp.path())
    );
}

#[test]
fn params_lists_the_parameters() {
    let tmp = TempDir::new().unwrap();
    let stdout = ok(tmp.path(), &["params"]);
    for name in ["tc", "gamma", "r_s", "r_so", "kappa", "c", "perturbation"] {
        assert!(
            stdout
                .lines()
                .any(|l| l.split_whitespace().next() == Some(name)),
            "no {name} in:\n{stdout}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Bad input: exit 2, a message naming the problem, no output directory
// ---------------------------------------------------------------------------------------------

/// A copy of the small scene with `from` replaced by `to`, written as `name` in `dir`.
fn variant(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let src = read(&small());
    assert!(src.contains(from), "fixture has no {from:?}");
    let path = dir.join(name);
    fs::write(&path, src.replacen(from, to, 1)).unwrap();
    path
}

/// The 1-based line of the first line of `file` that starts with `prefix`.
fn line_of(file: &Path, prefix: &str) -> usize {
    read(file)
        .lines()
        .position(|l| l.starts_with(prefix))
        .expect("line present")
        + 1
}

/// `run` with `args` (scenario and flags; `--out` added) must fail cleanly.
fn bad_run(tmp: &TempDir, args: &[&str], needles: &[&str]) -> String {
    let out = tmp.path().join("out");
    let mut all = vec!["run"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", p(&out)]);
    let stderr = bad(tmp.path(), &all, needles);
    assert_no_output(&out);
    stderr
}

#[test]
fn bad_missing_scenario_file() {
    let tmp = TempDir::new().unwrap();
    bad_run(
        &tmp,
        &["no-such-scene.toml"],
        &["no-such-scene.toml", "cannot read"],
    );
    bad(
        tmp.path(),
        &["check", "no-such-scene.toml"],
        &["no-such-scene.toml", "cannot read"],
    );
}

#[test]
fn bad_toml_syntax_names_file_and_line() {
    let tmp = TempDir::new().unwrap();
    let f = variant(
        tmp.path(),
        "syntax.toml",
        "cruise_speed = 0.2",
        "cruise_speed = = 0.2",
    );
    let line = line_of(&f, "cruise_speed");
    let at = format!("syntax.toml:{line}:");
    bad_run(&tmp, &[p(&f)], &[&at, "invalid TOML"]);
    bad(tmp.path(), &["check", p(&f)], &[&at, "invalid TOML"]);
}

#[test]
fn bad_unknown_key_names_file_line_and_key() {
    let tmp = TempDir::new().unwrap();
    let f = variant(
        tmp.path(),
        "unknown.toml",
        "cruise_speed = 0.2",
        "cruise_speed = 0.2\ncruise_sped = 0.3",
    );
    let at = format!("unknown.toml:{}:", line_of(&f, "cruise_sped"));
    bad_run(&tmp, &[p(&f)], &[&at, "cruise_sped", "unknown key"]);
    let g = variant(
        tmp.path(),
        "unknown-top.toml",
        "seed = 0",
        "seed = 0\nbogus = 3",
    );
    let at = format!("unknown-top.toml:{}:", line_of(&g, "bogus"));
    bad_run(&tmp, &[p(&g)], &[&at, "bogus", "unknown key"]);
}

#[test]
fn bad_robots_too_close() {
    let tmp = TempDir::new().unwrap();
    let f = variant(tmp.path(), "close.toml", "[2.0, 4.0],", "[2.0, 4.5],");
    let needles = [
        "close.toml:",
        "robots.positions[2]",
        "closer than the safety distance",
        "0.8",
    ];
    bad_run(&tmp, &[p(&f)], &needles);
    let out = phaseswarm(tmp.path(), &["check", p(&f)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        !text(&out.stdout).contains("ok"),
        "check printed ok for a bad file"
    );
    let stderr = text(&out.stderr);
    for n in needles {
        assert!(
            stderr.contains(n),
            "check stderr does not mention {n:?}: {stderr}"
        );
    }
}

#[test]
fn bad_values_in_the_file() {
    let tmp = TempDir::new().unwrap();
    let f = variant(
        tmp.path(),
        "method.toml",
        "method = \"cbf-cos\"",
        "method = \"nope\"",
    );
    let at = format!("method.toml:{}:", line_of(&f, "method"));
    bad(
        tmp.path(),
        &["check", p(&f)],
        &[&at, "method", "nope", "cbf-cos"],
    );
    let f = variant(tmp.path(), "version.toml", "version = 1", "version = 2");
    let at = format!("version.toml:{}:", line_of(&f, "version"));
    bad(tmp.path(), &["check", p(&f)], &[&at, "version", "2"]);
    let f = variant(tmp.path(), "gamma.toml", "[params]", "[params]\ngamma = -3");
    let at = format!("gamma.toml:{}:", line_of(&f, "gamma"));
    bad_run(&tmp, &[p(&f)], &[&at, "params.gamma", "-3"]);
}

#[test]
fn bad_method_flag() {
    let tmp = TempDir::new().unwrap();
    bad_run(
        &tmp,
        &[p(&small()), "--method", "nope"],
        &["--method", "\"nope\"", "forces, cbf, cbf-cos, cbf-perturb"],
    );
}

#[test]
fn bad_set_unknown_parameter() {
    let tmp = TempDir::new().unwrap();
    bad_run(
        &tmp,
        &[p(&small()), "--set", "nope=1"],
        &["--set nope=1", "unknown parameter", "nope", "gamma"],
    );
}

#[test]
fn bad_set_out_of_range() {
    let tmp = TempDir::new().unwrap();
    bad_run(
        &tmp,
        &[p(&small()), "--set", "gamma=-1"],
        &["--set gamma=-1", "gamma", "-1", "> 0"],
    );
    bad_run(
        &tmp,
        &[p(&small()), "--set", "gamma=inf"],
        &["--set gamma=inf", "gamma"],
    );
    // Each value in range, but r_s must stay below r_v.
    bad_run(&tmp, &[p(&small()), "--set", "r_s=2"], &["r_s", "r_v"]);
}

/// `--set numerics=fast`: the summary and the resolved scenario say so, the trajectory differs
/// from the default's.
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
fn bad_set_numerics() {
    let tmp = TempDir::new().unwrap();
    let needles = [
        "--set numerics=quick",
        "unknown numerics \"quick\"",
        "exact, fast",
    ];
    bad_run(&tmp, &[p(&small()), "--set", "numerics=quick"], &needles);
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
    let tmp = TempDir::new().unwrap();
    bad_run(
        &tmp,
        &[p(&small()), "--set", "faults.noise.model=pink"],
        &[
            "--set faults.noise.model=pink",
            "\"none\", \"uniform\" or \"gaussian\"",
        ],
    );
    bad_run(
        &tmp,
        &[p(&small()), "--set", "faults.noise.loud=1"],
        &["unknown fault key", "faults.noise.position"],
    );
}

#[test]
fn bad_set_without_value() {
    let tmp = TempDir::new().unwrap();
    bad_run(
        &tmp,
        &[p(&small()), "--set", "gamma"],
        &["--set gamma", "NAME=VALUE"],
    );
    bad_run(
        &tmp,
        &[p(&small()), "--set", "gamma=abc"],
        &["--set gamma=abc", "abc", "not a number"],
    );
}

#[test]
fn bad_jitter_negative() {
    let tmp = TempDir::new().unwrap();
    bad_run(
        &tmp,
        &[p(&small()), "--jitter=-1"],
        &["--jitter", "-1", ">= 0"],
    );
    bad_run(
        &tmp,
        &[p(&small()), "--jitter", "nan"],
        &["--jitter", "NaN"],
    );
    bad_run(
        &tmp,
        &[p(&small()), "--jitter", "inf"],
        &["--jitter", "inf"],
    );
    // The spelling with a space is a clap usage error (still exit 2, nothing written).
    bad_run(&tmp, &[p(&small()), "--jitter", "-1"], &["-1"]);
}

#[test]

fn bad_jitter_negative_with_space_names_the_flag() {
    let tmp = TempDir::new().unwrap();
    bad_run(&tmp, &[p(&small()), "--jitter", "-1"], &["--jitter", "-1"]);
}

#[test]
fn bad_jitter_too_large_for_the_layout() {
    let tmp = TempDir::new().unwrap();
    bad_run(
        &tmp,
        &[p(&small()), "--jitter", "1000"],
        &["--jitter 1000", "no jittered layout"],
    );
}

#[test]
fn bad_seed_is_a_usage_error() {
    let tmp = TempDir::new().unwrap();
    bad_run(&tmp, &[p(&small()), "--seed", "abc"], &["--seed", "abc"]);
    bad_run(
        &tmp,
        &[p(&small()), "--seed", "18446744073709551616"],
        &["--seed", "too large"],
    );
}

#[test]
fn bad_usage_errors_exit_2() {
    let tmp = TempDir::new().unwrap();
    // No --out.
    // Without --out, `run` writes out/run/NAME-METHOD-SEED under the working directory, and
    // replaces it when run again (its own output).
    let own = TempDir::new().unwrap();
    for _ in 0..2 {
        let stdout = ok(own.path(), &["run", p(&small()), "--seed", "3"]);
        assert!(
            stdout.contains("wrote out/run/small-gap-cbf-cos-3 "),
            "{stdout}"
        );
    }
    assert!(
        own.path()
            .join("out/run/small-gap-cbf-cos-3/summary.json")
            .exists()
    );
    bad(tmp.path(), &["frobnicate"], &["frobnicate"]);
    bad(tmp.path(), &["check"], &["SCENARIO"]);
    bad(
        tmp.path(),
        &["run", p(&small()), "--out", "out", "--bogus"],
        &["--bogus"],
    );
    assert_no_output(&tmp.path().join("out"));
}

#[test]
fn force_never_removes_the_working_directory() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("mine");
    fs::create_dir_all(&out).unwrap();
    fs::write(out.join("notes.txt"), "keep me").unwrap();
    bad(
        &out,
        &["run", p(&small()), "--force", "--out", "."],
        &["refusing to remove"],
    );
    assert_eq!(read(&out.join("notes.txt")), "keep me");
}

#[test]
fn bad_output_directory() {
    let tmp = TempDir::new().unwrap();
    let file = tmp.path().join("a-file");
    fs::write(&file, "x").unwrap();
    bad(
        tmp.path(),
        &["run", p(&small()), "--out", p(&file.join("sub"))],
        &["cannot create output directory", "a-file"],
    );
    bad(
        tmp.path(),
        &["run", p(&small()), "--out", p(&file)],
        &["cannot create output directory", "a-file"],
    );
    assert_eq!(read(&file), "x");
}

// ---------------------------------------------------------------------------------------------
// reproduce
// ---------------------------------------------------------------------------------------------

const FIGURES: [&str; 7] = [
    "fig6_min_distance",
    "fig7_snapshots_cbf",
    "fig8_snapshots_cbf_cos",
    "fig9_center_distance",
    "fig9_seeds_center_distance",
    "seeds_rates",
    "seeds_min_pair_distance",
];
const METHODS: [&str; 3] = ["forces", "cbf", "cbf-cos"];

#[test]
fn reproduce_never_leaves_stale_seeds() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("repro");
    ok(tmp.path(), &["reproduce", "--seeds", "2", "--out", p(&out)]);
    assert!(out.join("seeds/cbf/seed-0001/summary.json").is_file());
    // Fewer seeds over it: a different reproduction, refused (nothing touched) ...
    bad(
        tmp.path(),
        &["reproduce", "--seeds", "1", "--out", p(&out)],
        &["another `phaseswarm reproduce`", "--force"],
    );
    assert!(read(&out.join("REPORT.md")).contains("--seeds 2"));
    // ... or replaced whole with --force: no seed 1 is left for REPORT.md to disagree with.
    ok(
        tmp.path(),
        &["reproduce", "--seeds", "1", "--force", "--out", p(&out)],
    );
    assert!(read(&out.join("REPORT.md")).contains("--seeds 1"));
    for m in METHODS {
        let seeds: Vec<String> = fs::read_dir(out.join("seeds").join(m))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(seeds, ["seed-0000"], "{m}");
    }
    assert_eq!(Csv::read(&out.join("runs.csv")).rows.len(), 6);
    // A run directory is not a reproduction.
    let run = tmp.path().join("run");
    ok(tmp.path(), &["run", p(&small()), "--out", p(&run)]);
    bad(
        tmp.path(),
        &["reproduce", "--seeds", "1", "--out", p(&run)],
        &["`phaseswarm run`, not of `reproduce`"],
    );
}

#[test]
fn reproduce_writes_report_figures_and_runs() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("repro");
    ok(tmp.path(), &["reproduce", "--seeds", "1", "--out", p(&out)]);
    // Figures (PNG + SVG) and the animations (GIF) were written, and nothing temporary is left.
    let images = assert_no_partial_files(&out);
    assert!(
        images >= 2 * FIGURES.len() + 4,
        "only {images} figures and GIFs"
    );
    assert!(
        out.join("exact")
            .join("cbf")
            .join("animation.gif")
            .is_file()
    );

    let report = read(&out.join("REPORT.md"));
    for needle in [
        "## The paper's claims",
        "## Exact scene",
        "## Figures",
        "--seeds 1 --jitter 0.1",
        "Symmetry 13(3):478",
        "doi:",
        "r_s − 1e-6 m",
        "**Terms.**",
        "share one colour scale",
    ] {
        assert!(report.contains(needle), "REPORT.md lacks {needle:?}");
    }
    for f in FIGURES {
        let png = read_bytes(&out.join("figures").join(format!("{f}.png")));
        assert!(
            png.starts_with(b"\x89PNG\r\n\x1a\n"),
            "{f}.png is not a PNG"
        );
        let svg = read(&out.join("figures").join(format!("{f}.svg")));
        assert!(svg.contains("<svg"), "{f}.svg is not an SVG");
        assert!(
            report.contains(&format!("figures/{f}.png")),
            "REPORT.md does not show {f}"
        );
    }

    let runs = Csv::read(&out.join("runs.csv"));
    assert!(
        runs.header.starts_with("method,seed,dir,min_pair_distance"),
        "{}",
        runs.header
    );
    assert_eq!(runs.rows.len(), 6);
    let (mc, sc, dc) = (runs.col("method"), runs.col("seed"), runs.col("dir"));
    let exact: Vec<&str> = runs
        .rows
        .iter()
        .filter(|r| r[sc] == "exact")
        .map(|r| r[mc].as_str())
        .collect();
    let seeded: Vec<&str> = runs
        .rows
        .iter()
        .filter(|r| r[sc] == "0")
        .map(|r| r[mc].as_str())
        .collect();
    let (mut exact_sorted, mut seeded_sorted) = (exact.clone(), seeded.clone());
    exact_sorted.sort_unstable();
    seeded_sorted.sort_unstable();
    let mut want = METHODS.to_vec();
    want.sort_unstable();
    assert_eq!(exact_sorted, want, "exact rows");
    assert_eq!(seeded_sorted, want, "seed rows");

    // Each row's directory exists; its summary matches the row.
    for r in &runs.rows {
        let dir = out.join(&r[dc]);
        let s = summary(&dir);
        assert_eq!(s["method"], r[mc].as_str());
        let v: f64 = r[runs.col("min_pair_distance")].parse().unwrap();
        assert!(
            close(v, num(&s, "min_pair_distance")),
            "{}: runs.csv and summary.json differ",
            r[dc]
        );
        // Trajectories (and the animation and viewer made from them) for the exact runs, and
        // for seed 0 of cbf and cbf-cos.
        let animated = r[mc] != "forces" && (r[sc] == "exact" || r[sc] == "0");
        assert_eq!(
            dir.join("trajectories.csv").exists(),
            r[sc] == "exact" || animated,
            "{}",
            r[dc]
        );
        assert_eq!(dir.join("animation.gif").exists(), animated, "{}", r[dc]);
        assert_eq!(dir.join("viewer.html").exists(), animated, "{}", r[dc]);
    }

    // The exact runs are `run --method M` on the built-in scene; the seed runs are
    // `run --method M --seed 0 --jitter 0.1`; a seed run's resolved file re-runs identically.
    for m in METHODS {
        let e = tmp.path().join(format!("exact-{m}"));
        ok(tmp.path(), &["run", "--method", m, "--out", p(&e)]);
        assert_same_run(&e, &out.join("exact").join(m));

        let seed_dir = out.join("seeds").join(m).join("seed-0000");
        let s = tmp.path().join(format!("seed-{m}"));
        ok(
            tmp.path(),
            &[
                "run",
                "--method",
                m,
                "--seed",
                "0",
                "--jitter",
                "0.1",
                "--no-trajectories",
                "--out",
                p(&s),
            ],
        );
        for f in ["series.csv", "scenario.resolved.toml"] {
            assert!(
                read_bytes(&s.join(f)) == read_bytes(&seed_dir.join(f)),
                "{m} seed 0: {f} differs from run"
            );
        }
        let again = tmp.path().join(format!("again-{m}"));
        ok(
            tmp.path(),
            &[
                "run",
                p(&seed_dir.join("scenario.resolved.toml")),
                "--no-trajectories",
                "--out",
                p(&again),
            ],
        );
        assert!(
            read_bytes(&again.join("series.csv")) == read_bytes(&seed_dir.join("series.csv")),
            "{m}: re-run differs"
        );
    }
}

#[test]
fn reproduce_rejects_a_negative_jitter() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("repro");
    bad(
        tmp.path(),
        &["reproduce", "--seeds", "1", "--jitter=-1", "--out", p(&out)],
        &["--jitter", "-1"],
    );
    assert_no_output(&out);
    bad(
        tmp.path(),
        &["reproduce", "--seeds", "x", "--out", p(&out)],
        &["--seeds", "x"],
    );
    assert_no_output(&out);
}

#[test]

fn reproduce_with_an_impossible_jitter_leaves_no_output() {
    let tmp = TempDir::new().unwrap();
    for jitter in ["1000", "5000"] {
        let out = tmp.path().join(format!("repro-{jitter}"));
        bad(
            tmp.path(),
            &[
                "reproduce",
                "--seeds",
                "2",
                "--jitter",
                jitter,
                "--out",
                p(&out),
            ],
            &["--jitter", jitter, "no jittered layout"],
        );
        assert_no_output(&out);
    }
}

#[test]
fn reproduce_seed_runs_are_valid_scenarios_for_any_accepted_jitter() {
    // A large jitter must either be rejected (exit 2) or give seed runs that `check` accepts:
    // REPORT.md tells the reader to re-run them with `phaseswarm run`.
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("repro");
    let res = phaseswarm(
        tmp.path(),
        &[
            "reproduce",
            "--seeds",
            "1",
            "--jitter",
            "5",
            "--out",
            p(&out),
        ],
    );
    let stderr = text(&res.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    if res.status.code() == Some(2) {
        assert!(
            stderr.contains("--jitter") && stderr.contains("no jittered layout"),
            "{stderr}"
        );
        return;
    }
    assert_eq!(res.status.code(), Some(0), "{stderr}");
    for m in METHODS {
        let resolved = out
            .join("seeds")
            .join(m)
            .join("seed-0000")
            .join("scenario.resolved.toml");
        ok(tmp.path(), &["check", p(&resolved)]);
    }
}

#[test]

fn reproduce_with_zero_seeds_writes_no_nan() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("repro");
    let res = phaseswarm(tmp.path(), &["reproduce", "--seeds", "0", "--out", p(&out)]);
    if res.status.code() == Some(2) {
        assert_no_output(&out);
        return;
    }
    let report = read(&out.join("REPORT.md"));
    assert!(
        !report.contains("NaN") && !report.contains("inf m"),
        "REPORT.md shows NaN/inf for zero seeds"
    );
}

/// A reader that closes the pipe early (`phaseswarm params | head -1`) ends the program quietly:
/// exit 0, no panic message — as a Unix tool killed by SIGPIPE, not a crash.
#[test]
fn closed_stdout_is_not_a_panic() {
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_phaseswarm"))
        .arg("params")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end before the program writes its table (dozens of lines).
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "stderr: {err}");
    assert_eq!(out.status.code(), Some(0), "stderr: {err}");
}

/// `check` accepts a scenario whose target or waypoint lies inside an obstacle, or whose target
/// circle covers the field, but warns on standard error, naming the file, line and key.
#[test]
fn check_warns_about_targets_and_waypoints_in_obstacles() {
    use common::{ok, s};
    let tmp = TempDir::new().unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/narrow-passage.toml");
    let text = std::fs::read_to_string(shipped).unwrap();
    let clean = ok(
        tmp.path(),
        &[
            "check",
            s(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/narrow-passage.toml")),
        ],
    );
    assert!(
        !text_of(&clean.stderr).contains("warning"),
        "{}",
        text_of(&clean.stderr)
    );
    let bad = text
        .replace("point = [12.0, 8.0]", "point = [8.0, 3.0]")
        .replace("[9.5, 8.0], [12.0, 8.0]]", "[8.0, 12.0], [12.0, 8.0]]");
    assert_ne!(bad, text);
    let path = tmp.path().join("bad.toml");
    std::fs::write(&path, &bad).unwrap();
    let out = ok(tmp.path(), &["check", s(&path)]);
    let err = text_of(&out.stderr);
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
    std::fs::write(&path, &huge).unwrap();
    let err = text_of(&ok(tmp.path(), &["check", s(&path)]).stderr);
    assert!(
        err.contains("target.radius: the target radius 30 m covers the whole field"),
        "{err}"
    );
}

fn text_of(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}
