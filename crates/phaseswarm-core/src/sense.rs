//! What one robot observes: the only place that reads other robots' state.
//!
//! Section 2.1: "the relative position and velocity with other robots and obstacles can be
//! measured within its visible region r_v"; Section 2.3: each robot observes its neighbours'
//! phases. A robot's [`Observation`] therefore holds, for every robot `j` with
//! `‖x_j − x_i‖ ≤ r_v`, the relative position `x_ij = x_j − x_i`, relative velocity, observed
//! phase `ⁱφ_j` and role, and for every obstacle whose surface is within `r_v`, its nearest
//! surface point relative to the robot with the local normal and curvature.
//!
//! Neighbours are stored in a canonical order (by relative position) so that a decision does not
//! depend on robot numbering: permuting robots leaves every decision bit-identical.

use crate::config::{Numerics, Role};
use crate::geometry::Vec2;
use crate::neighbors::{NeighborGrid, ObstacleIndex};
use crate::observation::insertion_sort_by;
pub use crate::observation::{NeighborObs, Observation, ObstacleObs};
use crate::obstacles::Obstacle;
use crate::oscillator;
use crate::pair::{PairModel, PairTerms};

/// A read-only snapshot of the swarm that sensing reads from.
#[derive(Debug, Clone, Copy)]
pub struct Snapshot<'a> {
    /// Positions.
    pub positions: &'a [Vec2],
    /// Velocities.
    pub velocities: &'a [Vec2],
    /// True phases.
    pub phases: &'a [f64],
    /// Index of the leader.
    pub leader: usize,
    /// The leader's direction of movement (unit), for Eq. (16).
    pub leader_heading: Vec2,
    /// Static obstacles.
    pub obstacles: &'a [Obstacle],
}

/// Swarms this small are scanned robot by robot instead of through the grid.
pub const BRUTE_FORCE_BELOW: usize = 48;

/// Which robots of a small swarm are within r_v of each other, for
/// [`SensorModel::observe_scan`]: for every robot a bit set over the positions (ranks) of a scan
/// order, built once per step from every pair, so each pair's distance is computed once instead
/// of once by each of the two robots.
///
/// Robot `order[r]` is marked visible from robot `i` exactly when `observe` would take it:
/// `j ≠ i` and not `‖x_j − x_i‖² > r_v²`. The pair is tested once, as `x_b − x_a` for ranks
/// `a < b`; the other robot's `x_a − x_b` is its exact negation (IEEE subtraction is
/// antisymmetric), with the same squared norm, so the two tests agree bit for bit.
#[derive(Debug, Clone, Default)]
pub struct ScanTable {
    /// 64-bit words per robot.
    words: usize,
    /// `visible[i * words + r / 64]` bit `r % 64`: robot `order[r]` is visible from robot `i`.
    visible: Vec<u64>,
    /// Scratch: the positions in scan order.
    in_order: Vec<Vec2>,
    /// The scan order the table was built for.
    order: Vec<u32>,
    /// By rank: the observation of robot `order[r]`, built with the table by
    /// [`ScanTable::rebuild_observing`] (kept, unread, after [`ScanTable::rebuild`]: its
    /// buffers are reused).
    observed: Vec<Observation>,
    /// By robot: its rank in `order`, where `observed` keeps its observation, or
    /// [`NOT_BUILT`] (none: the robot's records came out of canonical order, and
    /// [`SensorModel::observe_scan_fast`] must sense it; every robot after
    /// [`ScanTable::rebuild`]).
    slot: Vec<u32>,
    /// Scratch: velocities and phases in scan order.
    v_in_order: Vec<Vec2>,
    phase_in_order: Vec<f64>,
    /// By rank: each record's [`PairTerms`] (parallel to `observed[r].neighbors`), when the
    /// last [`ScanTable::rebuild_observing`] was asked for them.
    /// Flat, `n − 1` slots per rank (`terms_stride`): slot `k` of rank `r` holds the terms of
    /// `observed[r].neighbors[k]`.
    terms: Vec<PairTerms>,
    terms_stride: usize,
    /// Whether `terms` belong to the last rebuild.
    with_terms: bool,
    /// Whether the last rebuild was [`ScanTable::rebuild_observing`]'s.
    observing: bool,
    /// The smallest `‖x_j − x_i‖²` of a pair marked visible (∞ when none; a NaN is skipped).
    min_pair_sq: f64,
    /// The smallest obstacle distance in the observations built (∞ when none).
    min_clearance: f64,
}

impl ScanTable {
    /// Rebuild for `positions` scanned in `order` (a permutation of the robots) with range
    /// `visible_range`. Allocates only when the swarm grows.
    pub fn rebuild(&mut self, positions: &[Vec2], order: &[u32], visible_range: f64) {
        self.slot.clear();
        self.observing = false;
        self.with_terms = false;
        let n = order.len();
        let words = n.div_ceil(64);
        self.words = words;
        self.order.clear();
        self.order.extend_from_slice(order);
        self.visible.clear();
        self.visible.resize(positions.len() * words, 0);
        let r2 = visible_range * visible_range;
        if n <= 64 {
            self.rebuild_one_word(positions, order, r2);
            return;
        }
        for (a, &ia) in order.iter().enumerate() {
            let xa = positions[ia as usize];
            for (b, &ib) in order.iter().enumerate().skip(a + 1) {
                let rel = positions[ib as usize] - xa;
                // The test of `push_neighbor` (a NaN distance is "visible" there too).
                if rel.norm_sq() > r2 {
                    continue;
                }
                self.visible[ia as usize * words + b / 64] |= 1 << (b % 64);
                self.visible[ib as usize * words + a / 64] |= 1 << (a % 64);
            }
        }
    }

    /// [`ScanTable::rebuild`] for at most 64 robots (one word each), the same bits: the
    /// positions are copied in scan order, and when that order is sorted by x (as a simulation
    /// keeps it) the pairs of a robot stop at the first robot beyond r_v along x — every later
    /// one is beyond it too, since `dx = x_b − x_a` rounds monotonically in `x_b`, and then the
    /// rounded `‖x_b − x_a‖²` is at least the rounded `dx² > r_v²`. An unsorted order (or a NaN)
    /// tests every pair.
    fn rebuild_one_word(&mut self, positions: &[Vec2], order: &[u32], r2: f64) {
        let n = order.len();
        self.in_order.clear();
        self.in_order
            .extend(order.iter().map(|&j| positions[j as usize]));
        let xs = &self.in_order;
        let sorted = xs.windows(2).all(|w| w[0].x <= w[1].x);
        let mut by_rank = [0u64; 64];
        for a in 0..n {
            let xa = xs[a];
            let mut row = by_rank[a];
            for (b, xb) in xs.iter().enumerate().skip(a + 1) {
                let rel = *xb - xa;
                if sorted && rel.x * rel.x > r2 {
                    break;
                }
                // The test of `push_neighbor` (a NaN distance is "visible" there too).
                let far = rel.norm_sq() > r2;
                if !far {
                    row |= 1 << b;
                    by_rank[b] |= 1 << a;
                }
            }
            by_rank[a] = row;
        }
        for (r, &j) in order.iter().enumerate() {
            self.visible[j as usize] = by_rank[r];
        }
    }

    /// [`ScanTable::rebuild`] for `world`'s positions, and with it every robot's observation
    /// as [`SensorModel::observe_scan_fast`] gives it (bit for bit), built in the same pass over
    /// the pairs: each pair's distance is tested once, its records written for both robots,
    /// and no robot pays a sensing call of its own. Read back with
    /// [`ScanTable::observation`]; also kept: the smallest squared pair distance and obstacle
    /// distance sensed ([`ScanTable::sensed_minima`]). Swarms of more than 64 robots get the
    /// table alone (every robot then sensed by [`SensorModel::observe_scan_fast`]). Allocates
    /// only when the swarm's size changes.
    ///
    /// Why the observations are those of `observe_scan_fast`: in the pass, robot `order[a]`
    /// meets its neighbours in increasing rank — the pairs `(b, a)`, `b < a`, come in the outer
    /// loop's order, then the pairs `(a, b)`, `b > a`, in the inner loop's — which is the order
    /// in which `observe_scan_fast` reads them from the table's row of `order[a]`; each record
    /// is appended as `SensorModel::push_in_order` appends it (for a neighbour that is not
    /// the leader, the pass writes the record `push_record` writes), from the same
    /// values: `x_j − x_i` and `ẋ_j − ẋ_i` are computed in this direction for each robot of
    /// the pair, never negated (`−(+0)` is `−0`). A robot whose records leave the canonical
    /// order (the fast path's `false`) gets no observation here, and is sensed alone; the
    /// obstacles are those of `SensorModel::push_obstacles`. The unit tests compare every
    /// observation built with `observe`'s, on ties, NaN and unsorted orders.
    ///
    /// With `pairs` (the model's constants and the `exp` of Eq. 4), each record also gets its
    /// [`PairTerms`] ([`ScanTable::pair_terms`]), computed once per pair: [`PairTerms::of`] for
    /// the first robot's record and [`PairTerms::reversed`] for the other's.
    pub fn rebuild_observing(
        &mut self,
        world: &Snapshot<'_>,
        order: &[u32],
        sensor: &SensorModel,
        index: &ObstacleIndex,
        pairs: Option<(&PairModel, Numerics)>,
    ) {
        let n = order.len();
        if n > 64 || n != world.positions.len() {
            self.rebuild(world.positions, order, sensor.visible_range);
            return;
        }
        match pairs {
            None => self.observe_pairs::<false>(world, order, sensor, index, None, f64::exp),
            Some((m, Numerics::Exact)) => {
                self.observe_pairs::<true>(world, order, sensor, index, Some(m), f64::exp)
            }
            Some((m, Numerics::Fast)) => self.observe_pairs::<true>(
                world,
                order,
                sensor,
                index,
                Some(m),
                crate::fastmath::exp,
            ),
        }
    }

    /// [`ScanTable::rebuild_observing`] for at most 64 robots, with the records' terms when
    /// `TERMS` (`m` is then `Some`).
    #[inline(always)]
    fn observe_pairs<const TERMS: bool>(
        &mut self,
        world: &Snapshot<'_>,
        order: &[u32],
        sensor: &SensorModel,
        index: &ObstacleIndex,
        m: Option<&PairModel>,
        exp: impl Fn(f64) -> f64 + Copy,
    ) {
        let n = order.len();
        let world = &cut_to_one_length(world);
        self.words = 1;
        self.order.clear();
        self.order.extend_from_slice(order);
        self.visible.clear();
        self.visible.resize(n, 0);
        if self.observed.len() != n {
            // Room for every robot and obstacle at once: no allocation in later steps.
            self.observed.clear();
            self.observed.extend((0..n).map(|_| Observation {
                neighbors: Vec::with_capacity(n - 1),
                obstacles: Vec::with_capacity(world.obstacles.len()),
                ..Observation::default()
            }));
        }
        let stride = n.saturating_sub(1).max(1);
        if TERMS && self.terms.len() != n * stride {
            let zero = PairTerms {
                inv_r: 0.0,
                r: 0.0,
                n: Vec2::ZERO,
                spacing: Vec2::ZERO,
                budget: 0.0,
            };
            self.terms.clear();
            self.terms.resize(n * stride, zero);
        }
        self.terms_stride = stride;
        self.with_terms = TERMS;
        self.slot.clear();
        self.slot.resize(n, NOT_BUILT);
        // By rank: position, velocity, phase.
        self.in_order.resize(n, Vec2::ZERO);
        self.v_in_order.resize(n, Vec2::ZERO);
        self.phase_in_order.resize(n, 0.0);
        for (((&j, x), v), phase) in order
            .iter()
            .zip(&mut self.in_order[..n])
            .zip(&mut self.v_in_order[..n])
            .zip(&mut self.phase_in_order[..n])
        {
            let j = j as usize;
            (*x, *v, *phase) = (world.positions[j], world.velocities[j], world.phases[j]);
        }
        let xs = &self.in_order[..n];
        let vs = &self.v_in_order[..n];
        let phases = &self.phase_in_order[..n];
        let observed = &mut self.observed[..n];
        for o in observed.iter_mut() {
            o.clear();
        }
        let terms: &mut [PairTerms] = if TERMS { &mut self.terms } else { &mut [] };
        let sorted = xs.windows(2).all(|w| w[0].x <= w[1].x);
        // `usize::MAX`: the leader is not in `order` (no record is the leader's).
        let leader_rank = order
            .iter()
            .position(|&j| j as usize == world.leader)
            .unwrap_or(usize::MAX);
        let r2 = sensor.visible_range * sensor.visible_range;
        let mut by_rank = [0u64; 64];
        // By rank: the last x_ij.x written ([`SensorModel::push_in_order`]) and whether the
        // records are still in canonical order (once not, the rest of them do not matter).
        let mut last_x = [f64::NEG_INFINITY; 64];
        let mut in_order = [true; 64];
        let mut min_sq = f64::INFINITY;
        for a in 0..n {
            let (xa, va) = (xs[a], vs[a]);
            // The ranks b > a within r_v of rank a, then their records in increasing b.
            let later = if sorted {
                later_within::<true>(xs, a, r2)
            } else {
                later_within::<false>(xs, a, r2)
            };
            by_rank[a] |= later;
            let mut bits = later;
            while bits != 0 {
                let b = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                by_rank[b] |= 1 << a;
                let xb = xs[b];
                let rel = xb - xa;
                // `<`, not `f64::min`: a norm is never −0, and a NaN is skipped either way.
                let d = rel.norm_sq();
                if d < min_sq {
                    min_sq = d;
                }
                let back = xa - xb;
                if a == leader_rank || b == leader_rank {
                    // Through `push_record`, which knows the leader (Eq. 16).
                    let (ia, ib) = (order[a] as usize, order[b] as usize);
                    sensor.push_record(world, ib, rel, va, &mut observed[a]);
                    sensor.push_record(world, ia, back, vs[b], &mut observed[b]);
                } else {
                    let record = |rel, rel_velocity, phase| NeighborObs {
                        rel_position: rel,
                        rel_velocity,
                        phase,
                        role: Role::Follower,
                    };
                    let vb = vs[b];
                    observed[a].neighbors.push(record(rel, vb - va, phases[b]));
                    observed[b].neighbors.push(record(back, va - vb, phases[a]));
                }
                // The records' slots: the last of each robot's records.
                let (ka, kb) = (
                    observed[a].neighbors.len() - 1,
                    observed[b].neighbors.len() - 1,
                );
                let (ta, tb) = (a * stride, b * stride);
                if let (true, Some(m)) = (TERMS, m) {
                    let first = NeighborObs {
                        rel_position: rel,
                        rel_velocity: vs[b] - va,
                        phase: 0.0,
                        role: Role::Follower,
                    };
                    let t = PairTerms::of(&first, m, exp);
                    terms[ta + ka] = t;
                    terms[tb + kb] = t.reversed();
                }
                let (ra, rb) = if TERMS {
                    (ta..ta + ka + 1, tb..tb + kb + 1)
                } else {
                    (0..0, 0..0)
                };
                in_order[a] &= place_last::<TERMS>(
                    rel.x,
                    &mut last_x[a],
                    &mut observed[a].neighbors,
                    &mut terms[ra],
                );
                in_order[b] &= place_last::<TERMS>(
                    back.x,
                    &mut last_x[b],
                    &mut observed[b].neighbors,
                    &mut terms[rb],
                );
            }
        }
        let mut clearance = f64::INFINITY;
        for (r, &j) in order.iter().enumerate() {
            let j = j as usize;
            self.visible[j] = by_rank[r];
            if in_order[r] {
                self.slot[j] = r as u32;
            }
            let out = &mut observed[r];
            sensor.push_obstacles(world, xs[r], index, out);
            for o in &out.obstacles {
                clearance = clearance.min(o.distance);
            }
        }
        self.min_pair_sq = min_sq;
        self.min_clearance = clearance;
        self.observing = true;
    }

    /// Robot `i`'s observation from [`ScanTable::rebuild_observing`], if it built one.
    #[inline]
    pub fn observation(&self, i: usize) -> Option<&Observation> {
        self.observed.get(*self.slot.get(i)? as usize)
    }

    /// The [`PairTerms`] of robot `i`'s observation from [`ScanTable::rebuild_observing`]
    /// (one per neighbour, in order), if it built that observation with them.
    #[inline]
    pub fn pair_terms(&self, i: usize) -> Option<&[PairTerms]> {
        if !self.with_terms {
            return None;
        }
        let r = *self.slot.get(i)? as usize;
        let len = self.observed.get(r)?.neighbors.len();
        let start = r * self.terms_stride;
        self.terms.get(start..start + len)
    }

    /// What the observations of [`ScanTable::rebuild_observing`] sensed, over every robot
    /// (with or without an observation here): the smallest `‖x_ij‖²` of a neighbour and the
    /// smallest obstacle distance (∞ when none; NaN values skipped, as `f64::min` skips them).
    /// Every pair within r_v is in both robots' observations, so the first is the smallest
    /// over the pairs the table marks. `None` after [`ScanTable::rebuild`].
    #[inline]
    pub fn sensed_minima(&self) -> Option<(f64, f64)> {
        self.observing
            .then_some((self.min_pair_sq, self.min_clearance))
    }

    /// Robot `i`'s bits: bit `r % 64` of word `r / 64` is set when robot `order[r]` is
    /// visible from `i`.
    #[inline]
    fn row(&self, i: usize) -> &[u64] {
        &self.visible[i * self.words..(i + 1) * self.words]
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.visible.capacity() * std::mem::size_of::<u64>()
            + self.in_order.capacity() * std::mem::size_of::<Vec2>()
            + self.order.capacity() * std::mem::size_of::<u32>()
            + self.slot.capacity() * std::mem::size_of::<u32>()
            + self.v_in_order.capacity() * std::mem::size_of::<Vec2>()
            + self.phase_in_order.capacity() * std::mem::size_of::<f64>()
            + self.observed.capacity() * std::mem::size_of::<Observation>()
            + self.terms.capacity() * std::mem::size_of::<PairTerms>()
            + self
                .observed
                .iter()
                .map(|o| {
                    o.neighbors.capacity() * std::mem::size_of::<NeighborObs>()
                        + o.obstacles.capacity() * std::mem::size_of::<ObstacleObs>()
                })
                .sum::<usize>()
    }
}

/// [`ScanTable`]'s slot of a robot it has no observation of.
const NOT_BUILT: u32 = u32::MAX;

/// Sensing parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorModel {
    /// Visible range r_v (m).
    pub visible_range: f64,
    /// Phase-shift weight c of Eq. (16), or `None` when followers see true phases.
    pub phase_shift: Option<f64>,
    /// How `atan2` of Eq. (16) is computed ([`Numerics`]; `exact` by default).
    pub numerics: Numerics,
}

impl SensorModel {
    /// Fill `out` with what robot `i` observes in `world`, by brute force over all robots.
    pub fn observe(&self, world: &Snapshot<'_>, i: usize, out: &mut Observation) {
        self.observe_among(world, i, 0..world.positions.len(), out);
    }

    /// Fill `out` with what robot `i` observes, using a neighbour grid (cell ≥ r_v) and an
    /// obstacle index built for radius r_v. Gives exactly what [`SensorModel::observe`] gives.
    pub fn observe_indexed(
        &self,
        world: &Snapshot<'_>,
        i: usize,
        grid: &NeighborGrid,
        index: &ObstacleIndex,
        out: &mut Observation,
    ) {
        out.clear();
        let xi = world.positions[i];
        if world.positions.len() <= BRUTE_FORCE_BELOW {
            // Scanning a few robots beats walking grid cells; the set (and order) is the same.
            for j in 0..world.positions.len() {
                self.push_neighbor(world, i, j, out);
            }
            out.canonicalize();
        } else if !self.grid_in_order(world, i, grid, out) {
            self.grid_sorting(world, i, grid, out);
        }
        self.push_obstacles(world, xi, index, out);
    }

    /// The general grid path of [`SensorModel::observe_indexed`] (and the oracle of
    /// [`SensorModel::grid_in_order`]): the candidates of the 3 × 3 cells pushed in grid order
    /// and sorted (`out`'s neighbours replaced).
    #[cold]
    #[inline(never)]
    fn grid_sorting(
        &self,
        world: &Snapshot<'_>,
        i: usize,
        grid: &NeighborGrid,
        out: &mut Observation,
    ) {
        out.neighbors.clear();
        out.leader_heading = None;
        let xi = world.positions[i];
        grid.for_each_candidate(xi, |j| self.push_neighbor(world, i, j, out));
        out.canonicalize();
    }

    /// The fast grid path of [`SensorModel::observe_indexed`]: the robots of the 3 × 3 cells
    /// as three runs sorted by x ([`NeighborGrid::rows_by_x`]), merged by `x_ij.x` (which
    /// never decreases along a run: the rounded difference is monotone in `x_j.x`), the ones
    /// within r_v written as they come, ties in `x_ij.x` sunk by `x_ij.y` ([`sink_by_y`]) —
    /// the reasoning of [`SensorModel::observe_scan_fast`]: while the records are strictly
    /// increasing in (`x_ij.x`, `x_ij.y`) they are in the only order the canonical sort can
    /// give them, and they are the robots the general path keeps. `false` (`out` then holds a
    /// part of them) for the hashed layout, two robots at one relative position, a NaN, or
    /// runs out of order; the general path ([`SensorModel::grid_sorting`]) then decides.
    #[inline(always)]
    fn grid_in_order(
        &self,
        world: &Snapshot<'_>,
        i: usize,
        grid: &NeighborGrid,
        out: &mut Observation,
    ) -> bool {
        let world = &cut_to_one_length(world);
        let xi = world.positions[i];
        let Some(rows) = grid.rows_by_x(xi) else {
            return false;
        };
        let vi = world.velocities[i];
        let r2 = self.visible_range * self.visible_range;
        // The next robot of a run within r_v (the test of `push_neighbor`). The grid's
        // positions are finite (`rows_by_x`), so along a run x_ij.x never decreases: past the
        // first x_ij.x > 0 with x_ij.x² > r_v², every x_ij.x² is larger and `‖x_ij‖²`
        // (x² + y², rounded, never below x²) too — the run is done.
        let next = |row: &[u32], c: &mut usize| -> Option<(Vec2, usize)> {
            while let Some(&j) = row.get(*c) {
                *c += 1;
                let j = j as usize;
                let rel = world.positions[j] - xi;
                if rel.norm_sq() > r2 || j == i {
                    if rel.x > 0.0 && rel.x * rel.x > r2 {
                        *c = row.len();
                        return None;
                    }
                    continue;
                }
                return Some((rel, j));
            }
            None
        };
        let mut cur = [0usize; 3];
        let mut head = [
            next(rows[0], &mut cur[0]),
            next(rows[1], &mut cur[1]),
            next(rows[2], &mut cur[2]),
        ];
        let mut last_x = f64::NEG_INFINITY;
        loop {
            // The run whose head has the least x_ij.x (a NaN head is taken in its turn and
            // sends the robot to the general path).
            let mut k = 3;
            let mut kx = 0.0;
            for (r, h) in head.iter().enumerate() {
                if let Some((rel, _)) = h {
                    if k == 3 || rel.x < kx {
                        k = r;
                        kx = rel.x;
                    }
                }
            }
            if k == 3 {
                return true;
            }
            let Some((rel, j)) = head[k] else {
                return true;
            };
            head[k] = next(rows[k], &mut cur[k]);
            if !self.push_in_order(world, j, rel, vi, &mut last_x, out) {
                return false;
            }
        }
    }

    /// Append robot `j` ([`SensorModel::push_record`]) to records strictly increasing in
    /// (`x_ij.x`, `x_ij.y`) whose last `x_ij.x` is `last_x`, keeping them so: a tie in
    /// `x_ij.x` is sunk by `x_ij.y` ([`sink_by_y`]); `false` when that order cannot hold (a
    /// smaller `x_ij.x` — an unsorted order —, a NaN, a relative position seen twice).
    #[inline(always)]
    fn push_in_order(
        &self,
        world: &Snapshot<'_>,
        j: usize,
        rel: Vec2,
        vi: Vec2,
        last_x: &mut f64,
        out: &mut Observation,
    ) -> bool {
        if rel.x > *last_x {
            *last_x = rel.x;
            self.push_record(world, j, rel, vi, out);
            true
        } else if rel.x == *last_x {
            self.push_record(world, j, rel, vi, out);
            sink_by_y(&mut out.neighbors)
        } else {
            false
        }
    }

    /// What [`SensorModel::observe`] gives (bit for bit), for a small swarm scanned robot by
    /// robot in the order `order` (a permutation of all robots; the result does not depend on
    /// it), with the obstacles from `index` as in [`SensorModel::observe_indexed`]. `cand` is
    /// left holding (relative position, robot) of every neighbour in the observation's order
    /// (what the fault models read); [`SensorModel::observe_scan_fast`] gives the same
    /// observation without that list. `order` is the one `table` was built for (the table
    /// keeps a copy, which is what is read).
    #[allow(clippy::too_many_arguments)]
    pub fn observe_scan(
        &self,
        world: &Snapshot<'_>,
        i: usize,
        order: &[u32],
        table: &ScanTable,
        index: &ObstacleIndex,
        cand: &mut Vec<(Vec2, u32)>,
        out: &mut Observation,
    ) {
        debug_assert_eq!(order, &table.order[..], "a table built for another order");
        // The general path: the list is wanted here, and sorting it is what the fast path
        // would save.
        out.clear();
        self.scan_sorting(world, i, &table.order, table.row(i), cand, out);
        self.push_obstacles(world, world.positions[i], index, out);
    }

    /// What [`SensorModel::observe_scan`] gives in `out`, bit for bit, without listing the
    /// neighbours in `cand` (which is scratch space here).
    ///
    /// Why it is what [`SensorModel::observe`] gives: `observe` pushes the robots within r_v in
    /// index order and sorts them with a stable insertion sort on the canonical key, i.e. the
    /// result is ordered by (key, robot index), a total order on finite values, so the order
    /// they are found in does not matter. The robots within r_v are read from `table`, built
    /// for these positions, a scan order and this sensor's r_v ([`ScanTable::rebuild`]): they
    /// are the robots `observe` keeps, so only they are visited.
    ///
    /// The fast path: with the scan order sorted by position x (as a simulation keeps it), the
    /// neighbours arrive with `x_ij.x = x_j.x − x_i.x` non-decreasing (the rounded difference
    /// is monotone in `x_j.x`), and the records are written as they come. A neighbour whose
    /// `x_ij.x` equals the last one (a shared x — the mirrored lattice of the narrow passage
    /// keeps many for thousands of steps —, distinct x rounded to one difference, −0 and +0)
    /// is moved down among those by `x_ij.y`. While no two records share (`x_ij.x`,
    /// `x_ij.y`), that order is strict and total, so it is the only order the canonical sort
    /// can give: the velocity and index tie-breaks never decide. Anything else — two robots
    /// at one relative position, a NaN, an order not sorted by x — sends the robot to the
    /// general path: every candidate collected, sorted by (key, index)
    /// (`sort_candidates`), the records rewritten. Both paths are tested against `observe`
    /// on ties of every kind and sorted and unsorted orders.
    pub fn observe_scan_fast(
        &self,
        world: &Snapshot<'_>,
        i: usize,
        table: &ScanTable,
        index: &ObstacleIndex,
        cand: &mut Vec<(Vec2, u32)>,
        out: &mut Observation,
    ) {
        self.scan_table(world, i, table, cand, out);
        self.push_obstacles(world, world.positions[i], index, out);
    }

    /// The neighbours of [`SensorModel::observe_scan_fast`] (`out` cleared first); `true`
    /// when the fast path gave them, `false` when the general path did (`cand` then lists
    /// them in the observation's order).
    #[inline(always)]
    fn scan_table(
        &self,
        world: &Snapshot<'_>,
        i: usize,
        table: &ScanTable,
        cand: &mut Vec<(Vec2, u32)>,
        out: &mut Observation,
    ) -> bool {
        let order = &table.order[..];
        out.clear();
        let xi = world.positions[i];
        let vi = world.velocities[i];
        let words = table.row(i);
        if self.scan_in_order(world, xi, vi, order, words, out) {
            return true;
        }
        self.scan_sorting(world, i, order, words, cand, out);
        false
    }

    /// The general path of [`SensorModel::observe_scan_fast`] (rare in a run: robots at one
    /// position, NaN) and the path of [`SensorModel::observe_scan`]: the robots marked in
    /// `words` listed in `cand`, sorted, and written to `out` (whose obstacles are kept).
    #[cold]
    #[inline(never)]
    fn scan_sorting(
        &self,
        world: &Snapshot<'_>,
        i: usize,
        order: &[u32],
        words: &[u64],
        cand: &mut Vec<(Vec2, u32)>,
        out: &mut Observation,
    ) {
        let vi = world.velocities[i];
        out.neighbors.clear();
        out.leader_heading = None;
        list_candidates(world, i, order, words, cand);
        for &(rel, j) in cand.iter() {
            self.push_record(world, j as usize, rel, vi, out);
        }
    }

    /// The fast path of [`SensorModel::observe_scan_fast`]: the neighbours marked in `words`,
    /// in scan order, each moved down past the previous ones with the same `x_ij.x` and a
    /// larger `x_ij.y` ([`sink_by_y`]); `false` at the first one that leaves the records not
    /// strictly increasing in (`x_ij.x`, `x_ij.y`) (`out` then holds a part of them).
    #[inline(always)]
    fn scan_in_order(
        &self,
        world: &Snapshot<'_>,
        xi: Vec2,
        vi: Vec2,
        order: &[u32],
        words: &[u64],
        out: &mut Observation,
    ) -> bool {
        let world = &cut_to_one_length(world);
        let mut last_x = f64::NEG_INFINITY;
        for (w, &word) in words.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let j = order[w * 64 + bits.trailing_zeros() as usize] as usize;
                bits &= bits - 1;
                let rel = world.positions[j] - xi;
                if !self.push_in_order(world, j, rel, vi, &mut last_x, out) {
                    return false;
                }
            }
        }
        true
    }

    /// The same observation as [`SensorModel::observe_scan`], with the robots within r_v found
    /// by testing every robot of `order` (any list that holds them all, e.g. a grid's
    /// candidates) instead of a table: for scans whose order has no [`ScanTable`].
    pub fn observe_listed(
        &self,
        world: &Snapshot<'_>,
        i: usize,
        order: &[u32],
        index: &ObstacleIndex,
        cand: &mut Vec<(Vec2, u32)>,
        out: &mut Observation,
    ) {
        out.clear();
        cand.clear();
        let xi = world.positions[i];
        let r2 = self.visible_range * self.visible_range;
        for &j in order {
            let rel = world.positions[j as usize] - xi;
            // The same test as `push_neighbor` (j = i has rel = 0 and is skipped second).
            if rel.norm_sq() > r2 || j as usize == i {
                continue;
            }
            cand.push((rel, j));
        }
        sort_candidates(world, i, cand);
        let vi = world.velocities[i];
        for &(rel, j) in cand.iter() {
            self.push_record(world, j as usize, rel, vi, out);
        }
        self.push_obstacles(world, xi, index, out);
    }

    /// The obstacles of `index` near `xi` that are within r_v, in obstacle order.
    #[inline(always)]
    fn push_obstacles(
        &self,
        world: &Snapshot<'_>,
        xi: Vec2,
        index: &ObstacleIndex,
        out: &mut Observation,
    ) {
        for &k in index.candidates(xi) {
            self.push_obstacle(&world.obstacles[k as usize], xi, out);
        }
    }

    /// Fill `out` with what robot `i` observes, considering only the candidate robots given
    /// (e.g. from a neighbour grid); candidates outside r_v and `i` itself are skipped.
    pub fn observe_among(
        &self,
        world: &Snapshot<'_>,
        i: usize,
        candidates: impl IntoIterator<Item = usize>,
        out: &mut Observation,
    ) {
        out.clear();
        let xi = world.positions[i];
        for j in candidates {
            self.push_neighbor(world, i, j, out);
        }
        out.canonicalize();
        for o in world.obstacles {
            self.push_obstacle(o, xi, out);
        }
    }

    /// Add robot `j` to `i`'s observation if it is another robot within r_v.
    #[inline(always)]
    fn push_neighbor(&self, world: &Snapshot<'_>, i: usize, j: usize, out: &mut Observation) {
        if j == i {
            return;
        }
        let rel = world.positions[j] - world.positions[i];
        if rel.norm_sq() > self.visible_range * self.visible_range {
            return;
        }
        self.push_record(world, j, rel, world.velocities[i], out);
    }

    /// Append robot `j`, seen at relative position `rel` by a robot moving at `vi`, to `out`:
    /// its relative velocity, its observed phase (Eq. 16 for the leader under a phase shift)
    /// and role; the leader also gives its heading.
    #[inline(always)]
    fn push_record(
        &self,
        world: &Snapshot<'_>,
        j: usize,
        rel: Vec2,
        vi: Vec2,
        out: &mut Observation,
    ) {
        let is_leader = j == world.leader;
        if is_leader {
            out.leader_heading = Some(world.leader_heading);
        }
        let phase = match self.phase_shift {
            Some(c) if is_leader => oscillator::observed_leader_phase_with(
                world.phases[j],
                c,
                world.leader_heading,
                -rel,
                self.numerics,
            ),
            _ => world.phases[j],
        };
        out.neighbors.push(NeighborObs {
            rel_position: rel,
            rel_velocity: world.velocities[j] - vi,
            phase,
            role: if is_leader {
                Role::Leader
            } else {
                Role::Follower
            },
        });
    }

    /// Add obstacle `o` to the observation of a robot at `xi` if its surface is within r_v.
    #[inline(always)]
    fn push_obstacle(&self, o: &Obstacle, xi: Vec2, out: &mut Observation) {
        if o.distance_lower_bound(xi) > self.visible_range {
            return;
        }
        let s = o.nearest(xi);
        if s.distance <= self.visible_range {
            out.obstacles.push(ObstacleObs::from_surface(s, xi));
        }
    }
}

/// The ranks `b > a` (bits of the result) within r_v of rank `a` among the positions `xs`
/// (at most 64): the test of `push_neighbor` (not `‖x_b − x_a‖² > r_v²`; a NaN distance is
/// "visible" there too). `SORTED` (`xs` sorted by x): the scan stops at the first `b` beyond
/// r_v along x — every later one is beyond it too, since `dx = x_b − x_a` rounds monotonically
/// in `x_b`, and the rounded `‖x_b − x_a‖²` is at least the rounded `dx² > r_v²`.
#[inline(always)]
fn later_within<const SORTED: bool>(xs: &[Vec2], a: usize, r2: f64) -> u64 {
    let xa = xs[a];
    let mut later = 0u64;
    for (b, &xb) in xs.iter().enumerate().skip(a + 1) {
        let rel = xb - xa;
        if SORTED && rel.x * rel.x > r2 {
            break;
        }
        let far = rel.norm_sq() > r2;
        later |= u64::from(!far) << (b & 63);
    }
    later
}

/// Keep records strictly increasing in (`x_ij.x`, `x_ij.y`) after a record at `x_ij.x = x` was
/// appended to `v` (and, with `TERMS`, its terms to `t`), as [`SensorModel::push_in_order`]
/// keeps them: the last `x_ij.x` is `last_x`; a tie is sunk by `x_ij.y` (its terms with it);
/// `false` when that order cannot hold.
#[inline(always)]
fn place_last<const TERMS: bool>(
    x: f64,
    last_x: &mut f64,
    v: &mut [NeighborObs],
    t: &mut [PairTerms],
) -> bool {
    if x > *last_x {
        *last_x = x;
        true
    } else if x == *last_x {
        sink_by_y_with(v, if TERMS { t } else { &mut [] })
    } else {
        false
    }
}

/// [`sink_by_y`] moving `t`'s elements (parallel to `v`, or empty) with `v`'s.
#[inline]
fn sink_by_y_with(v: &mut [NeighborObs], t: &mut [PairTerms]) -> bool {
    let mut k = v.len() - 1;
    let p = v[k].rel_position;
    while k > 0 && v[k - 1].rel_position.x == p.x {
        match v[k - 1].rel_position.y.partial_cmp(&p.y) {
            Some(std::cmp::Ordering::Less) => break,
            Some(std::cmp::Ordering::Greater) => {
                v.swap(k - 1, k);
                if !t.is_empty() {
                    t.swap(k - 1, k);
                }
                k -= 1;
            }
            // Equal, or a NaN.
            _ => return false,
        }
    }
    true
}

/// The same snapshot with its robot slices cut to one length, so that one bounds check per
/// neighbour covers position, velocity and phase.
#[inline(always)]
fn cut_to_one_length<'w>(world: &Snapshot<'w>) -> Snapshot<'w> {
    let n = world.positions.len();
    Snapshot {
        positions: &world.positions[..n],
        velocities: &world.velocities[..n],
        phases: &world.phases[..n],
        ..*world
    }
}

/// Move the last record of `v` down past the records before it with the same `x_ij.x` and a
/// larger `x_ij.y`, keeping `v` strictly increasing in (`x_ij.x`, `x_ij.y`) (compared as the
/// canonical key compares them: −0 = +0); `false` when it cannot (the same relative position
/// twice, or a NaN `x_ij.y`), which only the general path orders (by velocity, then index).
#[inline]
fn sink_by_y(v: &mut [NeighborObs]) -> bool {
    sink_by_y_with(v, &mut [])
}

/// The ranks marked in a row of a [`ScanTable`], in increasing order.
struct Ranks<'a> {
    words: &'a [u64],
    /// Index of the word `bits` came from.
    w: usize,
    /// The bits of word `w` not yet given.
    bits: u64,
}

impl<'a> Ranks<'a> {
    fn new(words: &'a [u64]) -> Self {
        Ranks {
            words,
            w: 0,
            bits: words.first().copied().unwrap_or(0),
        }
    }
}

impl Iterator for Ranks<'_> {
    type Item = usize;

    #[inline]
    fn next(&mut self) -> Option<usize> {
        while self.bits == 0 {
            self.w += 1;
            self.bits = *self.words.get(self.w)?;
        }
        let r = self.w * 64 + self.bits.trailing_zeros() as usize;
        self.bits &= self.bits - 1;
        Some(r)
    }
}

/// `cand` := (relative position, robot) of the robots marked in `words` (a row of a
/// [`ScanTable`] for `order`) as robot `i` sees them, sorted by [`sort_candidates`].
fn list_candidates(
    world: &Snapshot<'_>,
    i: usize,
    order: &[u32],
    words: &[u64],
    cand: &mut Vec<(Vec2, u32)>,
) {
    let xi = world.positions[i];
    cand.clear();
    for r in Ranks::new(words) {
        let j = order[r];
        cand.push((world.positions[j as usize] - xi, j));
    }
    sort_candidates(world, i, cand);
}

/// Sort `cand` (relative position, robot) of robot `i` by the canonical key of
/// [`Observation::canonicalize`] (relative position x, y, then relative velocity x, y), then by
/// robot index: the order `observe`'s stable sort of robots pushed in index order gives. An
/// insertion sort that costs one comparison per element when `cand` is nearly sorted.
fn sort_candidates(world: &Snapshot<'_>, i: usize, cand: &mut [(Vec2, u32)]) {
    let vi = world.velocities[i];
    let less = |a: &(Vec2, u32), b: &(Vec2, u32)| -> bool {
        if a.0.x != b.0.x {
            return a.0.x < b.0.x;
        }
        if a.0.y != b.0.y {
            return a.0.y < b.0.y;
        }
        // Same relative position (never in a valid run): the velocity, then the index.
        let (va, vb) = (
            world.velocities[a.1 as usize] - vi,
            world.velocities[b.1 as usize] - vi,
        );
        if va.x != vb.x {
            return va.x < vb.x;
        }
        if va.y != vb.y {
            return va.y < vb.y;
        }
        a.1 < b.1
    };
    insertion_sort_by(cand, less);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The table marks robot `order[r]` visible from `i` exactly when `push_neighbor` would
    /// take it (`j ≠ i`, not `‖x_j − x_i‖² > r_v²`), for one word and several, sorted and
    /// unsorted scan orders, robots exactly r_v apart and a NaN position.
    #[test]
    fn scan_table_is_the_pairwise_test() {
        let mut st = 3u64;
        for (n, sorted, nan) in [
            (40, true, false),
            (40, false, false),
            (64, true, true),
            (65, true, false),
            (150, false, true),
        ] {
            let mut pos: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(lcg(&mut st) * 5.0, lcg(&mut st) * 3.0))
                .collect();
            pos[1] = pos[0] + Vec2::new(1.5, 0.0);
            pos[2] = pos[0] + Vec2::new(0.0, -1.5);
            if nan {
                pos[3].x = f64::NAN;
            }
            let mut order: Vec<u32> = (0..n as u32).collect();
            if sorted {
                order.sort_by(|&a, &b| pos[a as usize].x.total_cmp(&pos[b as usize].x));
            } else {
                order.reverse();
            }
            let mut table = ScanTable::default();
            table.rebuild(&pos, &order, 1.5);
            for i in 0..n {
                for (r, &j) in order.iter().enumerate() {
                    let j = j as usize;
                    let far = (pos[j] - pos[i]).norm_sq() > 2.25;
                    let expect = j != i && !far;
                    let bit = table.visible[i * table.words + r / 64] >> (r % 64) & 1 == 1;
                    assert_eq!(bit, expect, "n {n}, sorted {sorted}: {i} sees {j}?");
                }
            }
        }
    }

    /// A snapshot of these robots with the leader heading (0.6, 0.8).
    fn test_world<'a>(
        pos: &'a [Vec2],
        vel: &'a [Vec2],
        phases: &'a [f64],
        leader: usize,
        obstacles: &'a [Obstacle],
    ) -> Snapshot<'a> {
        Snapshot {
            positions: pos,
            velocities: vel,
            phases,
            leader,
            leader_heading: Vec2::new(0.6, 0.8),
            obstacles,
        }
    }

    /// `a` and `b` bit for bit (`==` would take −0 for +0 and never a NaN for itself); `Debug`
    /// prints every float exactly (shortest round trip, the sign of zero).
    fn assert_same(a: &Observation, b: &Observation, what: &str) {
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "{what}");
    }

    /// Every robot of `world` sensed by `observe_scan_fast`, `observe_scan` and the general
    /// path alone (`scan_sorting`) from a table for `order`, and read from a table built by
    /// `rebuild_observing` when it has the robot's observation, each compared with the
    /// brute-force `observe` bit for bit; `observe_scan`'s list must name each neighbour with
    /// its robot; the observing table must mark the same pairs and report the smallest
    /// `‖x_ij‖²` and obstacle distance of all observations. Returns how many robots the fast
    /// path served; asserts that the observing table built exactly those.
    fn check_scans(world: &Snapshot<'_>, order: &[u32], sensor: &SensorModel, what: &str) -> usize {
        let index = ObstacleIndex::new(world.obstacles, sensor.visible_range);
        let mut table = ScanTable::default();
        table.rebuild(world.positions, order, sensor.visible_range);
        assert_eq!(table.sensed_minima(), None, "{what}");
        let mut observing = ScanTable::default();
        let model = PairModel::new(&crate::params::ModelParams::default());
        // Twice: the second rebuild reuses the buffers of the first; the first without the
        // pairs' terms, the second with them (the observations are the same).
        for pairs in [None, Some((&model, Numerics::Exact))] {
            observing.rebuild_observing(world, order, sensor, &index, pairs);
        }
        assert_eq!(observing.visible, table.visible, "{what}: the pairs marked");
        let (mut want, mut got, mut cand) =
            (Observation::default(), Observation::default(), vec![]);
        let mut fast = 0;
        let (mut built, mut pair_sq, mut clearance) = (0, f64::INFINITY, f64::INFINITY);
        let finite = world.positions.iter().all(|p| p.is_finite());
        for i in 0..world.positions.len() {
            if finite {
                sensor.observe(world, i, &mut want);
            } else {
                // `observe`'s insertion sort and the sort by (key, index) may order NaN apart
                // (a NaN state ends a run before it is sensed): the general path is the
                // reference, as before the fast path.
                want.clear();
                sensor.scan_sorting(world, i, order, table.row(i), &mut cand, &mut want);
                sensor.push_obstacles(world, world.positions[i], &index, &mut want);
            }
            sensor.observe_scan_fast(world, i, &table, &index, &mut cand, &mut got);
            assert_same(
                &want,
                &got,
                &format!("{what}: robot {i}, observe_scan_fast"),
            );
            for nb in &got.neighbors {
                pair_sq = pair_sq.min(nb.rel_position.norm_sq());
            }
            for o in &got.obstacles {
                clearance = clearance.min(o.distance);
            }
            if let Some(o) = observing.observation(i) {
                assert_same(&want, o, &format!("{what}: robot {i}, rebuild_observing"));
                // Each record's terms, computed once per pair, are the record's own (up to
                // the sign of a zero coordinate, which `==` ignores; NaN for robots at one
                // point).
                let terms = observing.pair_terms(i).expect("terms with the observation");
                assert_eq!(terms.len(), o.neighbors.len(), "{what}: robot {i}");
                for (t, nb) in terms.iter().zip(&o.neighbors) {
                    let own = PairTerms::of(nb, &model, f64::exp);
                    let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
                    let ok = same(t.r, own.r)
                        && same(t.inv_r, own.inv_r)
                        && same(t.n.x, own.n.x)
                        && same(t.n.y, own.n.y)
                        && same(t.spacing.x, own.spacing.x)
                        && same(t.spacing.y, own.spacing.y)
                        && same(t.budget, own.budget);
                    assert!(ok, "{what}: robot {i}: {t:?} vs {own:?}");
                }
                built += 1;
            }
            sensor.observe_scan(world, i, order, &table, &index, &mut cand, &mut got);
            assert_same(&want, &got, &format!("{what}: robot {i}, observe_scan"));
            assert_eq!(cand.len(), got.neighbors.len(), "{what}: robot {i}");
            let (xi, vi) = (world.positions[i], world.velocities[i]);
            let same =
                |a: Vec2, b: Vec2| (a.x.to_bits(), a.y.to_bits()) == (b.x.to_bits(), b.y.to_bits());
            for (&(rel, j), nb) in cand.iter().zip(&got.neighbors) {
                let j = j as usize;
                assert!(j != i && same(rel, nb.rel_position), "{what}: robot {i}");
                assert!(same(world.positions[j] - xi, rel), "{what}: {i} lists {j}");
                assert!(
                    same(world.velocities[j] - vi, nb.rel_velocity),
                    "{what}: {i}, {j}"
                );
            }
            let mut listed: Vec<u32> = cand.iter().map(|c| c.1).collect();
            listed.sort_unstable();
            listed.dedup();
            assert_eq!(
                listed.len(),
                cand.len(),
                "{what}: robot {i} lists a robot twice"
            );
            got.clear();
            sensor.scan_sorting(world, i, order, table.row(i), &mut cand, &mut got);
            sensor.push_obstacles(world, world.positions[i], &index, &mut got);
            assert_same(&want, &got, &format!("{what}: robot {i}, general path"));
            got.clear();
            fast += usize::from(sensor.scan_table(world, i, &table, &mut cand, &mut got));
        }
        assert_eq!(built, fast, "{what}: observations built");
        let (p, c) = observing.sensed_minima().expect("an observing table");
        assert_eq!(
            (p.to_bits(), c.to_bits()),
            (pair_sq.to_bits(), clearance.to_bits()),
            "{what}: minima"
        );
        fast
    }

    /// A scan order sorted by x as the simulation keeps it (`<`: ties, −0 and +0, and NaN
    /// in any order): here ties keep the robot order, or the reverse one.
    fn by_x(pos: &[Vec2], reverse_ties: bool) -> Vec<u32> {
        let mut order: Vec<u32> = (0..pos.len() as u32).collect();
        if reverse_ties {
            order.reverse();
        }
        // The simulation's insertion sort (`sim::stages::sort_by_x`, tested against this one).
        insertion_sort_by(&mut order, |a, b| pos[*a as usize].x < pos[*b as usize].x);
        order
    }

    /// The scans give exactly what the brute-force `observe` gives, for sorted and unsorted
    /// scan orders, including robots that share an x coordinate, a relative position, or
    /// everything but the phase (ordered by index, as the stable sort of `observe` orders
    /// them), a NaN position, and obstacles.
    #[test]
    fn scans_match_brute_force_for_any_order() {
        let obstacles = [Obstacle::Rect {
            min: Vec2::new(2.0, 0.0),
            max: Vec2::new(2.5, 1.0),
        }];
        let sensor = SensorModel {
            visible_range: 1.5,
            phase_shift: Some(0.3),
            numerics: Numerics::Exact,
        };
        let mut st = 9u64;
        for trial in 0..300 {
            let n = 2 + trial % 47;
            let mut pos: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(lcg(&mut st) * 4.0, lcg(&mut st) * 3.0))
                .collect();
            let mut vel: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(lcg(&mut st) - 0.5, lcg(&mut st) - 0.5))
                .collect();
            let phases: Vec<f64> = (0..n).map(|_| lcg(&mut st) * 6.0).collect();
            if n > 4 && trial % 3 != 0 {
                pos[1].x = pos[0].x; // shared x
                pos[3] = pos[2]; // shared relative position, different velocity
                pos[4] = pos[2];
                vel[4] = vel[2]; // 2 and 4: identical but for the phase
            }
            if n > 6 && trial % 5 == 0 {
                pos[5].y = f64::NAN;
                pos[6].x = f64::NAN;
            }
            let world = test_world(&pos, &vel, &phases, trial % n, &obstacles);
            let order = match trial % 3 {
                0 => by_x(&pos, false),
                1 => by_x(&pos, true),
                _ => (0..n as u32).rev().collect(),
            };
            let fast = check_scans(&world, &order, &sensor, &format!("trial {trial}"));
            if trial % 3 == 0 && trial % 5 != 0 {
                // Distinct random positions sorted by x: every robot takes the fast path.
                assert_eq!(fast, n, "trial {trial}");
            }
        }
    }

    /// Ties in `x_ij.x` the fast path orders itself (by `x_ij.y`): robots mirrored about a
    /// horizontal line (shared x, the lattice of the narrow passage), distinct x that round
    /// to the same difference, and −0 against +0. Robots at one position go to the general
    /// path.
    #[test]
    fn fast_path_orders_ties_in_x_by_y() {
        let sensor = SensorModel {
            visible_range: 1.5,
            phase_shift: Some(0.3),
            numerics: Numerics::default(),
        };
        let mut st = 11u64;
        // The narrow passage's hexagonal block, mirrored about y = 8: pairs share x.
        let mut lattice = Vec::new();
        for c in 0..4 {
            for r in 0..5 {
                let x = 1.4 + c as f64 * 0.866_025;
                let y = 6.0 + r as f64 + if c % 2 == 1 { 0.5 } else { 0.0 };
                lattice.push(Vec2::new(x, y));
            }
        }
        // x_i negative, x_j ≥ 0.5 and its successor: x_j − x_i ≥ 1 rounds them together
        // about half the time.
        let mut rounding = Vec::new();
        let mut ties = 0;
        while ties < 6 {
            let xi = -0.3 - lcg(&mut st) * 0.5;
            let xj = 0.5 + lcg(&mut st) * 0.4;
            let xk = xj.next_up();
            if xk - xi == xj - xi {
                ties += 1;
                let y = lcg(&mut st) * 4.0;
                rounding.push(Vec2::new(xi, y));
                // The successor lower in y: a tie the fast path must reorder.
                rounding.push(Vec2::new(xj, y + 0.3));
                rounding.push(Vec2::new(xk, y - 0.2));
            }
        }
        let zeros = vec![
            Vec2::new(0.0, 1.0),
            Vec2::new(-0.0, 0.5),
            Vec2::new(0.0, 0.0),
            Vec2::new(-0.0, 1.5),
            Vec2::new(0.7, 0.2),
        ];
        for (name, pos, all_fast) in [
            ("lattice", lattice.clone(), true),
            ("rounding", rounding, true),
            ("zeros", zeros, true),
            (
                "duplicate",
                {
                    let mut p = lattice;
                    p[7] = p[3];
                    p
                },
                false,
            ),
        ] {
            let n = pos.len();
            let vel: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(lcg(&mut st) - 0.5, lcg(&mut st) - 0.5))
                .collect();
            let phases: Vec<f64> = (0..n).map(|_| lcg(&mut st) * 6.0).collect();
            for leader in [0, n / 2] {
                let w = Snapshot {
                    positions: &pos,
                    velocities: &vel,
                    phases: &phases,
                    leader,
                    leader_heading: Vec2::new(0.6, 0.8),
                    obstacles: &[],
                };
                for reverse in [false, true] {
                    let order = by_x(&pos, reverse);
                    let what = format!("{name}, leader {leader}, reverse {reverse}");
                    let fast = check_scans(&w, &order, &sensor, &what);
                    if all_fast {
                        assert_eq!(fast, n, "{what}");
                    } else {
                        assert!(fast < n, "{what}: the duplicate went the fast way");
                    }
                }
            }
        }
    }

    /// `observe_indexed` on large swarms (the merged grid runs) gives exactly what the general
    /// grid path (`grid_sorting`, the sorting path it replaced) gives, and what `observe`
    /// gives when every position is finite: random swarms, lattices whose rows and columns
    /// share x, coincident robots (also identical but for the phase), −0 and +0, robots
    /// exactly r_v apart, a NaN position, and a far outlier (the hashed layout). Both
    /// paths must be taken.
    #[test]
    fn indexed_merge_is_the_sorting_path() {
        let obstacles = [Obstacle::Rect {
            min: Vec2::new(2.0, 0.0),
            max: Vec2::new(2.5, 1.0),
        }];
        let mut st = 17u64;
        let (mut fast, mut general) = (0usize, 0usize);
        for trial in 0..120 {
            let n = BRUTE_FORCE_BELOW + 1 + (trial * 7) % 150;
            let sensor = SensorModel {
                visible_range: [1.5, 0.5, 1.0][trial % 3],
                phase_shift: if trial % 2 == 0 { Some(0.3) } else { None },
                numerics: Numerics::Exact,
            };
            let lattice = trial % 4 == 1;
            let mut pos: Vec<Vec2> = (0..n)
                .map(|k| {
                    if lattice {
                        // Spacing 0.5 (exactly r_v apart at r_v = 0.5), mirrored about 0.
                        let (c, r) = ((k % 12) as f64 - 6.0, (k / 12) as f64 - 3.0);
                        Vec2::new(0.5 * c, 0.5 * r)
                    } else {
                        Vec2::new(lcg(&mut st) * 6.0 - 1.0, lcg(&mut st) * 4.0 - 1.0)
                    }
                })
                .collect();
            let mut vel: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(lcg(&mut st) - 0.5, lcg(&mut st) - 0.5))
                .collect();
            let phases: Vec<f64> = (0..n).map(|_| lcg(&mut st) * 6.0).collect();
            if trial % 3 != 0 {
                pos[1].x = pos[0].x; // shared x
                pos[7].y = pos[8].y; // shared y
            }
            if trial % 5 == 2 {
                pos[3] = pos[2]; // one relative position, different velocity
                pos[4] = pos[2];
                vel[4] = vel[2]; // 2 and 4: identical but for the phase
                pos[10] = Vec2::new(0.0, 0.0);
                pos[11] = Vec2::new(-0.0, 0.25);
                pos[12] = Vec2::new(0.0, -0.25);
            }
            if trial % 7 == 3 {
                pos[5].y = f64::NAN;
                pos[6].x = f64::NAN;
            }
            if trial % 11 == 4 {
                pos[9] = Vec2::new(1e6, -1e6); // the hashed layout
            }
            let world = test_world(&pos, &vel, &phases, trial % n, &obstacles);
            let index = ObstacleIndex::new(world.obstacles, sensor.visible_range);
            let mut grid = NeighborGrid::new();
            grid.rebuild(&pos, sensor.visible_range);
            let finite = pos.iter().all(|p| p.is_finite());
            let (mut want, mut got, mut brute) = (
                Observation::default(),
                Observation::default(),
                Observation::default(),
            );
            for (i, &xi) in pos.iter().enumerate() {
                let what = format!("trial {trial}, robot {i}");
                want.clear();
                sensor.grid_sorting(&world, i, &grid, &mut want);
                sensor.push_obstacles(&world, xi, &index, &mut want);
                sensor.observe_indexed(&world, i, &grid, &index, &mut got);
                assert_same(&want, &got, &what);
                if finite {
                    sensor.observe(&world, i, &mut brute);
                    assert_same(&brute, &got, &format!("{what}, observe"));
                }
                got.clear();
                if sensor.grid_in_order(&world, i, &grid, &mut got) {
                    fast += 1;
                } else {
                    general += 1;
                }
            }
        }
        assert!(
            fast > 1000 && general > 20,
            "fast {fast}, general {general}"
        );
    }
}
