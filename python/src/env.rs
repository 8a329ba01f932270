//! What the reinforcement-learning environments (`phaseswarm.pettingzoo`,
//! `phaseswarm.gymnasium`) need from Rust: each robot's local observation as a flat float32
//! vector, and many simulations stepped in one call with the GIL released, on threads across
//! simulations.
//!
//! Local observation of robot i (length `8 + 5 k + 3 m`), from exactly what the robot senses
//! within r_v (`Simulation::observe`, so sensing noise and failures act as in a run):
//!
//! | index | what |
//! |---|---|
//! | 0, 1 | own velocity (m/s) |
//! | 2, 3 | cos φ_i, sin φ_i (own phase) |
//! | 4 | 1 for the leader, else 0 |
//! | 5, 6, 7 | the leader's heading (unit x, y) and 1 when received (leader within r_v, or i is the leader), else 0, 0, 0 |
//! | 8 + 5 j … | neighbour j (the k nearest within r_v, nearest first): relative position x, y (m), relative velocity x, y (m/s), 1; zeros and mask 0 when fewer |
//! | 8 + 5 k + 3 l … | obstacle point l (the m nearest surface points within r_v): relative position x, y (m), 1; zeros when fewer |

use crate::obsvec::{check_counts, obs_len, write_all, write_all_sensed};
use crate::simulation::Simulation;
use crate::value_error;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use phaseswarm_core::{StepOutcome, Vec2};
use pyo3::prelude::*;
use pyo3::types::PyList;
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

/// Thread pools by size, made once.
fn pool(threads: usize) -> PyResult<Arc<rayon::ThreadPool>> {
    static POOLS: Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());
    let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, p)) = pools.iter().find(|(n, _)| *n == threads) {
        return Ok(p.clone());
    }
    let p = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| value_error(format!("threads = {threads}: {e}")))?,
    );
    pools.push((threads, p.clone()));
    Ok(p)
}

fn borrow_all<'py>(sims: &Bound<'py, PyList>) -> PyResult<Vec<PyRefMut<'py, Simulation>>> {
    sims.iter()
        .enumerate()
        .map(|(e, s)| {
            s.extract::<PyRefMut<'py, Simulation>>().map_err(|err| {
                value_error(format!(
                    "sims[{e}]: not a phaseswarm.Simulation, or given twice ({err})"
                ))
            })
        })
        .collect()
}

/// What [`step_batch`] returns: running (E,), centre (E × 2), intervention (E × N).
type StepBatch<'py> = (
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
);

/// Step every simulation of `sims` once with its nominal input `nominal[e]` (E × N × 2,
/// through every robot's CBF-QP), with the GIL released, on `threads` threads across
/// simulations. Finished simulations are left as they are. Returns `(running, center,
/// intervention)`: whether each goes on (E,), its swarm centre after the step (E × 2) and each
/// robot's ‖u_i − û_i‖ at the step (E × N).
#[pyfunction]
#[pyo3(signature = (sims, nominal, threads = 1))]
pub fn step_batch<'py>(
    py: Python<'py>,
    sims: &Bound<'py, PyList>,
    nominal: &Bound<'py, PyAny>,
    threads: usize,
) -> PyResult<StepBatch<'py>> {
    if threads == 0 {
        return Err(value_error("threads: must be at least 1"));
    }
    let mut guards = borrow_all(sims)?;
    let a = crate::arrays::float_array(nominal, "nominal")?;
    let shape = a.shape().to_vec();
    let n = guards.first().map_or(0, |g| g.sim.positions().len());
    if shape.len() != 3 || shape[0] != guards.len() || shape[1] != n || shape[2] != 2 {
        return Err(value_error(format!(
            "nominal: expected an array of shape ({}, {n}, 2) (one N × 2 input per simulation), got shape {}",
            guards.len(),
            crate::arrays::shape_text(&shape)
        )));
    }
    let view = a.as_array();
    for (e, g) in guards.iter_mut().enumerate() {
        if g.sim.positions().len() != n {
            return Err(value_error(format!(
                "sims[{e}] has {} robots, sims[0] {n}: a batch holds simulations of one size",
                g.sim.positions().len()
            )));
        }
        let buf = &mut g.nominal;
        buf.clear();
        for i in 0..n {
            let u = Vec2::new(view[[e, i, 0]], view[[e, i, 1]]);
            if !u.is_finite() {
                return Err(value_error(format!(
                    "nominal: [{e}, {i}] is ({}, {}); every value must be finite",
                    u.x, u.y
                )));
            }
            buf.push(u);
        }
    }
    drop(a);
    let pool = pool(threads)?;
    let e_count = guards.len();
    let mut work: Vec<&mut Simulation> = guards.iter_mut().map(|g| &mut **g).collect();
    let mut center = vec![0f64; 2 * e_count];
    let mut interv = vec![0f64; e_count * n];
    let results: Vec<Result<bool, String>> = py.detach(|| {
        pool.install(|| {
            work.par_iter_mut()
                .zip(center.par_chunks_mut(2))
                .zip(interv.par_chunks_mut(n.max(1)))
                .map(|((s, c), iv)| {
                    let running = if s.finished {
                        false
                    } else {
                        let out = s
                            .sim
                            .step_with_nominal(&s.nominal, &mut ())
                            .map_err(|e| e.to_string())?;
                        s.finished = out == StepOutcome::Finished;
                        !s.finished
                    };
                    let p = s.sim.positions();
                    let sum = p.iter().fold(Vec2::new(0.0, 0.0), |a, &b| a + b);
                    let k = p.len().max(1) as f64;
                    c[0] = sum.x / k;
                    c[1] = sum.y / k;
                    for (x, d) in iv.iter_mut().zip(s.sim.decisions()) {
                        *x = (d.input - d.nominal).norm();
                    }
                    Ok(running)
                })
                .collect()
        })
    });
    let mut running = Vec::with_capacity(results.len());
    for (e, r) in results.into_iter().enumerate() {
        running.push(r.map_err(|msg| value_error(format!("sims[{e}]: nominal: {msg}")))?);
    }
    Ok((
        PyArray1::from_vec(py, running),
        PyArray1::from_vec(py, center)
            .reshape([e_count, 2])?
            .into_any(),
        PyArray1::from_vec(py, interv)
            .reshape([e_count, n])?
            .into_any(),
    ))
}

/// Every robot's local observation in each simulation of `sims`: float32, E × N × D (see the
/// module docs for the layout), computed on `threads` threads with the GIL released.
/// `sensed = True` always goes through the sensor model (for tests: the direct path must
/// give the same values).
#[pyfunction]
#[pyo3(signature = (sims, neighbors = 6, obstacles = 2, threads = 1, sensed = false))]
pub fn observe_batch<'py>(
    py: Python<'py>,
    sims: &Bound<'py, PyList>,
    neighbors: usize,
    obstacles: usize,
    threads: usize,
    sensed: bool,
) -> PyResult<Bound<'py, PyAny>> {
    check_counts(neighbors, obstacles)?;
    if threads == 0 {
        return Err(value_error("threads: must be at least 1"));
    }
    let guards = borrow_all(sims)?;
    let n = guards.first().map_or(0, |g| g.sim.positions().len());
    if let Some(e) = guards.iter().position(|g| g.sim.positions().len() != n) {
        return Err(value_error(format!(
            "sims[{e}] has {} robots, sims[0] {n}: a batch holds simulations of one size",
            guards[e].sim.positions().len()
        )));
    }
    let d = obs_len(neighbors, obstacles);
    let mut flat = vec![0f32; guards.len() * n * d];
    let work: Vec<&phaseswarm_core::Simulation> = guards.iter().map(|g| &g.sim).collect();
    let pool = pool(threads)?;
    py.detach(|| {
        pool.install(|| {
            flat.par_chunks_mut((n * d).max(1))
                .zip(work.par_iter())
                .for_each(|(out, sim)| {
                    if sensed {
                        write_all_sensed(sim, neighbors, obstacles, out)
                    } else {
                        write_all(sim, neighbors, obstacles, out)
                    }
                });
        })
    });
    let e = guards.len();
    Ok(PyArray1::from_vec(py, flat).reshape([e, n, d])?.into_any())
}

/// The TOML text of a scene shipped in the repository's `scenarios/` (`narrow-passage`,
/// `course-slalom`, `course-forest`).
#[pyfunction]
pub fn shipped_scenario(name: &str) -> PyResult<&'static str> {
    Ok(match name {
        "narrow-passage" => include_str!("../../scenarios/narrow-passage.toml"),
        "course-slalom" => include_str!("../../scenarios/course-slalom.toml"),
        "course-forest" => include_str!("../../scenarios/course-forest.toml"),
        other => {
            return Err(value_error(format!(
                "no shipped scene `{other}`: narrow-passage, course-slalom, course-forest"
            )));
        }
    })
}

/// Draw the last of `frames` — a list of `(t, positions, velocities, phases, inputs)`, in time
/// order, the earlier ones for the trails — with phaseswarm's animation renderer: uint8,
/// height × width × 3.
#[pyfunction]
#[pyo3(signature = (scenario, frames, width = 640, height = 480))]
pub fn render_rgb<'py>(
    py: Python<'py>,
    scenario: &crate::scenario::Scenario,
    frames: &Bound<'py, PyList>,
    width: u32,
    height: u32,
) -> PyResult<Bound<'py, PyAny>> {
    use phaseswarm_core::{Frame, QpTag, RobotSample};
    let sc = &scenario.resolved;
    let n = sc.robots.len();
    let mut recorded = Vec::with_capacity(frames.len());
    let (mut p, mut v, mut u) = (Vec::new(), Vec::new(), Vec::new());
    for (k, item) in frames.iter().enumerate() {
        let (t, pos, vel, phases, inputs): (
            f64,
            Bound<'py, PyAny>,
            Bound<'py, PyAny>,
            Vec<f64>,
            Bound<'py, PyAny>,
        ) = item.extract().map_err(|e| {
            value_error(format!(
                "frames[{k}]: expected (t, positions, velocities, phases, inputs) ({e})"
            ))
        })?;
        crate::arrays::read_vec2_rows(&pos, "positions", Some(n), &mut p)?;
        crate::arrays::read_vec2_rows(&vel, "velocities", Some(n), &mut v)?;
        crate::arrays::read_vec2_rows(&inputs, "inputs", Some(n), &mut u)?;
        if phases.len() != n {
            return Err(value_error(format!(
                "frames[{k}]: {} phases for {n} robots",
                phases.len()
            )));
        }
        let tc = sc.params.control_period;
        recorded.push(Frame {
            step: (t / tc).round().max(0.0) as usize,
            t,
            leader: sc.leader,
            robots: (0..n)
                .map(|i| RobotSample {
                    position: p[i],
                    velocity: v[i],
                    phase: phases[i],
                    input: u[i],
                    qp: QpTag::Solved,
                })
                .collect(),
        });
    }
    let Some(last) = recorded.last().map(|f| f.t) else {
        return Err(value_error("frames: empty"));
    };
    let opts = phaseswarm_viz::animation::AnimationOptions {
        size: (width, height),
        title: format!("{} — {}, t = {last:.1} s", sc.name, sc.method.name()),
        ..Default::default()
    };
    let px = py
        .detach(|| phaseswarm_viz::animation::render_rgb_frame(sc, &recorded, last, &opts))
        .map_err(|e| value_error(e.to_string()))?;
    Ok(PyArray1::from_vec(py, px)
        .reshape([height as usize, width as usize, 3])?
        .into_any())
}
