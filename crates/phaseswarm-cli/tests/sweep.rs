//! `phaseswarm sweep`, `merge`, `study` and `tune` end to end: what they print, resume notes,
//! warnings and the flags the command line rejects (the sweeps, merges and studies themselves
//! are tested in phaseswarm-report's tests/sweep.rs, the tunes in phaseswarm-tune's).

use std::fs;
use tempfile::TempDir;

mod common;
use common::{bad, fixture, ok, s, text};

#[test]
fn sweep_merge_and_study_print_progress_summaries_and_notes() {
    let tmp = TempDir::new().unwrap();
    let t = tmp.path();
    let (sweep, a) = (fixture("small.toml"), t.join("a"));
    let out = ok(t, &["sweep", s(&sweep), "--out", s(&a), "--jobs", "2"]);
    let stdout = text(&out.stdout);
    assert!(stdout.contains("sweep small: 24 runs"), "{stdout}");
    assert!(
        stdout.contains("method = cbf-cos, c = 0.3: reached the target"),
        "{stdout}"
    );
    // Not a terminal: plain progress lines with rate and ETA.
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("24/24 runs (100%)") && stderr.contains("runs/s, ETA"),
        "{stderr}"
    );
    let again = ok(t, &["sweep", s(&sweep), "--out", s(&a)]);
    assert!(
        text(&again.stdout).contains("(0 now in"),
        "{}",
        text(&again.stdout)
    );
    assert!(text(&again.stderr).contains("24 of 24 runs already done"));
    let forced = ok(
        t,
        &[
            "sweep",
            s(&sweep),
            "--force",
            "--replicates",
            "1",
            "--out",
            s(&a),
        ],
    );
    assert!(text(&forced.stderr).contains("sweep: --force: removed the earlier contents"));
    let shard = |k: u32| t.join(format!("shard-{k}"));
    for k in 0..2 {
        let (dir, spec) = (shard(k), format!("{k}/2"));
        let args = ["sweep", s(&sweep), "--shard", &spec, "--out", s(&dir)];
        assert!(text(&ok(t, &args).stdout).contains(&format!("shard {spec}")));
    }
    let m = ok(
        t,
        &[
            "merge",
            s(&shard(1)),
            s(&shard(0)),
            "--out",
            s(&t.join("m")),
        ],
    );
    assert!(text(&m.stdout).contains("merge small: 24 runs from 2 shard directories"));
    // A configuration the model rejects is warned about, and the sweep goes on.
    fs::copy(fixture("small-gap.toml"), t.join("small-gap.toml")).unwrap();
    let errors = t.join("errors.toml");
    let body = "version = 1\nname = \"e\"\nscenario = \"small-gap.toml\"\nreplicates = 1\n[axes]\ngamma = [4, -1]\n";
    fs::write(&errors, body).unwrap();
    let e = ok(t, &["sweep", s(&errors), "--out", s(&t.join("e"))]);
    assert!(
        text(&e.stderr).contains("warning: configuration 1 (gamma = -1) is rejected"),
        "{}",
        text(&e.stderr)
    );
    let o = s(&a);
    bad(
        t,
        &["sweep", s(&sweep), "--out", o, "--shard", "x"],
        &["--shard x", "K/N"],
    );
    bad(
        t,
        &["sweep", s(&sweep), "--out", o, "--jobs", "0"],
        &["--jobs"],
    );
    bad(
        t,
        &["sweep", s(&sweep), "--out", o, "--replicates", "0"],
        &["--replicates"],
    );
    if !cfg!(feature = "parquet") {
        bad(
            t,
            &["sweep", s(&sweep), "--out", o, "--parquet"],
            &["--parquet", "--features parquet"],
        );
    }
    bad(
        t,
        &["study", "nope", "--out", s(&t.join("st"))],
        &["unknown study `nope`"],
    );
    let tune = fixture("missing-tune.toml");
    bad(
        t,
        &["tune", s(&tune), "--out", o],
        &["missing-tune.toml: cannot read the tune file"],
    );
    for flag in [["--budget", "0"], ["--jobs", "0"]] {
        bad(
            t,
            &["tune", s(&tune), "--out", o, flag[0], flag[1]],
            &[flag[0]],
        );
    }
    assert!(!t.join("st").exists());
}

/// `--stop-when-decided` and `--full-duration`: `run` is full by default and stops when asked,
/// `sweep` stops by default and runs full when asked; the two flags exclude each other; a sweep
/// directory made one way is not resumed the other way.
#[test]
fn runs_stop_when_decided_where_asked() {
    let tmp = TempDir::new().unwrap();
    let t = tmp.path();
    let summary = |dir: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
    };
    let (full, dec) = (t.join("full"), t.join("dec"));
    let base = ["run", "--method", "cbf", "--no-trajectories", "--out"];
    ok(t, &[&base[..], &[s(&full)]].concat());
    let out = ok(t, &[&base[..], &[s(&dec), "--stop-when-decided"]].concat());
    assert!(
        text(&out.stdout).contains("arrived and stayed, run ended there (94.94 s simulated)"),
        "{}",
        text(&out.stdout)
    );
    let (f, d) = (summary(&full), summary(&dec));
    assert_eq!(
        (f["ended"].as_str(), f["simulated_s"].as_f64()),
        (Some("duration"), Some(200.0))
    );
    assert_eq!(
        (d["ended"].as_str(), d["simulated_s"].as_f64()),
        (Some("decided"), Some(94.94))
    );
    for k in [
        "arrived_and_stayed",
        "failure_mode",
        "hold_check_time",
        "success_time",
    ] {
        assert_eq!(f[k], d[k], "{k}");
    }
    bad(
        t,
        &["run", "--stop-when-decided", "--full-duration"],
        &["--full-duration"],
    );
    let sweep = fixture("small.toml");
    let (on, off) = (t.join("on"), t.join("off"));
    ok(t, &["sweep", s(&sweep), "--out", s(&on), "--jobs", "1"]);
    ok(
        t,
        &["sweep", s(&sweep), "--out", s(&off), "--full-duration"],
    );
    let resolved = |d: &std::path::Path| fs::read_to_string(d.join("sweep.resolved.toml")).unwrap();
    assert!(resolved(&on).contains("\nstop_when_decided = true\n"));
    assert!(resolved(&off).contains("\nstop_when_decided = false\n"));
    let runs = fs::read_to_string(off.join("runs.csv")).unwrap();
    assert!(
        runs.lines()
            .next()
            .unwrap()
            .contains(",termination,ended,simulated_s,")
    );
    assert!(!runs.contains(",decided,"), "{runs}");
    bad(
        t,
        &["sweep", s(&sweep), "--out", s(&on), "--full-duration"],
        &["a different sweep", "stop_when_decided = true"],
    );
}
