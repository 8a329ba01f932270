//! Sweep file reader: text → `phaseswarm_scenario::sweep::parse` → the run plan
//! (`phaseswarm_runs::sweep::plan::Plan::new`: every configuration's scenario built and written
//! back as a scenario file) → each configuration's scenario resolved (validation and jitter) for
//! its first seed. Any input may be rejected with an error; none may panic, hang or blow up memory.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phaseswarm_runs::sweep::plan::Plan;
use phaseswarm_scenario::sweep::{Mode, parse};

/// Larger plans are valid but cost more than the time-out per input allows; they are parsed and
/// checked, not expanded.
const MAX_CONFIGURATIONS: usize = 256;
/// Configurations whose scenario is resolved per input (an impossible jitter fails slowly: 10,000
/// redraws per resolve, docs/fuzzing.md).
const MAX_RESOLVED: usize = 2;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // No scenario files next to the input: a `scenario = "FILE"` is an error to report.
    let Ok(sweep) = parse(text, "fuzz.toml", std::path::Path::new("/nonexistent-fuzz-dir")) else {
        return;
    };
    let configurations = match sweep.mode {
        Mode::Zip => sweep.axes.first().map_or(1, |a| a.values.len()),
        Mode::Grid => sweep
            .axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .unwrap_or(usize::MAX),
    };
    if configurations > MAX_CONFIGURATIONS {
        return;
    }
    let Ok(plan) = Plan::new(sweep) else {
        return;
    };
    assert_eq!(plan.configs.len(), configurations, "one configuration per combination");
    for config in plan.configs.iter().take(MAX_RESOLVED) {
        if let Ok(spec) = &config.spec {
            // Resolving may fail (e.g. a jitter that cannot place the robots): an error, not a panic.
            let _ = spec.resolve();
        }
    }
});
