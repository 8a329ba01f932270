//! Inputs found by the fuzz targets (`fuzz/`, docs/fuzzing.md), replayed in the normal test
//! suite through the same pipeline as the `scenario` target: text → parse → resolve →
//! `Simulation::new` → 50 steps. Each file in `tests/fixtures/fuzz/` starts with
//! `# fuzz: <what was found>` and `# expect: <substring of the error>` (or `# expect: ok` for a
//! file that must load and run).

use phaseswarm_core::Simulation;
use phaseswarm_scenario::parse_spec;
use std::path::Path;
use std::time::{Duration, Instant};

/// The `scenario` fuzz target's pipeline, returning the error text or `"ok"`.
fn pipeline(text: &str, origin: &str) -> String {
    let spec = match parse_spec(text, origin) {
        Ok(spec) => spec,
        Err(e) => return e.to_string(),
    };
    let mut scenario = match spec.resolve() {
        Ok(s) => s,
        Err(e) => return e.to_string(),
    };
    scenario.duration = scenario.duration.min(50.0 * scenario.params.control_period);
    let mut sim = Simulation::new(&scenario)
        .unwrap_or_else(|e| panic!("{origin}: resolved but rejected by Simulation::new: {e}"));
    sim.run(&mut ());
    "ok".into()
}

#[test]
fn fuzz_findings_stay_fixed() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no fixtures in {}", dir.display());
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines = text.lines();
        let what = lines.next().and_then(|l| l.strip_prefix("# fuzz: "));
        let expect = lines.next().and_then(|l| l.strip_prefix("# expect: "));
        let (Some(_), Some(expect)) = (what, expect) else {
            panic!(
                "{}: must start with `# fuzz:` and `# expect:` lines",
                path.display()
            );
        };
        let origin = path.display().to_string();
        let start = Instant::now();
        let got = pipeline(&text, &origin);
        let took = start.elapsed();
        assert!(
            got.contains(expect.trim()),
            "{origin}: expected {expect:?}, got {got:?}"
        );
        // The fuzzer's bound is 1 s per input on instrumented code; natively these take
        // milliseconds, so 5 s only catches a real hang, even on a loaded machine.
        assert!(took < Duration::from_secs(5), "{origin}: took {took:?}");
    }
}
