//! Integration tests of `phaseswarm tune`: the real binary in temporary directories, on the
//! one-robot corridor of `tests/fixtures/tune/corridor.toml`, where the time to target is known
//! in closed form (9/v + m/k_d s at cruise speed v, when that is within the duration).

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tempfile::TempDir;

mod common;
use common::{describe, fixture_in, ok, phaseswarm, read, rows as csv_rows, s, text};

fn fixture(name: &str) -> PathBuf {
    fixture_in("tune", name)
}

fn f(row: &HashMap<String, String>, k: &str) -> f64 {
    row[k]
        .parse()
        .unwrap_or_else(|_| panic!("{k} = {:?}", row[k]))
}

/// Time to target at cruise speed `v` in the corridor: 9 m at v, plus the lag m/k_d = 0.05 s of
/// Eq. 1 behind a constant velocity command; the 20 s duration when that is later.
fn corridor_time(v: f64) -> f64 {
    let t = 9.0 / v + 0.05;
    if t < 20.0 { t } else { 20.0 }
}

#[test]
fn a_tune_finds_the_known_optimum_and_best_toml_runs() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("t");
    let stdout = text(
        &ok(
            tmp.path(),
            &[
                "tune",
                s(&fixture("corridor-time.toml")),
                "--out",
                s(&out),
                "--jobs",
                "2",
            ],
        )
        .stdout,
    );
    for f in [
        "tune.csv",
        "best.toml",
        "TUNE.md",
        "tune.resolved.toml",
        "plots/convergence.png",
        "plots/convergence.svg",
    ] {
        assert!(out.join(f).exists(), "{f}\n{stdout}");
    }
    let rows = csv_rows(&out.join("tune.csv"));
    let training: Vec<_> = rows.iter().filter(|r| r["phase"] == "training").collect();
    assert_eq!(training.len(), 48, "24 evaluations per optimizer");
    // Every evaluation agrees with the closed form (to one control period and rounding).
    for r in &rows {
        let v = f(r, "cruise_speed");
        assert!((0.1..=1.0).contains(&v), "{v}");
        let t = f(r, "objective");
        let want = corridor_time(v);
        if (want - 20.0).abs() > 0.1 {
            assert!(
                (t - want).abs() <= 0.03,
                "v = {v}: time {t}, expected {want}"
            );
            assert_eq!(r["success_rate"], "1", "{r:?}");
        } else if 9.0 / v + 0.05 > 20.1 {
            assert_eq!(t, 20.0, "v = {v}");
            assert_eq!(r["success_rate"], "0", "{r:?}");
        }
    }
    // Best so far is the running minimum.
    let mut best = f64::INFINITY;
    for r in training.iter().filter(|r| r["optimizer"] == "cma-es") {
        best = best.min(f(r, "objective"));
        assert_eq!(f(r, "best_so_far"), best);
    }
    // The optimum is the upper bound, v = 1 m/s: 9.05 s.
    let held: Vec<_> = rows.iter().filter(|r| r["phase"] == "held-out").collect();
    assert_eq!(held.len(), 3);
    assert_eq!(held[0]["optimizer"], "base");
    assert_eq!(f(held[0], "cruise_speed"), 0.2);
    assert_eq!(f(held[0], "objective"), 20.0);
    let chosen = held[1];
    assert_eq!(chosen["optimizer"], "cma-es");
    let v = f(chosen, "cruise_speed");
    assert!(
        v > 0.97,
        "chosen cruise speed {v}, the optimum is 1.0\n{stdout}"
    );
    assert!(f(chosen, "objective") < 9.4, "{chosen:?}");
    // best.toml is a scenario file with the chosen value; a layout of it runs and reaches the
    // target at the time the tune measured.
    let best = read(&out.join("best.toml"));
    assert!(
        best.contains(&format!("cruise_speed = {v:?}"))
            || best.contains(&format!("cruise_speed = {v}")),
        "{best}"
    );
    let run = tmp.path().join("run");
    ok(
        tmp.path(),
        &[
            "run",
            s(&out.join("best.toml")),
            "--seed",
            "1000",
            "--out",
            s(&run),
        ],
    );
    let summary: serde_json::Value =
        serde_json::from_str(&read(&run.join("summary.json"))).unwrap();
    let t = summary["success_time"]
        .as_f64()
        .expect("reaches the target");
    assert!(
        (t - f(chosen, "objective")).abs() < 1e-9,
        "{t} vs {chosen:?}"
    );
    assert!((t - corridor_time(v)).abs() <= 0.03);
    let report = read(&out.join("TUNE.md"));
    for needle in [
        "## Held-out result",
        "## Chosen values",
        "| `cruise_speed` | 0.2 |",
        "plots/convergence.png",
    ] {
        assert!(report.contains(needle), "{needle}\n{report}");
    }
    // Deterministic: the same tune again gives the same files.
    let again = tmp.path().join("again");
    ok(
        tmp.path(),
        &[
            "tune",
            s(&fixture("corridor-time.toml")),
            "--out",
            s(&again),
            "--jobs",
            "1",
        ],
    );
    for f in ["tune.csv", "best.toml", "TUNE.md"] {
        assert_eq!(read(&out.join(f)), read(&again.join(f)), "{f}");
    }
}

/// Complete data rows of every `runs.csv` under `dir`.
fn done_runs(dir: &Path) -> usize {
    let mut n = 0;
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            n += done_runs(&p);
        } else if p.file_name().is_some_and(|f| f == "runs.csv") {
            let t = fs::read_to_string(&p).unwrap_or_default();
            n += t.matches('\n').count().saturating_sub(1);
        }
    }
    n
}

/// `(total, now)` from the summary line: "… N runs (M now in …".
fn run_counts(stdout: &str) -> (usize, usize) {
    let line = stdout
        .lines()
        .find(|l| l.contains(" runs (") && l.contains(" now in "))
        .unwrap_or_else(|| panic!("no summary line in\n{stdout}"));
    let before = line.split(" runs (").next().unwrap();
    let total = before.rsplit(' ').next().unwrap().parse().unwrap();
    let now = line
        .split(" runs (")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    (total, now)
}

#[test]
fn an_interrupted_or_extended_tune_resumes_to_the_same_result() {
    let tmp = TempDir::new().unwrap();
    let file = fixture("corridor-long.toml");
    let full = tmp.path().join("full");
    let out = ok(
        tmp.path(),
        &["tune", s(&file), "--out", s(&full), "--jobs", "2"],
    );
    let (total, now) = run_counts(&text(&out.stdout));
    assert_eq!(total, now);
    // 24 evaluations × 8 layouts × 2 optimizers, 2 × 2 re-evaluations × 4, 3 × 6 held out.
    assert_eq!(total, 24 * 8 * 2 + 2 * 2 * 4 + 3 * 6);
    // Kill a tune mid-way (SIGKILL: nothing gets to clean up), then resume.
    let cut = tmp.path().join("cut");
    let mut child = Command::new(env!("CARGO_BIN_EXE_phaseswarm"))
        .args(["tune", s(&file), "--out", s(&cut), "--jobs", "2"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while done_runs(&cut) < 60 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(1));
    }
    let still_running = child.try_wait().unwrap().is_none();
    child.kill().unwrap();
    child.wait().unwrap();
    let before = done_runs(&cut);
    assert!(
        still_running && before < total,
        "the tune was not interrupted mid-way ({before} of {total} runs)"
    );
    assert!(!cut.join("tune.csv").exists());
    let out = ok(
        tmp.path(),
        &["tune", s(&file), "--out", s(&cut), "--jobs", "2"],
    );
    let (t, now) = run_counts(&text(&out.stdout));
    assert_eq!(t, total);
    // Nothing run twice: the resumed tune ran exactly the runs not recorded before.
    assert_eq!(
        now,
        total - before,
        "{before} runs were recorded before the resume"
    );
    assert_eq!(done_runs(&cut), total);
    for f in ["tune.csv", "best.toml", "TUNE.md", "tune.resolved.toml"] {
        assert_eq!(read(&full.join(f)), read(&cut.join(f)), "{f}");
    }
    // A smaller budget, then the full one into the same directory: the search is extended.
    let ext = tmp.path().join("ext");
    ok(
        tmp.path(),
        &["tune", s(&file), "--out", s(&ext), "--budget", "10"],
    );
    let out = ok(tmp.path(), &["tune", s(&file), "--out", s(&ext)]);
    let (_, now) = run_counts(&text(&out.stdout));
    assert!(now < total, "{now}");
    let mine = csv_rows(&ext.join("tune.csv"));
    let theirs = csv_rows(&full.join("tune.csv"));
    let training = |rows: &[HashMap<String, String>]| -> Vec<HashMap<String, String>> {
        rows.iter()
            .filter(|r| r["phase"] == "training")
            .cloned()
            .collect()
    };
    assert_eq!(training(&mine), training(&theirs));
    assert_eq!(read(&full.join("tune.csv")), read(&ext.join("tune.csv")));
}

#[test]
fn bad_tune_files_exit_2_and_write_nothing() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    let dir = fixture("bad");
    let mut files: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 15, "{files:?}");
    for file in &files {
        let body = read(file);
        let needles: Vec<&str> = body
            .lines()
            .filter_map(|l| l.strip_prefix("# expect: "))
            .collect();
        assert!(
            !needles.is_empty(),
            "{} has no `# expect:` line",
            file.display()
        );
        // Run from the fixture directory so that messages name the file as `NAME.toml`.
        let name = file.file_name().unwrap().to_str().unwrap();
        let args = ["tune", name, "--out", s(&out)];
        let o = phaseswarm(&dir, &args);
        let err = text(&o.stderr);
        assert!(!err.contains("panicked"), "{}", describe(&args, &o));
        assert_eq!(o.status.code(), Some(2), "{}", describe(&args, &o));
        for n in needles {
            assert!(
                err.contains(n),
                "stderr lacks {n:?}:\n{}",
                describe(&args, &o)
            );
        }
        assert!(!out.exists(), "{} left output", file.display());
    }
    let missing = phaseswarm(tmp.path(), &["tune", "missing.toml", "--out", s(&out)]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(text(&missing.stderr).contains("missing.toml: cannot read the tune file"));
    let good = fixture("corridor-time.toml");
    for flag in [["--budget", "0"], ["--jobs", "0"]] {
        let o = phaseswarm(
            tmp.path(),
            &["tune", s(&good), "--out", s(&out), flag[0], flag[1]],
        );
        assert_eq!(o.status.code(), Some(2), "{flag:?}");
        assert!(text(&o.stderr).contains(flag[0]), "{}", text(&o.stderr));
    }
    assert!(!out.exists());
    // A directory of another tune, or not a tune's at all.
    ok(
        tmp.path(),
        &["tune", s(&good), "--out", s(&out), "--budget", "2"],
    );
    let o = phaseswarm(
        tmp.path(),
        &["tune", s(&fixture("corridor-long.toml")), "--out", s(&out)],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("holds the results of a different tune"),
        "{}",
        text(&o.stderr)
    );
    let foreign = tmp.path().join("foreign");
    fs::create_dir(&foreign).unwrap();
    fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let o = phaseswarm(tmp.path(), &["tune", s(&good), "--out", s(&foreign)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("is not a tune's output directory"));
}

/// The smallest budget: the report says how many candidates were re-evaluated (one, not the
/// file's two), names each held-out choice once, and every row reports its violations.
#[test]
fn a_budget_of_one_reports_what_it_did() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("t");
    let stdout = text(
        &ok(
            tmp.path(),
            &[
                "tune",
                s(&fixture("corridor-time.toml")),
                "--out",
                s(&out),
                "--budget",
                "1",
                "--jobs",
                "1",
            ],
        )
        .stdout,
    );
    assert!(stdout.contains("runs below r_s or r_so"), "{stdout}");
    let rows = csv_rows(&out.join("tune.csv"));
    // 2 optimizers × (1 training + 1 re-evaluation) + 3 held-out evaluations.
    assert_eq!(rows.len(), 7, "{rows:?}");
    for r in &rows {
        assert_eq!(r["violations"], "0", "{r:?}");
    }
    let report = read(&out.join("TUNE.md"));
    assert!(
        report.contains("The best candidate of each optimizer (2 asked"),
        "{report}"
    );
    assert_eq!(report.matches("(CMA-ES's choice)").count(), 1, "{report}");
    assert_eq!(report.matches("(random search's choice)").count(), 1);
    assert!(!report.contains("(chosen)"), "{report}");
    assert!(report.contains("| violated r_s or r_so |"), "{report}");
}
