//! A whole run from Python: the core simulation with an in-memory recorder, its summary with
//! `summary.json`'s keys and values, and the recorded series and trajectories as columns.

use crate::ROBOT_STEPS_PER_SIGNAL_CHECK;
use crate::scenario::Scenario;
use numpy::PyArray1;
use phaseswarm_core::diagnosis::Diagnosis;
use phaseswarm_core::{Recorder, StepOutcome};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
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

/// Run `scenario` to the end (GIL released; Ctrl-C → `KeyboardInterrupt`); returns a dict with
/// `summary` (summary.json's keys), `series` and, when `trajectories`, `trajectories` (dicts of
/// numpy columns named as in series.csv and trajectories.csv).
/// With `out`, the run directory is written there as `phaseswarm run` writes it.
#[pyfunction]
#[pyo3(signature = (scenario, trajectories = true, threads = 1, out = None, stop_when_decided = None))]
pub fn run_recorded<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    trajectories: bool,
    threads: usize,
    out: Option<PathBuf>,
    stop_when_decided: Option<bool>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = &scenario.with_stop(stop_when_decided);
    let start = Instant::now();
    let mut sim = phaseswarm_core::Simulation::new(s).map_err(|e| {
        crate::scenario::scenario_error(py, &scenario.spec.error_at(&e.key, e.reason))
    })?;
    sim.set_threads(threads)
        .map_err(|e| crate::value_error(format!("threads = {threads}: {e}")))?;
    let mut rec = Recorder::new(trajectories);
    let chunk = (ROBOT_STEPS_PER_SIGNAL_CHECK / s.robots.len().max(1)).max(1);
    loop {
        let (sim, rec) = (&mut sim, &mut rec);
        let done = py.detach(|| (0..chunk).any(|_| sim.step(rec) == StepOutcome::Finished));
        py.check_signals()?;
        if done {
            break;
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let diagnosis = sim
        .diagnosis()
        .ok_or_else(|| crate::value_error("the run did not finish"))?;
    // The CLI's own summary (phaseswarm-runs), so the two cannot drift apart.
    let summary = phaseswarm_runs::rundir::RunSummary::new(
        s,
        scenario.spec.jitter,
        sim.metrics(),
        diagnosis,
        wall,
    )
    .with_faults(s, sim.fault_report());
    let summary = serde_json::to_value(&summary)
        .map_err(|e| crate::value_error(format!("cannot encode the summary: {e}")))?;
    if let Some(dir) = &out {
        let written = py.detach(|| write_run_dir(dir, s, &summary, &rec));
        written.map_err(|e| {
            crate::py_error(
                py,
                "RunError",
                format!("cannot write {}: {e}", dir.display()),
                &[],
            )
        })?;
    }
    let out = PyDict::new(py);
    out.set_item("summary", to_python(py, &summary)?)?;
    out.set_item("resolved_toml", phaseswarm_scenario::to_toml(s))?;
    let series = PyDict::new(py);
    let rows = &rec.series;
    series.set_item("t", column(py, rows.iter().map(|r| r.t).collect()))?;
    for (name, f) in [
        (
            "min_pair_distance",
            (|r| r.min_pair_distance) as fn(&phaseswarm_core::SeriesRow) -> f64,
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
        out.set_item("trajectories", trajectory_columns(py, &rec)?)?;
    }
    Ok(out)
}

/// trajectories.csv's columns: t, robot, role, x, y, vx, vy, phase, ux, uy, qp.
fn trajectory_columns<'py>(py: Python<'py>, rec: &Recorder) -> PyResult<Bound<'py, PyDict>> {
    let samples = rec.frames.iter().flat_map(|f| {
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

/// A CSV cell as `phaseswarm run` writes it (`phaseswarm_runs::numfmt`: shortest round-trip
/// digits, exponent form below 1e-4 and from 1e16), empty when not finite.
fn cell(out: &mut String, v: f64) {
    let mut b = Vec::with_capacity(24);
    phaseswarm_runs::numfmt::push_cell(&mut b, v);
    out.push_str(std::str::from_utf8(&b).expect("numbers are ASCII"));
}

/// Write `text` to `dir/name` through `dir/.name.partial` and a rename.
fn write_file(dir: &Path, name: &str, text: &str) -> std::io::Result<()> {
    let partial = dir.join(format!(".{name}.partial"));
    std::fs::write(&partial, text)?;
    std::fs::rename(&partial, dir.join(name))
}

/// The run directory `phaseswarm run` writes: `scenario.resolved.toml`, `series.csv`,
/// `trajectories.csv` (when recorded), and `summary.json` last.
fn write_run_dir(
    dir: &Path,
    s: &phaseswarm_core::Scenario,
    summary: &Value,
    rec: &Recorder,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let _ = std::fs::remove_file(dir.join("summary.json"));
    write_file(
        dir,
        "scenario.resolved.toml",
        &phaseswarm_scenario::to_toml(s),
    )?;
    let mut t = String::from(
        "t,min_pair_distance,min_obstacle_clearance,center_distance,mean_speed,followers_ahead\n",
    );
    for r in &rec.series {
        cell(&mut t, r.t);
        for v in [
            r.min_pair_distance,
            r.min_obstacle_clearance,
            r.center_distance,
            r.mean_speed,
        ] {
            t.push(',');
            cell(&mut t, v);
        }
        let _ = writeln!(t, ",{}", r.followers_ahead);
    }
    write_file(dir, "series.csv", &t)?;
    if rec.keep_frames {
        let mut t = String::from("t,robot,role,x,y,vx,vy,phase,ux,uy,qp\n");
        for f in &rec.frames {
            for (i, r) in f.robots.iter().enumerate() {
                cell(&mut t, f.t);
                let role = if i == f.leader { "leader" } else { "follower" };
                let _ = write!(t, ",{i},{role}");
                let (x, v, u) = (r.position, r.velocity, r.input);
                for c in [x.x, x.y, v.x, v.y, r.phase, u.x, u.y] {
                    t.push(',');
                    cell(&mut t, c);
                }
                let _ = writeln!(t, ",{}", r.qp.name());
            }
        }
        write_file(dir, "trajectories.csv", &t)?;
    } else {
        let _ = std::fs::remove_file(dir.join("trajectories.csv"));
    }
    let json = serde_json::to_string_pretty(summary).map_err(std::io::Error::other)?;
    write_file(dir, "summary.json", &(json + "\n"))
}
