//! The scan of a small swarm: a table of the pairs within r_v, built once per step (with every
//! robot's observation when no fault model intervenes), and the sensing that reads it.

use super::{
    NeighborObs, Observation, ObstacleObs, SensorModel, Snapshot, cut_to_one_length,
    sink_by_y_with, sort_candidates,
};
use crate::config::{Numerics, Role};
use crate::geometry::Vec2;
use crate::neighbors::ObstacleIndex;
use crate::pair::{PairModel, PairTerms};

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
pub(crate) struct ScanTable {
    /// 64-bit words per robot.
    pub(super) words: usize,
    /// `visible[i * words + r / 64]` bit `r % 64`: robot `order[r]` is visible from robot `i`.
    pub(super) visible: Vec<u64>,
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
    pub(crate) fn rebuild_observing(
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
    pub(crate) fn pair_terms(&self, i: usize) -> Option<&[PairTerms]> {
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
    pub(crate) fn sensed_minima(&self) -> Option<(f64, f64)> {
        self.observing
            .then_some((self.min_pair_sq, self.min_clearance))
    }

    /// Robot `i`'s bits: bit `r % 64` of word `r / 64` is set when robot `order[r]` is
    /// visible from `i`.
    #[inline]
    pub(super) fn row(&self, i: usize) -> &[u64] {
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

impl SensorModel {
    /// What [`SensorModel::observe`] gives (bit for bit), for a small swarm scanned robot by
    /// robot in the order `order` (a permutation of all robots; the result does not depend on
    /// it), with the obstacles from `index` as in [`SensorModel::observe_indexed`]. `cand` is
    /// left holding (relative position, robot) of every neighbour in the observation's order
    /// (what the fault models read); [`SensorModel::observe_scan_fast`] gives the same
    /// observation without that list. `order` is the one `table` was built for (the table
    /// keeps a copy, which is what is read).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn observe_scan(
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
    pub(crate) fn observe_scan_fast(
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
    pub(super) fn scan_table(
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
    pub(super) fn scan_sorting(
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
    /// larger `x_ij.y` ([`sink_by_y`](super::sink_by_y)); `false` at the first one that leaves
    /// the records not strictly increasing in (`x_ij.x`, `x_ij.y`) (`out` then holds a part of
    /// them).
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
