//! Helpers shared by the integration tests that run the real `phaseswarm` binary (each test
//! file uses some of them).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// Run the binary with `args` in the working directory `cwd` (no standard input).
pub fn phaseswarm(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_phaseswarm"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .output()
        .expect("the phaseswarm binary runs")
}

/// Bytes as (lossy) UTF-8 text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The command, its exit code and its output, for assertion messages.
pub fn describe(args: &[&str], out: &Output) -> String {
    format!(
        "phaseswarm {}\nstatus: {:?}\nstdout:\n{}\nstderr:\n{}",
        args.join(" "),
        out.status.code(),
        text(&out.stdout),
        text(&out.stderr)
    )
}

/// Run the binary and require exit code 0.
pub fn ok(cwd: &Path, args: &[&str]) -> Output {
    let out = phaseswarm(cwd, args);
    assert_eq!(out.status.code(), Some(0), "{}", describe(args, &out));
    out
}

/// A path as the `&str` an argument list takes.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// `tests/fixtures/NAME`.
pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// Run the binary and require exit code 2, no panic, and a standard error naming each of
/// `needles`; returns the standard error.
pub fn bad(cwd: &Path, args: &[&str], needles: &[&str]) -> String {
    let out = phaseswarm(cwd, args);
    let err = text(&out.stderr);
    assert!(!err.contains("panicked"), "{}", describe(args, &out));
    assert_eq!(out.status.code(), Some(2), "{}", describe(args, &out));
    for n in needles {
        assert!(
            err.contains(n),
            "stderr lacks {n:?}:\n{}",
            describe(args, &out)
        );
    }
    err
}
