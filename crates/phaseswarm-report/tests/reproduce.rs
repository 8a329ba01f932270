//! The reproduction of the paper's Section 4 through the library, as `phaseswarm reproduce`
//! runs it ([`phaseswarm_runs::reproduce`] for the runs, [`phaseswarm_report::reproduce`] for
//! the figures, animations and REPORT.md), with one or two seeds per method.

use phaseswarm_report::reproduce::{ReproduceSettings, write_outputs};
use phaseswarm_runs::policy::{Overrides, RunRequest, TrajectoryRequest};
use phaseswarm_runs::{NoProgress, Result};
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tempfile::TempDir;

/// `phaseswarm reproduce --seeds SEEDS --jitter JITTER --out OUT [--force]`.
fn reproduce(seeds: usize, jitter: f64, out: &Path, force: bool) -> Result<()> {
    let st = ReproduceSettings {
        seeds,
        jitter,
        out: out.to_path_buf(),
        force,
    };
    let t0 = Instant::now();
    let (base, jobs) = phaseswarm_runs::reproduce::jobs(seeds, jitter, out)?;
    phaseswarm_runs::outdir::claim(out, "reproduce", &st.marker_inputs(), force)?;
    let done = phaseswarm_runs::reproduce::run(&jobs, jitter, 2, &NoProgress)?;
    write_outputs(&st, &base, &done, t0, t0.elapsed().as_secs_f64())?;
    Ok(())
}

/// The error of `r`, naming every needle.
fn bad<T>(r: Result<T>, needles: &[&str]) {
    let e = match r {
        Ok(_) => panic!("expected an error with {needles:?}"),
        Err(e) => e.to_string(),
    };
    for n in needles {
        assert!(e.contains(n), "the error lacks {n:?}: {e}");
    }
}

/// `phaseswarm run` of `scenario` (the built-in one when `None`) with `method`, and with
/// `seed` and `jitter` when given, into `out`.
fn run(
    scenario: Option<&Path>,
    method: Option<&str>,
    seeded: Option<(u64, f64)>,
    traj: bool,
    out: &Path,
) {
    let req = RunRequest {
        scenario,
        robots: None,
        gap: None,
        overrides: Overrides {
            method,
            seed: seeded.map(|s| s.0),
            jitter: seeded.map(|s| s.1),
            set: &[],
        },
        trajectories: TrajectoryRequest {
            none: !traj,
            all: false,
            budget_mb: 200,
        },
        threads: None,
        out: Some(out.to_path_buf()),
        force: false,
    };
    let prepared = req.prepare().unwrap();
    prepared.claim().unwrap();
    prepared.execute(&NoProgress).unwrap();
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

fn read_bytes(path: &Path) -> Vec<u8> {
    fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&read(&dir.join("summary.json"))).expect("summary.json parses")
}

/// summary.json without its one run-dependent line (`wall_clock_s`).
fn summary_without_wall_clock(dir: &Path) -> String {
    read(&dir.join("summary.json"))
        .lines()
        .filter(|l| !l.contains("\"wall_clock_s\""))
        .collect::<Vec<_>>()
        .join("\n")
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
            "{f} differs"
        );
    }
    assert_eq!(summary_without_wall_clock(a), summary_without_wall_clock(b));
}

/// A CSV file without quoting: header and rows of cells.
struct Csv {
    header: String,
    rows: Vec<Vec<String>>,
}

impl Csv {
    fn read(path: &Path) -> Csv {
        let s = read(path);
        let mut lines = s.lines();
        let header = lines.next().expect("a header").to_string();
        let rows = lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        Csv { header, rows }
    }

    fn col(&self, name: &str) -> usize {
        self.header
            .split(',')
            .position(|h| h == name)
            .expect("column")
    }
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
    reproduce(2, 0.1, &out, false).unwrap();
    assert!(out.join("seeds/cbf/seed-0001/summary.json").is_file());
    // Fewer seeds over it: a different reproduction, refused (nothing touched) ...
    bad(
        reproduce(1, 0.1, &out, false),
        &["another `phaseswarm reproduce`", "--force"],
    );
    assert!(read(&out.join("REPORT.md")).contains("--seeds 2"));
    // ... or replaced whole with --force: no seed 1 is left for REPORT.md to disagree with.
    reproduce(1, 0.1, &out, true).unwrap();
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
    let run_dir = tmp.path().join("run");
    run(None, None, None, false, &run_dir);
    bad(
        reproduce(1, 0.1, &run_dir, false),
        &["`phaseswarm run`, not of `reproduce`"],
    );
}

#[test]
fn reproduce_writes_report_figures_and_runs() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("repro");
    reproduce(1, 0.1, &out, false).unwrap();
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
        run(None, Some(m), None, true, &e);
        assert_same_run(&e, &out.join("exact").join(m));

        let seed_dir = out.join("seeds").join(m).join("seed-0000");
        let s = tmp.path().join(format!("seed-{m}"));
        run(None, Some(m), Some((0, 0.1)), false, &s);
        for f in ["series.csv", "scenario.resolved.toml"] {
            assert!(
                read_bytes(&s.join(f)) == read_bytes(&seed_dir.join(f)),
                "{m} seed 0: {f} differs from run"
            );
        }
        let again = tmp.path().join(format!("again-{m}"));
        run(
            Some(&seed_dir.join("scenario.resolved.toml")),
            None,
            None,
            false,
            &again,
        );
        assert!(
            read_bytes(&again.join("series.csv")) == read_bytes(&seed_dir.join("series.csv")),
            "{m}: re-run differs"
        );
    }
}

#[test]
fn reproduce_with_an_impossible_jitter_leaves_no_output() {
    let tmp = TempDir::new().unwrap();
    for jitter in [1000.0, 5000.0] {
        let out = tmp.path().join(format!("repro-{jitter}"));
        bad(
            reproduce(2, jitter, &out, false),
            &["--jitter", &jitter.to_string(), "no jittered layout"],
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
    if let Err(e) = reproduce(1, 5.0, &out, false) {
        let e = e.to_string();
        assert!(
            e.contains("--jitter") && e.contains("no jittered layout"),
            "{e}"
        );
        return;
    }
    for m in METHODS {
        let resolved = out
            .join("seeds")
            .join(m)
            .join("seed-0000")
            .join("scenario.resolved.toml");
        let spec = phaseswarm_scenario::load_spec(&resolved).unwrap();
        spec.resolve().unwrap();
    }
}

#[test]
fn reproduce_with_zero_seeds_writes_no_nan() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("repro");
    if reproduce(0, 0.1, &out, false).is_err() {
        assert_no_output(&out);
        return;
    }
    let report = read(&out.join("REPORT.md"));
    assert!(
        !report.contains("NaN") && !report.contains("inf m"),
        "REPORT.md shows NaN/inf for zero seeds"
    );
}
