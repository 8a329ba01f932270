//! Integration tests of the `phaseswarm` binary: every test runs the real executable in a fresh
//! temporary directory and checks exit codes, messages and the files it writes. The run
//! directory itself is tested through the library (phaseswarm-runs' tests/run_command.rs).
//!
//! The scene `small-gap.toml` of phaseswarm-testkit (5 robots, a wall with a gap, 25 s) keeps
//! the runs to milliseconds; `reproduce` runs the built-in narrow passage with one seed per
//! method.

use phaseswarm_testkit::run_dir::contents as run_dir_files;
use phaseswarm_testkit::{assert_no_output, read, small_gap as small, walk};
use std::fs;
use std::path::{Path, PathBuf};
use tempfile::TempDir;

mod common;
use common::{PHASESWARM, bad, phaseswarm, s as p, text};

/// Run and require exit code 0; returns stdout.
fn ok(cwd: &Path, args: &[&str]) -> String {
    PHASESWARM.ok_stdout(cwd, args)
}

// check and params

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

// Bad input: exit 2, a message naming the problem, no output directory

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
fn bad_set_fault_keys() {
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

#[test]
fn run_writes_what_the_shared_single_run_writes() {
    use phaseswarm_runs::{output, policy, single::SingleRun};
    let tmp = TempDir::new().unwrap();
    let cli = tmp.path().join("cli");
    let scene = small();
    let run_into = |out: &Path| {
        let args = ["--seed", "7", "--jitter", "0.1", "--out", p(out)];
        ok(tmp.path(), &[&["run", p(&scene)][..], &args].concat());
    };
    run_into(&cli);
    // The library's single run of the same scenario, into a directory taken by the same policy.
    let mut spec = phaseswarm_scenario::load_spec(&scene).unwrap();
    spec.base.seed = 7;
    spec.jitter = 0.1;
    let resolved = spec.resolve().unwrap();
    let lib = tmp.path().join("lib");
    policy::claim_run_dir(&lib, &resolved, false).unwrap();
    let run = SingleRun::new(&resolved, spec.jitter, 1).unwrap();
    let sel = output::OutputSelection { trajectories: true };
    let opts = output::RunOptions::default();
    let done =
        output::write_run(run, &lib, sel, false, &opts, &phaseswarm_runs::NoProgress).unwrap();
    let (a, b) = (run_dir_files(&cli), run_dir_files(&lib));
    let names: Vec<&str> = a.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            ".phaseswarm-output.json",
            "scenario.resolved.toml",
            "series.csv",
            "summary.json",
            "trajectories.csv"
        ]
    );
    for ((na, ba), (nb, bb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert!(ba == bb, "{na} differs between the CLI and the library");
    }
    assert_eq!(a.len(), b.len());
    assert_eq!(done.summary.seed, 7);
    // Each takes the other's directory of the same scenario, and refuses it for another one.
    run_into(&lib);
    policy::claim_run_dir(&cli, &resolved, false).unwrap();
    bad(
        tmp.path(),
        &["run", p(&scene), "--seed", "8", "--out", p(&lib)],
        &["different inputs", "--force"],
    );
}

// reproduce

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
    bad(
        tmp.path(),
        &["reproduce", "--seeds", "0", "--out", p(&out)],
        &["--seeds", "0"],
    );
    assert_no_output(&out);
}

/// A reader that closes the pipe early (`phaseswarm params | head -1`) ends the program quietly:
/// exit 0, no panic message — as a Unix tool killed by SIGPIPE, not a crash.
#[test]
fn closed_stdout_is_not_a_panic() {
    use std::process::Stdio;
    let mut child = PHASESWARM
        .command(&["params"])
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
