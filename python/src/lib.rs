//! `phaseswarm._phaseswarm`: the compiled part of the Python package `phaseswarm`.
//!
//! Built on the library crates only (`phaseswarm-core`, `phaseswarm-scenario`,
//! `phaseswarm-runs`, `phaseswarm-viz`): scenarios, a `Simulation` stepped from Python with
//! numpy arrays (and a caller's own nominal input through every robot's CBF-QP), the exact 2-D
//! QP vectorized over robots, and whole runs.
//! Long calls release the GIL and check for signals (Ctrl-C → `KeyboardInterrupt`) between
//! steps. The Python-facing docs are in `phaseswarm/_phaseswarm.pyi`.

mod arrays;
mod env;
mod obsvec;
mod qp;
mod run;
mod scenario;
mod simulation;
mod sweep;

use pyo3::prelude::*;

/// Raise `phaseswarm.<class>(message, **attributes)` (the exception classes live in
/// `phaseswarm/_errors.py`, so that they can subclass both `PhaseswarmError` and `ValueError`).
pub(crate) fn py_error(
    py: Python<'_>,
    class: &str,
    message: String,
    attributes: &[(&str, Py<PyAny>)],
) -> PyErr {
    let built = (|| -> PyResult<PyErr> {
        let cls = py.import("phaseswarm._errors")?.getattr(class)?;
        let err = cls.call1((message.clone(),))?;
        for (k, v) in attributes {
            err.setattr(*k, v)?;
        }
        Ok(PyErr::from_value(err))
    })();
    built.unwrap_or_else(|e| e)
}

/// A `ValueError` with `message`.
pub(crate) fn value_error(message: impl Into<String>) -> PyErr {
    pyo3::exceptions::PyValueError::new_err(message.into())
}

/// How many robot-steps run between two checks for signals (Ctrl-C): the chunk of
/// `phaseswarm-runs`' single runs, so `Simulation.run` and `run` answer an interrupt alike.
pub(crate) const ROBOT_STEPS_PER_SIGNAL_CHECK: usize =
    phaseswarm_runs::single::ROBOT_STEPS_PER_CHECK;

#[pymodule]
fn _phaseswarm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_function(wrap_pyfunction!(scenario::load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::narrow_passage, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::method_names, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::param_names, m)?)?;
    m.add_function(wrap_pyfunction!(qp::project, m)?)?;
    m.add_function(wrap_pyfunction!(qp::cbf_filter, m)?)?;
    m.add_function(wrap_pyfunction!(run::run_recorded, m)?)?;
    m.add_function(wrap_pyfunction!(run::bench_rust_steps, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(env::step_batch, m)?)?;
    m.add_function(wrap_pyfunction!(env::observe_batch, m)?)?;
    m.add_function(wrap_pyfunction!(env::shipped_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(env::render_rgb, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::run_study, m)?)?;
    Ok(())
}
