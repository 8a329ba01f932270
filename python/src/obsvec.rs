//! Each robot's local observation as a flat float32 vector: what the reinforcement-learning
//! environments (`crate::env`) and `Simulation.local_observations` read.
//!
//! Local observation of robot i (length `8 + 5 k + 3 m`): see the table in `crate::env`.

use crate::value_error;
use phaseswarm_core::Vec2;
use phaseswarm_core::observation::Observation;
use pyo3::prelude::*;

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
