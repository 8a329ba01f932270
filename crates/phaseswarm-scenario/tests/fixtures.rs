//! The fixture files: every good file loads; every bad file fails with the message its first
//! line announces (`# expect: <substring of the error's Display output>`).

use phaseswarm_scenario::{load, load_spec};
use std::path::{Path, PathBuf};

fn fixtures(dir: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

fn shipped_narrow_passage() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/narrow-passage.toml")
}

#[test]
fn good_files_load() {
    let mut files = fixtures("good");
    assert!(files.len() >= 2, "expected at least two good fixtures");
    files.push(shipped_narrow_passage());
    for path in files {
        let s = load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!s.robots.is_empty(), "{}", path.display());
    }
}

#[test]
fn bad_files_fail_with_the_announced_message() {
    let files = fixtures("bad");
    assert!(
        files.len() >= 20,
        "expected at least 20 bad fixtures, found {}",
        files.len()
    );
    let mut failures = Vec::new();
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let first = text.lines().next().unwrap_or("");
        let Some(expect) = first.strip_prefix("# expect: ") else {
            failures.push(format!(
                "{}: first line must be `# expect: <message>`",
                path.display()
            ));
            continue;
        };
        let expect = expect.trim();
        match load(path) {
            Ok(_) => failures.push(format!(
                "{}: loaded, expected an error containing {expect:?}",
                path.display()
            )),
            Err(e) => {
                let shown = e.to_string();
                if !shown.contains(expect) {
                    failures.push(format!(
                        "{}:\n   expected: {expect}\n   got:      {shown}",
                        path.display()
                    ));
                }
                assert!(
                    shown.starts_with(&path.display().to_string()),
                    "origin missing: {shown}"
                );
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} bad fixtures:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}

#[test]
fn unreadable_file_is_a_scenario_error() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/does-not-exist.toml");
    let e = load_spec(&path).unwrap_err();
    assert_eq!(e.origin, path.display().to_string());
    assert!(e.reason.starts_with("cannot read the scenario file"), "{e}");
    assert_eq!((e.key, e.line), (None, None));
}
