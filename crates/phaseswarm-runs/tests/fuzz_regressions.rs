//! Inputs the `sweep` fuzz target found (`fuzz/`, docs/fuzzing.md), replayed in the normal test
//! suite through the target's own pipeline: text → `phaseswarm_scenario::sweep::parse` →
//! `Plan::new` (plans of more than 256 configurations parsed, not expanded) → the first two
//! configurations' scenarios resolved. The files of `tests/fixtures/fuzz-sweep/` are the
//! fuzzer's artifacts as found (named `crash-…` or `timeout-…` by libFuzzer); each must be
//! rejected with an error or planned, without a panic and quickly.

use phaseswarm_runs::sweep::plan::Plan;
use phaseswarm_scenario::sweep::{Mode, parse};
use std::path::Path;
use std::time::{Duration, Instant};

/// The `sweep` target's pipeline; `Err` with the first error, `Ok` with the configurations
/// planned.
fn pipeline(text: &str) -> Result<usize, String> {
    let sweep =
        parse(text, "fuzz.toml", Path::new("/nonexistent-fuzz-dir")).map_err(|e| e.to_string())?;
    let configurations = match sweep.mode {
        Mode::Zip => sweep.axes.first().map_or(1, |a| a.values.len()),
        Mode::Grid => sweep
            .axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .unwrap_or(usize::MAX),
    };
    if configurations > 256 {
        return Ok(configurations);
    }
    let plan = Plan::new(sweep).map_err(|e| e.to_string())?;
    assert_eq!(plan.configs.len(), configurations);
    for config in plan.configs.iter().take(2) {
        if let Ok(spec) = &config.spec {
            let _ = spec.resolve();
        }
    }
    Ok(configurations)
}

#[test]
fn sweep_fuzz_findings_stay_fixed() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz-sweep");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 10, "fixtures missing in {}", dir.display());
    for path in files {
        let bytes = std::fs::read(&path).unwrap();
        let Ok(text) = std::str::from_utf8(&bytes) else {
            continue; // the target skips non-UTF-8 input too
        };
        let start = Instant::now();
        let _ = pipeline(text);
        let took = start.elapsed();
        // The fuzzer's bound was 1 s per input on instrumented code under load; natively these
        // now take milliseconds, so 5 s only catches a real hang on a loaded machine.
        assert!(
            took < Duration::from_secs(5),
            "{}: took {took:?}",
            path.display()
        );
    }
}
