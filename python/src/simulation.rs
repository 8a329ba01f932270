//! `phaseswarm.Simulation`: a running simulation stepped from Python.

use crate::arrays::{read_vec2_rows, vec2_array};
use crate::scenario::Scenario;
use crate::{ROBOT_STEPS_PER_SIGNAL_CHECK, value_error};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use phaseswarm_core::{RunMetrics, StepOutcome, Vec2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A simulation of one scenario, stepped by `step` (or run to its end by `run`).
///
/// `Simulation(scenario, threads=1)`: `threads` worker threads step the robots (the results are
/// identical for any count; more than 1 pays off only for thousands of robots). Arrays are numpy
/// copies: per-robot vectors have shape (N, 2) for N robots, per-robot scalars shape (N,).
#[pyclass(module = "phaseswarm")]
pub struct Simulation {
    pub(crate) sim: phaseswarm_core::Simulation,
    pub(crate) finished: bool,
    /// The caller's nominal inputs of the current step (reused buffer).
    pub(crate) nominal: Vec<Vec2>,
}


/// The metric keys of `summary.json` (the same names and values).
pub fn metrics_dict<'py>(py: Python<'py>, m: &RunMetrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("min_pair_distance", m.min_pair_distance.value)?;
    d.set_item("min_pair_distance_time", m.min_pair_distance.t)?;
    d.set_item("min_obstacle_clearance", m.min_obstacle_clearance.value)?;
    d.set_item("min_obstacle_clearance_time", m.min_obstacle_clearance.t)?;
    d.set_item("success_time", m.success_time)?;
    d.set_item("stall_time", m.stall_time)?;
    d.set_item("final_center_distance", m.final_center_distance)?;
    d.set_item("qp_relaxed_count", m.qp_relaxed_count)?;
    d.set_item("max_relaxation", m.max_relaxation)?;
    d.set_item("steps", m.steps)?;
    d.set_item("termination", m.termination.to_string())?;
    d.set_item("ended", m.termination.ended())?;
    Ok(d)
}

impl Simulation {
    /// Up to `n` plain steps with the GIL released, checking for signals between chunks.
    fn advance(&mut self, py: Python<'_>, n: usize) -> PyResult<()> {
        let robots = self.sim.positions().len().max(1);
        let chunk = (ROBOT_STEPS_PER_SIGNAL_CHECK / robots).max(1);
        let mut left = n;
        while left > 0 && !self.finished {
            let k = left.min(chunk);
            let sim = &mut self.sim;
            let finished = py.detach(|| (0..k).any(|_| sim.step(&mut ()) == StepOutcome::Finished));
            self.finished = finished;
            left -= k;
            py.check_signals()?;
        }
        Ok(())
    }
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (scenario, threads = 1, stop_when_decided = None))]
    fn new(
        py: Python<'_>,
        scenario: &Scenario,
        threads: usize,
        stop_when_decided: Option<bool>,
    ) -> PyResult<Self> {
        let resolved = scenario.with_stop(stop_when_decided);
        let mut sim = phaseswarm_core::Simulation::new(&resolved).map_err(|e| {
            // The spec resolved, so this is unreachable in practice; report it as the file would.
            crate::scenario::scenario_error(py, &scenario.spec.error_at(&e.key, e.reason))
        })?;
        sim.set_threads(threads)
            .map_err(|e| value_error(format!("threads = {threads}: {e}")))?;
        Ok(Simulation {
            sim,
            finished: false,
            nominal: Vec::new(),
        })
    }

    /// Advance `n` control steps (default 1); returns whether the run goes on (`False` once the
    /// last step, duration / Tc, has been measured or a state became non-finite).
    ///
    /// `nominal` (shape (N, 2) in N, newtons; only with `n = 1`) replaces Eq. (14)'s nominal
    /// input û of every robot for this step; the per-robot CBF-QP still filters it. `n` < 0
    /// raises `ValueError`.
    #[pyo3(signature = (n = 1, nominal = None))]
    fn step(
        &mut self,
        py: Python<'_>,
        n: i128,
        nominal: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        let n = usize::try_from(n)
            .map_err(|_| value_error(format!("step: n must be a number of steps >= 0, got {n}")))?;
        let Some(nominal) = nominal else {
            self.advance(py, n)?;
            return Ok(!self.finished);
        };
        if n != 1 {
            return Err(value_error(format!(
                "step: nominal is given for one step at a time (n = 1), got n = {n}"
            )));
        }
        let robots = self.sim.positions().len();
        read_vec2_rows(nominal, "nominal", Some(robots), &mut self.nominal)?;
        if self.finished {
            return Ok(false);
        }
        let (sim, u) = (&mut self.sim, &self.nominal);
        let outcome = py
            .detach(|| sim.step_with_nominal(u, &mut ()))
            .map_err(|e| value_error(format!("nominal: {e}")))?;
        self.finished = outcome == StepOutcome::Finished;
        Ok(!self.finished)
    }

    /// Step until the run has finished (GIL released; Ctrl-C raises `KeyboardInterrupt` between
    /// steps, leaving the simulation where it stopped).
    fn run_to_end(&mut self, py: Python<'_>) -> PyResult<()> {
        self.advance(py, usize::MAX)
    }

    /// The same as `run_to_end`: step until the run has finished.
    fn run(&mut self, py: Python<'_>) -> PyResult<()> {
        self.advance(py, usize::MAX)
    }

    /// Whether the run has finished.
    #[getter]
    fn finished(&self) -> bool {
        self.finished
    }
    /// Current step index k.
    #[getter]
    fn step_index(&self) -> usize {
        self.sim.step_index()
    }
    /// Current time k·Tc (s).
    #[getter]
    fn time(&self) -> f64 {
        self.sim.time()
    }
    /// Number of robots.
    #[getter]
    fn n_robots(&self) -> usize {
        self.sim.positions().len()
    }
    /// Index of the leader.
    #[getter]
    fn leader(&self) -> usize {
        self.sim.scenario().leader
    }
    /// The scenario being run.
    #[getter]
    fn scenario(&self, py: Python<'_>) -> PyResult<Scenario> {
        let spec = phaseswarm_scenario::ScenarioSpec::new(self.sim.scenario().clone(), 0.0);
        Scenario::from_spec(py, spec)
    }
    /// Positions, shape (N, 2), in m: a copy.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        vec2_array(py, self.sim.positions().iter().copied())
    }
    /// Velocities, shape (N, 2), in m/s: a copy.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        vec2_array(py, self.sim.velocities().iter().copied())
    }
    /// Phases φ_i, shape (N,), in rad: a copy.
    #[getter]
    fn phases<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sim.phases())
    }
    /// Inputs u_i decided at the current step (after the QP), shape (N, 2), in newtons.
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        vec2_array(py, self.sim.decisions().iter().map(|d| d.input))
    }
    /// Nominal inputs û_i of the current step (Eq. 14, or the caller's), shape (N, 2), in
    /// newtons.
    #[getter]
    fn nominal_inputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        vec2_array(py, self.sim.decisions().iter().map(|d| d.nominal))
    }
    /// QP outcome per robot at the current step: `"solved"`, `"relaxed"`, `"none"` (no QP,
    /// method `forces`) or `"failed"` (a failed robot, `[faults.failures]`), a numpy array of
    /// str.
    #[getter]
    fn qp_status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let names: Vec<&str> = self.sim.decisions().iter().map(|d| d.qp.name()).collect();
        py.import("numpy")?
            .call_method1("array", (PyList::new(py, names)?, "<U7"))
    }
    /// The QP relaxation t* per robot at the current step (0 unless relaxed), shape (N,).
    #[getter]
    fn relaxations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let t: Vec<f64> = self.sim.decisions().iter().map(|d| d.relaxation).collect();
        PyArray1::from_vec(py, t)
    }
    /// Every robot's local observation now, float32 N × (8 + 5·neighbors + 3·obstacles): own
    /// velocity, cos/sin of its phase, a leader flag, the leader's heading when received, the
    /// `neighbors` nearest robots within r_v (relative position and velocity, mask) and the
    /// `obstacles` nearest obstacle points within r_v (relative position, mask).
    #[pyo3(signature = (neighbors = 6, obstacles = 2))]
    fn local_observations<'py>(
        &self,
        py: Python<'py>,
        neighbors: usize,
        obstacles: usize,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        crate::obsvec::check_counts(neighbors, obstacles)?;
        let n = self.sim.positions().len();
        let d = crate::obsvec::obs_len(neighbors, obstacles);
        let mut flat = vec![0f32; n * d];
        crate::obsvec::write_all(&self.sim, neighbors, obstacles, &mut flat);
        PyArray1::from_vec(py, flat).reshape([n, d])
    }

    /// The leader's direction of movement (unit vector).
    #[getter]
    fn leader_heading(&self) -> (f64, f64) {
        let h = self.sim.leader_heading();
        (h.x, h.y)
    }

    /// The metrics so far, with the names and values `summary.json` gives them:
    /// min_pair_distance(_time), min_obstacle_clearance(_time), success_time, stall_time,
    /// final_center_distance, qp_relaxed_count, max_relaxation, steps, termination. The
    /// end-of-run keys (failure_mode, arrived_and_stayed, ...) are in `diagnosis`.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        metrics_dict(py, self.sim.metrics())
    }
    /// The failure diagnosis once the run has finished (`failure_mode`, `arrived_and_stayed`,
    /// ... as in `summary.json`), else `None`.
    #[getter]
    fn diagnosis<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(d) = self.sim.diagnosis() else {
            return Ok(None);
        };
        crate::run::diagnosis_dict(py, d).map(Some)
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation(scenario={:?}, robots={}, k={}, t={}, finished={})",
            self.sim.scenario().name,
            self.sim.positions().len(),
            self.sim.step_index(),
            self.sim.time(),
            self.finished
        )
    }
}
