//! The per-robot machinery of the decide and apply stages: per-thread scratch, the read-only
//! context every robot decides from, the x order of small swarms and the integration of a slice
//! of robots.

use super::faults::{FaultRuntime, failed_decision};
use crate::controller::{Controller, Decision};
use crate::dynamics::Discretization;
use crate::faults::actuation::Plant;
use crate::faults::{FaultModel, FaultTally, Seen, StepFacts};
use crate::geometry::Vec2;
use crate::metrics::DecisionTally;
use crate::neighbors::{NeighborGrid, ObstacleIndex};
use crate::observation::Observation;
use crate::qp::HalfPlane;
use crate::record::QpTag;
use crate::robust::Memory;
use crate::sense::{ScanTable, SensorModel, Snapshot};

/// Per-thread scratch space of the decide stage.
///
/// Aligned to 128 bytes (two cache lines, what adjacent-line prefetchers pair up), so that the
/// scratch of two threads, which sit side by side in the simulation's `Vec`, never share a
/// cache line: each thread updates its `Vec` lengths and minima for every robot it decides, and
/// a shared line would bounce between the cores at every update (false sharing).
#[derive(Debug, Default)]
#[repr(align(128))]
pub(super) struct Scratch {
    pub(super) observation: Observation,
    pub(super) rows: Vec<HalfPlane>,
    /// Candidate neighbours of [`SensorModel::observe_scan`].
    pub(super) cand: Vec<(Vec2, u32)>,
    /// Smallest squared pair distance sensed this step.
    pub(super) pair_sq: f64,
    /// Smallest obstacle clearance sensed this step.
    pub(super) clearance: f64,
    /// Neighbours sensed this step (summed over robots).
    pub(super) neighbors: u64,
    /// Grid candidates of one robot (fault models only).
    pub(super) ids: Vec<u32>,
    /// What the fault models counted this step.
    pub(super) tally: FaultTally,
    /// What this thread's decisions did with the QP and the input limit this step.
    pub(super) decisions: DecisionTally,
}

impl Scratch {
    pub(super) fn reset(&mut self) {
        self.pair_sq = f64::INFINITY;
        self.clearance = f64::INFINITY;
        self.neighbors = 0;
        self.tally = FaultTally::default();
        self.decisions = DecisionTally::default();
    }

    /// Count what `self.observation` sensed (before any noise): its neighbours, its smallest
    /// `‖x_ij‖²` and obstacle distance.
    #[inline]
    fn note_observation(&mut self) {
        let obs = &self.observation;
        for nb in &obs.neighbors {
            self.pair_sq = self.pair_sq.min(nb.rel_position.norm_sq());
        }
        for o in &obs.obstacles {
            self.clearance = self.clearance.min(o.distance);
        }
        self.neighbors += obs.neighbors.len() as u64;
    }
}

/// What every robot's decision reads: the snapshot and the shared, read-only configuration.
pub(super) struct DecideContext<'a> {
    pub(super) snapshot: Snapshot<'a>,
    pub(super) grid: &'a NeighborGrid,
    /// Small swarms: robots sorted by position x, scanned by [`SensorModel::observe_scan`];
    /// empty when the grid is used.
    pub(super) by_x: &'a [u32],
    /// Small swarms: who sees whom, for `by_x` ([`crate::sense::ScanTable`]).
    pub(super) scan: &'a ScanTable,
    pub(super) obstacle_index: &'a ObstacleIndex,
    /// [`super::Simulation::sensor`].
    pub(super) sensor: SensorModel,
    pub(super) controller: &'a Controller,
    pub(super) leader_progress: f64,
    pub(super) memories: &'a [Memory],
    pub(super) step: usize,
    /// The caller's nominal inputs for this step ([`super::Simulation::step_with_nominal`]);
    /// empty: Eq. (14).
    pub(super) nominal: &'a [Vec2],
    /// Phase messages and failures (`None`: both off).
    pub(super) faults: Option<&'a FaultRuntime>,
    /// What the fault models' hooks read of this step.
    pub(super) facts: StepFacts<'a>,
    /// Sensing noise (`[faults.noise]`), added to each observation after the sensed
    /// distances are taken ([`crate::faults::noise`]).
    pub(super) noise: &'a crate::faults::Noise,
}

impl DecideContext<'_> {
    #[inline]
    pub(super) fn decide_one(&self, i: usize, scratch: &mut Scratch) -> Decision {
        let w = &self.snapshot;
        // `Some`: the observation the scan table built; `None`: it is in `scratch.observation`.
        let (built, failed) = match self.faults {
            Some(f) => {
                let failed = self.observe_with(f, i, scratch);
                scratch.note_observation();
                (None, failed)
            }
            None => (self.observe(i, scratch), false),
        };
        let own = super::own_state(w, i, self.leader_progress, self.memories[i], self.step);
        if let (Some(o), Some(terms), None) = (built, self.scan.pair_terms(i), self.nominal.get(i))
        {
            // The table's observation, as sensed, with each pair's terms computed once for
            // both robots (built only without sensing noise).
            return self
                .controller
                .decide_shared(&own, o, terms, &mut scratch.rows);
        }
        let obs = match built {
            Some(o) if !self.noise.is_on() => o,
            _ => {
                if let Some(o) = built {
                    scratch.observation.copy_from(o);
                }
                self.add_noise(i, scratch);
                &scratch.observation
            }
        };
        if failed {
            return failed_decision(own.progress, own.memory);
        }
        match self.nominal.get(i) {
            Some(&u_hat) => self.controller.filter(&own, obs, u_hat, &mut scratch.rows),
            None => self.controller.decide(&own, obs, &mut scratch.rows),
        }
    }

    /// Robot `i`'s observation under the fault models of `f`, in `scratch.observation`: sensed
    /// as without faults (through [`SensorModel::observe_scan`] or the grid, which also give each
    /// neighbour's index), then [`FaultRuntime::observe`]. Returns whether `i`'s controller is
    /// off.
    pub(super) fn observe_with(&self, f: &FaultRuntime, i: usize, scratch: &mut Scratch) -> bool {
        let w = &self.snapshot;
        let Scratch {
            observation: obs,
            cand,
            ids,
            tally,
            ..
        } = scratch;
        if self.by_x.is_empty() {
            ids.clear();
            self.grid
                .for_each_candidate(w.positions[i], |j| ids.push(j as u32));
            self.sensor
                .observe_listed(w, i, ids, self.obstacle_index, cand, obs);
        } else {
            self.sensor
                .observe_scan(w, i, self.by_x, self.scan, self.obstacle_index, cand, obs);
        }
        f.observe(&self.facts, i, obs, cand, tally)
    }

    /// The sensing noise's [`FaultModel::observe`] on `scratch.observation`.
    #[inline]
    pub(super) fn add_noise(&self, i: usize, scratch: &mut Scratch) {
        let mut seen = Seen {
            at: &self.facts,
            robot: i,
            observation: &mut scratch.observation,
            neighbors: &mut scratch.cand,
            tally: &mut scratch.tally,
        };
        self.noise.observe(&(), &mut seen);
    }

    /// Robot `i`'s observation without fault models, counted in `scratch` (what it sensed,
    /// before noise): the one the scan table built ([`ScanTable::rebuild_observing`]), or
    /// `None` when it was sensed into `scratch.observation`.
    #[inline]
    fn observe<'s>(&'s self, i: usize, scratch: &mut Scratch) -> Option<&'s Observation> {
        let w = &self.snapshot;
        if self.by_x.is_empty() {
            self.sensor.observe_indexed(
                w,
                i,
                self.grid,
                self.obstacle_index,
                &mut scratch.observation,
            );
            scratch.note_observation();
            return None;
        }
        let Some((pair_sq, clearance)) = self.scan.sensed_minima() else {
            self.observe_scan(i, scratch);
            scratch.note_observation();
            return None;
        };
        // The table's minima are over every robot's observation (the same values each robot's
        // records give, taken once per pair): folding them in for each robot is idempotent.
        scratch.pair_sq = scratch.pair_sq.min(pair_sq);
        scratch.clearance = scratch.clearance.min(clearance);
        let built = self.scan.observation(i);
        if built.is_none() {
            self.observe_scan(i, scratch);
        }
        let n = built.map_or(&scratch.observation, |o| o).neighbors.len();
        scratch.neighbors += n as u64;
        built
    }

    /// Robot `i` sensed from the scan table into `scratch.observation`.
    #[inline]
    fn observe_scan(&self, i: usize, scratch: &mut Scratch) {
        self.sensor.observe_scan_fast(
            &self.snapshot,
            i,
            self.scan,
            self.obstacle_index,
            &mut scratch.cand,
            &mut scratch.observation,
        );
    }
}

/// Keep `order` a permutation of the robots sorted by position x (only a speed hint for
/// [`SensorModel::observe_scan`], whose result does not depend on it). Robots move little per
/// step, so the insertion sort from the previous order is about N comparisons.
pub(super) fn sort_by_x(order: &mut Vec<u32>, positions: &[Vec2]) {
    if order.len() != positions.len() {
        order.clear();
        order.extend(0..positions.len() as u32);
    }
    let x = |j: u32| positions[j as usize].x;
    let Some(&first) = order.first() else {
        return;
    };
    // The x of `order[k - 1]`: after step k − 1 it is the largest of the sorted part, and a
    // robot moved down leaves it in place (the one it passes moves up into slot k).
    let mut last = x(first);
    for k in 1..order.len() {
        let item = order[k];
        let xi = x(item);
        // `<` is false for NaN: any order is fine.
        let moves = xi < last;
        if !moves {
            last = xi;
            continue;
        }
        let mut j = k;
        while j > 0 && xi < x(order[j - 1]) {
            order[j] = order[j - 1];
            j -= 1;
        }
        order[j] = item;
    }
}

/// Swarms this large are integrated on the thread pool (when there is one) by
/// [`super::Simulation::apply`] when it has to integrate itself (see [`Next`]).
pub(super) const PARALLEL_APPLY_MIN: usize = 4096;

/// What robots are integrated with: the model's discretization and, with actuation error
/// (`faults.actuation`), the true plant of step `step`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Dynamics<'a> {
    pub(super) model: &'a Discretization,
    pub(super) plant: Option<&'a Plant>,
    pub(super) step: usize,
}

/// One robot's (robot `i`'s) state after one period with decision `d`: Eq. (1) over Tc by the
/// model's discretization (or the true plant's), the phase advanced by Tc·φ̇; and whether that
/// state is finite. The one definition of the integration, used in place ([`integrate`]) and
/// into the next-state buffers ([`decide_and_integrate`]).
#[inline(always)]
fn integrate_one(
    dy: &Dynamics<'_>,
    tc: f64,
    i: usize,
    x: Vec2,
    v: Vec2,
    phase: f64,
    d: &Decision,
) -> (Vec2, Vec2, f64, bool) {
    let (x, v) = match dy.plant {
        None => dy.model.step(x, v, d.input),
        Some(plant) => plant.step(dy.model, dy.step, i, x, v, d.input, d.qp == QpTag::Failed),
    };
    let phase = phase + tc * d.phase_rate;
    (
        x,
        v,
        phase,
        x.is_finite() && v.is_finite() && phase.is_finite(),
    )
}

/// Integrate robots `first..` (`x, v, phase`) with their decisions `d` over one period; the index
/// (in these slices) of the first robot whose state became non-finite, if any.
pub(super) fn integrate(
    dy: &Dynamics<'_>,
    tc: f64,
    first: usize,
    xs: &mut [Vec2],
    vs: &mut [Vec2],
    phases: &mut [f64],
    ds: &[Decision],
) -> Option<usize> {
    let mut bad = None;
    for (i, (((x, v), phase), d)) in xs
        .iter_mut()
        .zip(vs.iter_mut())
        .zip(phases.iter_mut())
        .zip(ds)
        .enumerate()
    {
        let finite;
        (*x, *v, *phase, finite) = integrate_one(dy, tc, first + i, *x, *v, *phase, d);
        if bad.is_none() && !finite {
            bad = Some(i);
        }
    }
    bad
}

/// The state after the current step, integrated by the decide stage robot by robot (a second
/// buffer of each per-robot state; [`super::Simulation::apply`] swaps it in).
///
/// Deciding robot `i` reads only the snapshot of step k, and integrating `i` needs only `i`'s
/// own state and decision, so each of decide's chunks can integrate its robots right after
/// deciding them, while the decision and the robot's state are still in the core's cache:
/// one pass over the swarm and one fork-join fewer per step. The result is the in-place
/// integration's bit for bit (the same [`integrate_one`] on the same inputs).
#[derive(Debug, Clone, Default)]
pub(super) struct Next {
    pub(super) positions: Vec<Vec2>,
    pub(super) velocities: Vec<Vec2>,
    pub(super) phases: Vec<f64>,
    pub(super) memories: Vec<Memory>,
    /// `Some((k, bad))` once the decide stage of step `k` has filled the buffers from the
    /// current state and decisions (`bad`: the first robot whose next state is not finite);
    /// `None` when they are stale (anything that changes the state between decide and apply
    /// clears it, and apply then integrates in place).
    pub(super) ready: Option<(usize, Option<usize>)>,
}

impl Next {
    /// Size the buffers for `n` robots (allocates only when `n` grows).
    pub(super) fn resize(&mut self, n: usize) {
        self.ready = None;
        self.positions.resize(n, Vec2::ZERO);
        self.velocities.resize(n, Vec2::ZERO);
        self.phases.resize(n, 0.0);
        self.memories.resize(n, Memory::default());
    }

    /// Heap bytes held by the buffers.
    pub(super) fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        self.positions.capacity() * size_of::<Vec2>()
            + self.velocities.capacity() * size_of::<Vec2>()
            + self.phases.capacity() * size_of::<f64>()
            + self.memories.capacity() * size_of::<Memory>()
    }
}

/// One chunk of the next-state buffers: robots `first..first + len` ([`Next`]).
pub(super) struct NextChunk<'a> {
    pub(super) positions: &'a mut [Vec2],
    pub(super) velocities: &'a mut [Vec2],
    pub(super) phases: &'a mut [f64],
    pub(super) memories: &'a mut [Memory],
}

/// Decide robots `first..first + ds.len()` into `ds` and integrate each into `next` (the same
/// robots); the index (in the swarm) of the first robot whose next state is not finite.
pub(super) fn decide_and_integrate(
    ctx: &DecideContext<'_>,
    dy: &Dynamics<'_>,
    tc: f64,
    first: usize,
    ds: &mut [Decision],
    next: NextChunk<'_>,
    scratch: &mut Scratch,
) -> Option<usize> {
    let w = &ctx.snapshot;
    let mut bad = None;
    for (k, (((d, x), v), (phase, m))) in ds
        .iter_mut()
        .zip(next.positions)
        .zip(next.velocities)
        .zip(next.phases.iter_mut().zip(next.memories))
        .enumerate()
    {
        let i = first + k;
        *d = ctx.decide_one(i, scratch);
        scratch.decisions.note(
            d.qp == QpTag::Relaxed,
            d.relaxation,
            d.at_limit,
            d.limit_relaxed,
        );
        let finite;
        (*x, *v, *phase, finite) =
            integrate_one(dy, tc, i, w.positions[i], w.velocities[i], w.phases[i], d);
        *m = d.memory;
        if bad.is_none() && !finite {
            bad = Some(i);
        }
    }
    bad
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hash::splitmix64;

    /// `sort_by_x` gives the order the plain insertion sort gives (every step comparing with
    /// the robot before), from any previous order: sorted by x, ties and NaN kept in place.
    #[test]
    fn sort_by_x_is_the_insertion_sort() {
        let plain = |order: &mut Vec<u32>, positions: &[Vec2]| {
            if order.len() != positions.len() {
                order.clear();
                order.extend(0..positions.len() as u32);
            }
            let x = |j: &u32| positions[*j as usize].x;
            crate::observation::insertion_sort_by(order, |a, b| x(a) < x(b));
        };
        let mut st = 5u64;
        let mut draw = || {
            st = splitmix64(st);
            (st >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..100 {
            let n = trial % 40;
            let mut pos: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new((draw() * 8.0).floor() * 0.5, draw()))
                .collect();
            let (mut fast, mut slow) = (Vec::new(), Vec::new());
            // Robots move between steps: each sort starts from the last one's order.
            for step in 0..6 {
                for p in &mut pos {
                    p.x += (draw() * 4.0).floor() * 0.25 - 0.5;
                }
                if trial % 7 == 3 && n > 2 && step == 3 {
                    pos[n / 2].x = f64::NAN;
                }
                sort_by_x(&mut fast, &pos);
                plain(&mut slow, &pos);
                assert_eq!(fast, slow, "trial {trial}, step {step}");
                if pos.iter().all(|p| p.x.is_finite()) {
                    assert!(
                        fast.windows(2)
                            .all(|w| pos[w[0] as usize].x <= pos[w[1] as usize].x)
                    );
                }
            }
            let mut sorted = fast.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..n as u32).collect::<Vec<_>>(), "a permutation");
        }
    }
}
