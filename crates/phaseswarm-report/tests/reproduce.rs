//! The reproduction of the paper's Section 4 through the library, as `phaseswarm reproduce`
//! runs it ([`phaseswarm_runs::reproduce`] for the runs, [`phaseswarm_report::reproduce`] for
//! the figures, animations and REPORT.md), with one or two seeds per method.

use phaseswarm_report::reproduce::ReproduceSettings;
use phaseswarm_runs::{NoProgress, Result};
use phaseswarm_testkit::csv::Csv;
use phaseswarm_testkit::run::ok;
use phaseswarm_testkit::run_dir::{assert_same_run, close, num, summary};
use phaseswarm_testkit::{
    assert_no_output, assert_no_partial_files, err_naming, read, read_bytes, s as p,
};
use std::fs;
use std::path::Path;
use tempfile::TempDir;

/// `phaseswarm reproduce --seeds SEEDS --jitter JITTER --out OUT [--force]` (2 threads).
fn reproduce(seeds: usize, jitter: f64, out: &Path, force: bool) -> Result<()> {
    let st = ReproduceSettings {
        seeds,
        jitter,
        out: out.to_path_buf(),
        force,
    };
    st.prepare()?.run(2, &NoProgress).map(|_| ())
}

/// The error of `r`, naming every needle.
fn bad<T>(r: Result<T>, needles: &[&str]) {
    err_naming(r, needles);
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
    ok(
        tmp.path(),
        &["run", "--no-trajectories", "--out", p(&run_dir)],
    );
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
        ok(tmp.path(), &["run", "--method", m, "--out", p(&e)]);
        assert_same_run(&e, &out.join("exact").join(m));

        let seed_dir = out.join("seeds").join(m).join("seed-0000");
        let s = tmp.path().join(format!("seed-{m}"));
        let seeded = [
            "--method",
            m,
            "--seed",
            "0",
            "--jitter",
            "0.1",
            "--no-trajectories",
        ];
        ok(
            tmp.path(),
            &[&["run"][..], &seeded, &["--out", p(&s)]].concat(),
        );
        for f in ["series.csv", "scenario.resolved.toml"] {
            assert!(
                read_bytes(&s.join(f)) == read_bytes(&seed_dir.join(f)),
                "{m} seed 0: {f} differs from run"
            );
        }
        let again = tmp.path().join(format!("again-{m}"));
        let resolved = seed_dir.join("scenario.resolved.toml");
        let again_args = ["run", p(&resolved), "--no-trajectories", "--out", p(&again)];
        ok(tmp.path(), &again_args);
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
