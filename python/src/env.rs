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

use crate::simulation::Simulation;
use crate::value_error;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use phaseswarm_core::observation::Observation;
use phaseswarm_core::{StepOutcome, Vec2};
use pyo3::prelude::*;
use pyo3::types::PyList;
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

/// Length of one robot's observation vector.
pub fn obs_len(k: usize, m: usize) -> usize {
    8 + 5 * k + 3 * m
}

/// Robot `i`'s observation into `out` (length [`obs_len`]).
fn write_one(
    sim: &phaseswarm_core::Simulation,
    i: usize,
    k: usize,
    m: usize,
    obs: &mut Observation,
    order: &mut Vec<(f64, usize)>,
    out: &mut [f32],
) {
    out.fill(0.0);
    sim.observe(i, obs);
    let v = sim.velocities()[i];
    let phi = sim.phases()[i];
    out[0] = v.x as f32;
    out[1] = v.y as f32;
    out[2] = phi.cos() as f32;
    out[3] = phi.sin() as f32;
    let leader = i == sim.scenario().leader;
    out[4] = f32::from(u8::from(leader));
    let heading = if leader {
        Some(sim.leader_heading())
    } else {
        obs.leader_heading
    };
    if let Some(h) = heading.filter(|h| h.is_finite()) {
        out[5] = h.x as f32;
        out[6] = h.y as f32;
        out[7] = 1.0;
    }
    order.clear();
    order.extend(
        obs.neighbors
            .iter()
            .enumerate()
            .map(|(j, n)| (n.rel_position.norm_sq(), j)),
    );
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (slot, &(_, j)) in order.iter().take(k).enumerate() {
        let n = &obs.neighbors[j];
        let o = &mut out[8 + 5 * slot..8 + 5 * slot + 5];
        o[0] = n.rel_position.x as f32;
        o[1] = n.rel_position.y as f32;
        o[2] = n.rel_velocity.x as f32;
        o[3] = n.rel_velocity.y as f32;
        o[4] = 1.0;
    }
    order.clear();
    order.extend(
        obs.obstacles
            .iter()
            .enumerate()
            .map(|(j, o)| (o.rel_point.norm_sq(), j)),
    );
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let base = 8 + 5 * k;
    for (slot, &(_, j)) in order.iter().take(m).enumerate() {
        let p = obs.obstacles[j].rel_point;
        let o = &mut out[base + 3 * slot..base + 3 * slot + 3];
        o[0] = p.x as f32;
        o[1] = p.y as f32;
        o[2] = 1.0;
    }
}

/// Every robot's observation of `sim`, into `out` (N × [`obs_len`], row-major). Without fault
/// models (nothing sensed differs from the true state) and for small swarms it is computed
/// from the state directly, the same values as the sensor model's; otherwise from
/// `Simulation::observe`, robot by robot.
pub fn write_all(sim: &phaseswarm_core::Simulation, k: usize, m: usize, out: &mut [f32]) {
    if sim.scenario().faults.is_off() && sim.positions().len() <= DIRECT_BELOW {
        return write_all_direct(sim, k, m, out);
    }
    write_all_sensed(sim, k, m, out);
}

/// Up to this many robots the direct path tests every pair (N² work, cheap for small swarms).
const DIRECT_BELOW: usize = 256;

/// [`write_all`] through `Simulation::observe` (the sensor model with its fault models).
pub fn write_all_sensed(sim: &phaseswarm_core::Simulation, k: usize, m: usize, out: &mut [f32]) {
    let d = obs_len(k, m);
    let mut obs = Observation::default();
    let mut order = Vec::new();
    for (i, row) in out.chunks_exact_mut(d).enumerate() {
        write_one(sim, i, k, m, &mut obs, &mut order, row);
    }
}

/// [`write_all`] from the true state: robots j ≠ i with ‖x_j − x_i‖² ≤ r_v², obstacles whose
/// nearest surface point is within r_v (as the sensor model decides).
fn write_all_direct(sim: &phaseswarm_core::Simulation, k: usize, m: usize, out: &mut [f32]) {
    let d = obs_len(k, m);
    let sc = sim.scenario();
    let r_v = sc.params.visible_range;
    let r2 = r_v * r_v;
    let (p, v, phases) = (sim.positions(), sim.velocities(), sim.phases());
    let leader = sc.leader;
    let heading = sim.leader_heading();
    let mut near: Vec<(f64, usize)> = Vec::new();
    let mut points: Vec<(f64, usize, Vec2)> = Vec::new();
    for (i, row) in out.chunks_exact_mut(d).enumerate() {
        row.fill(0.0);
        let xi = p[i];
        row[0] = v[i].x as f32;
        row[1] = v[i].y as f32;
        row[2] = phases[i].cos() as f32;
        row[3] = phases[i].sin() as f32;
        row[4] = f32::from(u8::from(i == leader));
        near.clear();
        for (j, &xj) in p.iter().enumerate() {
            if j != i {
                let d2 = (xj - xi).norm_sq();
                // As the sensor model: not ‖x_j − x_i‖² > r_v² (a NaN is seen, as there).
                if d2 <= r2 || d2.is_nan() {
                    near.push((d2, j));
                }
            }
        }
        let sees_leader = i == leader || near.iter().any(|&(_, j)| j == leader);
        if sees_leader && heading.is_finite() {
            row[5] = heading.x as f32;
            row[6] = heading.y as f32;
            row[7] = 1.0;
        }
        near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (slot, &(_, j)) in near.iter().take(k).enumerate() {
            let (rp, rv) = (p[j] - xi, v[j] - v[i]);
            let o = &mut row[8 + 5 * slot..8 + 5 * slot + 5];
            o[0] = rp.x as f32;
            o[1] = rp.y as f32;
            o[2] = rv.x as f32;
            o[3] = rv.y as f32;
            o[4] = 1.0;
        }
        if m > 0 {
            points.clear();
            for (j, ob) in sc.obstacles.iter().enumerate() {
                if ob.distance_lower_bound(xi) > r_v {
                    continue;
                }
                let s = ob.nearest(xi);
                if s.distance <= r_v {
                    let rel = s.point - xi;
                    points.push((rel.norm_sq(), j, rel));
                }
            }
            points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let base = 8 + 5 * k;
            for (slot, &(_, _, rel)) in points.iter().take(m).enumerate() {
                let o = &mut row[base + 3 * slot..base + 3 * slot + 3];
                o[0] = rel.x as f32;
                o[1] = rel.y as f32;
                o[2] = 1.0;
            }
        }
    }
}

/// Checked neighbour and obstacle counts.
pub fn check_counts(k: usize, m: usize) -> PyResult<()> {
    if k > 1024 || m > 1024 {
        return Err(value_error(format!(
            "neighbors = {k}, obstacles = {m}: at most 1024 each"
        )));
    }
    Ok(())
}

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
