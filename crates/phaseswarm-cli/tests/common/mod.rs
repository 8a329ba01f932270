//! Helpers shared by the integration tests that run the real `phaseswarm` binary (each test
//! file uses some of them).
#![allow(dead_code)]

use std::collections::HashMap;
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

/// A file's text, or a panic naming it.
pub fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()))
}

/// A path as the `&str` an argument list takes.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// `tests/fixtures/DIR/NAME`.
pub fn fixture_in(dir: &str, name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(dir)
        .join(name)
}

/// Rows of a CSV (quoted cells as the sweep writes them), as maps from header to cell.
pub fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let t = read(path);
    let mut lines = t.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    lines
        .map(|l| {
            let cells = phaseswarm_runs::sweep::records::split(l).expect("a CSV row");
            assert_eq!(cells.len(), header.len(), "{l}");
            header.iter().cloned().zip(cells).collect()
        })
        .collect()
}
