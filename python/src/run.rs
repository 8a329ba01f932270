//! A whole run from Python: `phaseswarm-runs`' [`SingleRun`] (the run every caller makes),
//! recorded in memory, or written by the CLI's own writer ([`output::write_run`]) into a
//! directory taken under the CLI's policy ([`policy::claim_run_dir`]); its summary with
//! `summary.json`'s keys and values, and the recorded series and trajectories as columns.

use crate::scenario::Scenario;
use numpy::PyArray1;
use phaseswarm_core::diagnosis::Diagnosis;
use phaseswarm_core::{Frame, Recorder, SeriesRow, StepOutcome};
use phaseswarm_runs::output::{self, OutputSelection, RunOptions};
use phaseswarm_runs::single::SingleRun;
use phaseswarm_runs::{Progress, policy};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::{Value, json};
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

/// The diagnosis keys of `summary.json`.
fn diagnosis_json(d: &Diagnosis) -> Value {
    let f = &d.facts;
    json!({
        "arrived_and_stayed": f.arrived_and_stayed,
        "hold": d.hold,
        "hold_check_time": d.hold_check_time,
        "failure_mode": d.mode.name(),
        "final_components": f.final_components,
        "end_stalled": f.stalled(),
        "end_center_excursion": f.window.center_excursion,
        "end_followers_ahead_share": f.window.followers_ahead_share(),
        "end_followers_ahead_mean": f.window.followers_ahead_mean,
        "end_leader_blocked_share": f.window.leader_blocked_share(),
        "constriction_width": f.constriction_width,
        "narrow_width": f.narrow_width,
    })
}

/// A JSON value as a Python object (through `json.loads`, so dicts keep the key order).
fn to_python<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

/// The diagnosis as a dict with `summary.json`'s keys.
pub fn diagnosis_dict<'py>(py: Python<'py>, d: &Diagnosis) -> PyResult<Bound<'py, PyDict>> {
    Ok(to_python(py, &diagnosis_json(d))?.cast_into::<PyDict>()?)
}

fn column<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyAny> {
    PyArray1::from_vec(py, v).into_any()
}

/// Stops a run on Ctrl-C: between chunks of steps it takes the GIL back for a moment and checks
/// for signals, keeping the exception to raise.
#[derive(Default)]
struct Signals {
    raised: Mutex<Option<PyErr>>,
}

impl Progress for Signals {
    fn cancelled(&self) -> bool {
        match Python::attach(|py| py.check_signals()) {
            Ok(()) => false,
            Err(e) => {
                *self.raised.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                true
            }
        }
    }
}

fn run_error(py: Python<'_>, e: impl std::fmt::Display) -> PyErr {
    crate::py_error(py, "RunError", e.to_string(), &[])
}

/// Run `scenario` to the end (GIL released; Ctrl-C → `KeyboardInterrupt`); returns a dict with
/// `summary` (summary.json's keys), `series` and, when `trajectories`, `trajectories` (dicts of
/// numpy columns named as in series.csv and trajectories.csv).
/// With `out`, the run directory is written there by `phaseswarm run`'s writer, under its
/// output-directory policy (`force`: replace whatever the directory holds).
#[pyfunction]
#[pyo3(signature = (scenario, trajectories = true, threads = 1, out = None, stop_when_decided = None, force = false))]
pub fn run_recorded<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    trajectories: bool,
    threads: usize,
    out: Option<PathBuf>,
    stop_when_decided: Option<bool>,
    force: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let s = &scenario.with_stop(stop_when_decided);
    let run = SingleRun::new(s, scenario.spec.jitter, threads).map_err(|e| match e {
        phaseswarm_runs::Error::Scenario(v) => crate::scenario::scenario_error(
            py,
            &scenario.spec.error_at(&v.key, v.reason),
        ),
        e => {
            let cause = std::error::Error::source(&e).map_or(String::new(), |c| format!(": {c}"));
            crate::value_error(format!("{e}{cause}"))
        }
    })?;
    let signals = Signals::default();
    let (done, rows, frames) = match &out {
        Some(dir) => {
            // The policy first: a directory that is refused is left as it was.
            policy::claim_run_dir(dir, s, force).map_err(|e| run_error(py, e))?;
            let sel = OutputSelection { trajectories };
            let opts = RunOptions::default();
            let written =
                py.detach(|| output::write_run(run, dir, sel, trajectories, &opts, &signals));
            written.map(|o| (o.summary, o.rows, o.frames))
        }
        None => {
            let mut rec = Recorder::new(trajectories);
            let done = py.detach(|| run.run(&mut rec, &signals));
            done.map(|d| (d.summary, rec.series, rec.frames))
        }
    }
    .map_err(|e| {
        let raised = signals.raised.lock().unwrap_or_else(|p| p.into_inner()).take();
        raised.unwrap_or_else(|| match &out {
            Some(dir) => run_error(py, format!("cannot write {}: {e}", dir.display())),
            None => run_error(py, e),
        })
    })?;
    let summary = serde_json::to_value(&done)
        .map_err(|e| crate::value_error(format!("cannot encode the summary: {e}")))?;
    let out = PyDict::new(py);
    out.set_item("summary", to_python(py, &summary)?)?;
    out.set_item("resolved_toml", phaseswarm_scenario::to_toml(s))?;
    let series = PyDict::new(py);
    series.set_item("t", column(py, rows.iter().map(|r| r.t).collect()))?;
    for (name, f) in [
        (
            "min_pair_distance",
            (|r| r.min_pair_distance) as fn(&SeriesRow) -> f64,
        ),
        ("min_obstacle_clearance", |r| r.min_obstacle_clearance),
        ("center_distance", |r| r.center_distance),
        ("mean_speed", |r| r.mean_speed),
    ] {
        series.set_item(name, column(py, rows.iter().map(f).collect()))?;
    }
    let ahead: Vec<i64> = rows.iter().map(|r| r.followers_ahead as i64).collect();
    series.set_item("followers_ahead", PyArray1::from_vec(py, ahead))?;
    out.set_item("series", series)?;
    if trajectories {
        out.set_item("trajectories", trajectory_columns(py, &frames)?)?;
    }
    Ok(out)
}

/// trajectories.csv's columns: t, robot, role, x, y, vx, vy, phase, ux, uy, qp.
fn trajectory_columns<'py>(py: Python<'py>, frames: &[Frame]) -> PyResult<Bound<'py, PyDict>> {
    let samples = frames.iter().flat_map(|f| {
        f.robots
            .iter()
            .enumerate()
            .map(move |(i, r)| (f.t, i, i == f.leader, r))
    });
    let rows: Vec<_> = samples.collect();
    let d = PyDict::new(py);
    d.set_item("t", column(py, rows.iter().map(|r| r.0).collect()))?;
    let robot: Vec<i64> = rows.iter().map(|r| r.1 as i64).collect();
    d.set_item("robot", PyArray1::from_vec(py, robot))?;
    let role: Vec<&str> = rows
        .iter()
        .map(|r| if r.2 { "leader" } else { "follower" })
        .collect();
    let np = py.import("numpy")?;
    d.set_item("role", np.call_method1("array", (role, "<U8"))?)?;
    type Get = fn(&phaseswarm_core::RobotSample) -> f64;
    let cols: [(&str, Get); 7] = [
        ("x", |r| r.position.x),
        ("y", |r| r.position.y),
        ("vx", |r| r.velocity.x),
        ("vy", |r| r.velocity.y),
        ("phase", |r| r.phase),
        ("ux", |r| r.input.x),
        ("uy", |r| r.input.y),
    ];
    for (name, f) in cols {
        d.set_item(name, column(py, rows.iter().map(|r| f(r.3)).collect()))?;
    }
    let qp: Vec<&str> = rows.iter().map(|r| r.3.qp.name()).collect();
    d.set_item("qp", np.call_method1("array", (qp, "<U7"))?)?;
    Ok(d)
}

/// Benchmark helper (`python/benchmarks/overhead.py`): seconds for `steps` steps of a fresh
/// simulation of `scenario` run in Rust alone, with the GIL held and no signal checks — the
/// reference the binding's per-step overhead is measured against. With `nominal` (N × 2), every
/// step is `step_with_nominal` with that input.
#[pyfunction]
#[pyo3(signature = (scenario, steps, nominal = None))]
pub fn bench_rust_steps(
    scenario: &Scenario,
    steps: usize,
    nominal: Option<&Bound<'_, PyAny>>,
) -> PyResult<f64> {
    let mut u = Vec::new();
    if let Some(nominal) = nominal {
        let n = scenario.resolved.robots.len();
        crate::arrays::read_vec2_rows(nominal, "nominal", Some(n), &mut u)?;
    }
    let mut sim = phaseswarm_core::Simulation::new(&scenario.resolved)
        .map_err(|e| crate::value_error(e.to_string()))?;
    let start = Instant::now();
    for _ in 0..steps {
        let outcome = sim
            .step_with_nominal(&u, &mut ())
            .map_err(|e| crate::value_error(e.to_string()))?;
        if outcome == StepOutcome::Finished {
            break;
        }
    }
    Ok(start.elapsed().as_secs_f64())
}
