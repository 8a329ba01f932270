//! Scenario file reader: text → `phaseswarm_scenario::parse_spec` → `resolve` (validation and
//! jitter) → `Simulation::new` → at most 50 control steps. Any input may be rejected with an
//! error; none may panic, hang or blow up memory.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phaseswarm_core::metrics::Termination;
use phaseswarm_core::{Simulation, Vec2};

/// Steps simulated per input.
const STEPS: usize = 50;
/// Larger swarms are valid but cost more than the 1 s time-out per input allows for 50 steps;
/// they are still parsed, validated and set up.
const MAX_SIMULATED_ROBOTS: usize = 2_000;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(spec) = phaseswarm_scenario::parse_spec(text, "fuzz.toml") else {
        return;
    };
    let Ok(mut scenario) = spec.resolve() else {
        return;
    };
    if scenario.robots.len() > MAX_SIMULATED_ROBOTS {
        return;
    }
    // 50 steps at most (a validated scenario has a positive, finite control period).
    let t50 = STEPS as f64 * scenario.params.control_period;
    if scenario.duration > t50 {
        scenario.duration = t50;
    }
    // Validation and set-up must agree: a resolved scenario is accepted by `Simulation::new`.
    let mut sim = match Simulation::new(&scenario) {
        Ok(sim) => sim,
        Err(e) => panic!("resolved scenario rejected by Simulation::new: {e}"),
    };
    let metrics = sim.run(&mut ());
    // A run ends either after its steps or on a non-finite state, which it records; the state
    // it leaves is what it reports.
    assert!(metrics.steps <= STEPS + 1, "{} steps", metrics.steps);
    if !matches!(metrics.termination, Termination::NonFinite { .. }) {
        assert!(sim.positions().iter().all(|p: &Vec2| p.is_finite()));
    }
});
