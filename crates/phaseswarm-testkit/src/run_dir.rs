//! A run directory read back: `summary.json` as JSON or as text without its one run-dependent
//! line, and two runs compared file by file.

use crate::files::{read, read_bytes, walk};
use serde_json::Value;
use std::path::Path;

/// `summary.json` of `dir`, parsed.
pub fn summary(dir: &Path) -> Value {
    let s = read(&dir.join("summary.json"));
    serde_json::from_str(&s).unwrap_or_else(|e| panic!("summary.json does not parse: {e}\n{s}"))
}

/// The text of a `summary.json` without its one run-dependent line (`wall_clock_s`).
pub fn without_wall_clock(text: &str) -> String {
    text.lines()
        .filter(|l| !l.contains("\"wall_clock_s\""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// `summary.json` of `dir` without its one run-dependent line (`wall_clock_s`).
pub fn summary_without_wall_clock(dir: &Path) -> String {
    without_wall_clock(&read(&dir.join("summary.json")))
}

/// The number `key` of a summary.
pub fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("summary.{key} is not a number: {}", v[key]))
}

/// `a` and `b` equal to 1e-12, relative (absolute below 1).
pub fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

/// The run directories `a` and `b` hold the same run: the same series, trajectories and
/// resolved scenario, and the same summary but for its wall clock.
pub fn assert_same_run(a: &Path, b: &Path) {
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

/// Every file of `dir` (hidden ones included) with its bytes, `summary.json` without its
/// `wall_clock_s` line (the one value that differs between two runs of the same inputs).
pub fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    walk(dir)
        .into_iter()
        .map(|f| {
            let name = f.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            let mut bytes = read_bytes(&f);
            if name == "summary.json" {
                let text = String::from_utf8(bytes).expect("utf-8 summary");
                bytes = without_wall_clock(&text).into_bytes();
            }
            (name, bytes)
        })
        .collect()
}
