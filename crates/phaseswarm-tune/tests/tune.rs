//! A tune end to end, through the library: on the one-robot corridor of
//! `tests/fixtures/corridor.toml`, where the time to target is known in closed form (9/v + m/k_d
//! s at cruise speed v, when that is within the duration).

use phaseswarm_runs::{NoProgress, Progress};
use phaseswarm_testkit::csv::{float as f, rows};
use phaseswarm_testkit::read;
use phaseswarm_tune::engine::{self, Runner, SweepRunner, Tune, TuneResult};
use phaseswarm_tune::{file, report};
use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use tempfile::TempDir;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// Run the tune `file` into `out` as `phaseswarm tune` does, with `runner`.
fn tune_with(
    file: &Path,
    out: &Path,
    budget: Option<u64>,
    runner: &dyn Runner,
) -> phaseswarm_runs::Result<(Tune, TuneResult)> {
    let t = Tune::load(file)?;
    let budget = budget.unwrap_or(t.file.budget);
    let r = engine::run_tune(&t, out, budget, runner)?;
    report::write_all(&t, &r, out)?;
    Ok((t, r))
}

fn tune(file: &Path, out: &Path, budget: Option<u64>, jobs: usize) -> (Tune, TuneResult) {
    let runner = SweepRunner {
        jobs,
        progress: |_: &str| NoProgress,
    };
    tune_with(file, out, budget, &runner).unwrap_or_else(|e| panic!("{e}"))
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
    tune(&fixture("corridor-time.toml"), &out, None, 2);
    for f in [
        "tune.csv",
        "best.toml",
        "TUNE.md",
        "tune.resolved.toml",
        "plots/convergence.png",
        "plots/convergence.svg",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let rows = rows(&out.join("tune.csv"));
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
    assert!(v > 0.97, "chosen cruise speed {v}, the optimum is 1.0");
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
    let mut spec = phaseswarm_scenario::load_spec(&out.join("best.toml")).unwrap();
    spec.base.seed = 1000;
    let s = spec.resolve().unwrap();
    let o = phaseswarm_runs::output::run_to_dir(
        &s,
        spec.jitter,
        &run,
        phaseswarm_runs::output::OutputSelection {
            trajectories: false,
        },
        false,
        1,
    )
    .unwrap();
    let t = o.summary.success_time.expect("reaches the target");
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
    tune(&fixture("corridor-time.toml"), &again, None, 1);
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

/// A progress display that asks the batch to stop once `limit` runs are done in all.
struct StopAfter<'a> {
    done: &'a AtomicU64,
    limit: u64,
}

impl Progress for StopAfter<'_> {
    fn inc(&self) {
        self.done.fetch_add(1, Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.done.load(Ordering::Relaxed) >= self.limit
    }
}

#[test]
fn an_interrupted_or_extended_tune_resumes_to_the_same_result() {
    let tmp = TempDir::new().unwrap();
    let file = fixture("corridor-long.toml");
    let full = tmp.path().join("full");
    let (_, r) = tune(&file, &full, None, 2);
    let (total, now) = r.runs;
    assert_eq!(total, now);
    // 24 evaluations × 8 layouts × 2 optimizers, 2 × 2 re-evaluations × 4, 3 × 6 held out.
    assert_eq!(total, 24 * 8 * 2 + 2 * 2 * 4 + 3 * 6);
    // Stop a tune mid-way (the batch under way is cancelled), then resume.
    let cut = tmp.path().join("cut");
    let done = AtomicU64::new(0);
    let stopping = SweepRunner {
        jobs: 2,
        progress: |_: &str| StopAfter {
            done: &done,
            limit: 60,
        },
    };
    assert!(tune_with(&file, &cut, None, &stopping).is_err());
    let before = done_runs(&cut) as u64;
    assert!(
        before > 0 && before < total,
        "the tune was not interrupted mid-way ({before} of {total} runs)"
    );
    assert!(!cut.join("tune.csv").exists());
    let (_, r) = tune(&file, &cut, None, 2);
    let (t, now) = r.runs;
    assert_eq!(t, total);
    // Nothing run twice: the resumed tune ran exactly the runs not recorded before.
    assert_eq!(
        now,
        total - before,
        "{before} runs were recorded before the resume"
    );
    assert_eq!(done_runs(&cut) as u64, total);
    for f in ["tune.csv", "best.toml", "TUNE.md", "tune.resolved.toml"] {
        assert_eq!(read(&full.join(f)), read(&cut.join(f)), "{f}");
    }
    // A smaller budget, then the full one into the same directory: the search is extended.
    let ext = tmp.path().join("ext");
    tune(&file, &ext, Some(10), 2);
    let (_, r) = tune(&file, &ext, None, 2);
    assert!(r.runs.1 < total, "{}", r.runs.1);
    let mine = rows(&ext.join("tune.csv"));
    let theirs = rows(&full.join("tune.csv"));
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
fn bad_tune_files_are_refused_and_write_nothing() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    let dir = fixture("bad");
    let mut files: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 15, "{files:?}");
    let runner = SweepRunner {
        jobs: 1,
        progress: |_: &str| NoProgress,
    };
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
        let err = match tune_with(file, &out, None, &runner) {
            Ok(_) => panic!("{} was accepted", file.display()),
            Err(e) => e.to_string(),
        };
        for n in needles {
            assert!(
                err.contains(n),
                "{}: the error lacks {n:?}: {err}",
                file.display()
            );
        }
        assert!(!out.exists(), "{} left output", file.display());
    }
    let e = file::load(&tmp.path().join("missing.toml")).unwrap_err();
    assert!(
        e.to_string()
            .contains("missing.toml: cannot read the tune file"),
        "{e}"
    );
    // A directory of another tune, or not a tune's at all.
    let good = fixture("corridor-time.toml");
    tune(&good, &out, Some(2), 1);
    let e = tune_with(&fixture("corridor-long.toml"), &out, None, &runner)
        .err()
        .expect("refused");
    assert!(
        e.to_string()
            .contains("holds the results of a different tune"),
        "{e}"
    );
    let foreign = tmp.path().join("foreign");
    fs::create_dir(&foreign).unwrap();
    fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let e = tune_with(&good, &foreign, None, &runner)
        .err()
        .expect("refused");
    assert!(
        e.to_string().contains("is not a tune's output directory"),
        "{e}"
    );
}

/// The smallest budget: the report says how many candidates were re-evaluated (one, not the
/// file's two), names each held-out choice once, and every row reports its violations.
#[test]
fn a_budget_of_one_reports_what_it_did() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("t");
    let (_, r) = tune(&fixture("corridor-time.toml"), &out, Some(1), 1);
    assert!(r.held_out.iter().all(|e| e.value.violations == 0));
    let rows = rows(&out.join("tune.csv"));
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
