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
pub use crate::observation::{NeighborObs, Observation, ObstacleObs};
use crate::obstacles::Obstacle;
use crate::oscillator;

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
}

impl ScanTable {
    /// Rebuild for `positions` scanned in `order` (a permutation of the robots) with range
    /// `visible_range`. Allocates only when the swarm grows.
    pub fn rebuild(&mut self, positions: &[Vec2], order: &[u32], visible_range: f64) {
        let n = order.len();
        let words = n.div_ceil(64);
        self.words = words;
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

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.visible.capacity() * std::mem::size_of::<u64>()
            + self.in_order.capacity() * std::mem::size_of::<Vec2>()
    }
}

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
        } else {
            grid.for_each_candidate(xi, |j| self.push_neighbor(world, i, j, out));
        }
        out.canonicalize();
        for &k in index.candidates(xi) {
            self.push_obstacle(&world.obstacles[k as usize], xi, out);
        }
    }

    /// What [`SensorModel::observe`] gives (bit for bit), for a small swarm scanned robot by
    /// robot in the order `order` (a permutation of all robots; the result does not depend on
    /// it), with the obstacles from `index` as in [`SensorModel::observe_indexed`].
    ///
    /// Why it is the same: `observe` pushes the robots within r_v in index order and sorts them
    /// with a stable insertion sort on the canonical key, i.e. the result is ordered by
    /// (key, robot index). Here the candidates are sorted by exactly that pair, which is a total
    /// order on finite values, so the input order does not matter. With `order` sorted by
    /// position x, the candidates arrive sorted by `x_ij.x` already (`x_j.x − x_i.x` rounds
    /// monotonically in `x_j.x`), and the sort only compares neighbours once each, instead of
    /// moving whole observations around. `cand` is scratch space.
    ///
    /// The robots within r_v are read from `table`, built for these positions, this `order`
    /// and this sensor's r_v ([`ScanTable::rebuild`]): they are the robots the scan of `order`
    /// would keep, in the same order, so only they are visited.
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
        out.clear();
        cand.clear();
        let xi = world.positions[i];
        let words = &table.visible[i * table.words..(i + 1) * table.words];
        for (w, &word) in words.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let j = order[w * 64 + bits.trailing_zeros() as usize];
                bits &= bits - 1;
                cand.push((world.positions[j as usize] - xi, j));
            }
        }
        self.finish_scan(world, i, index, cand, out);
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
        self.finish_scan(world, i, index, cand, out);
    }

    /// The common end of the scans: `cand` (relative position, robot) sorted by the canonical
    /// key and the robot index, then the neighbours and the obstacles written to `out`.
    fn finish_scan(
        &self,
        world: &Snapshot<'_>,
        i: usize,
        index: &ObstacleIndex,
        cand: &mut [(Vec2, u32)],
        out: &mut Observation,
    ) {
        let xi = world.positions[i];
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
        for k in 1..cand.len() {
            if !less(&cand[k], &cand[k - 1]) {
                continue;
            }
            let item = cand[k];
            let mut j = k;
            while j > 0 && less(&item, &cand[j - 1]) {
                cand[j] = cand[j - 1];
                j -= 1;
            }
            cand[j] = item;
        }
        for &(rel, j) in cand.iter() {
            let j = j as usize;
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
            rel_velocity: world.velocities[j] - world.velocities[i],
            phase,
            role: if is_leader {
                Role::Leader
            } else {
                Role::Follower
            },
        });
    }

    /// Add obstacle `o` to the observation of a robot at `xi` if its surface is within r_v.
    #[inline]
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

    /// `observe_scan` (any scan order) gives exactly what the brute-force `observe` gives,
    /// including robots that share an x coordinate, a relative position, or everything but the
    /// phase (ordered by index, as the stable sort of `observe` orders them).
    #[test]
    fn scan_matches_brute_force_for_any_order() {
        let obstacles = [Obstacle::Rect {
            min: Vec2::new(2.0, 0.0),
            max: Vec2::new(2.5, 1.0),
        }];
        let sensor = SensorModel {
            visible_range: 1.5,
            phase_shift: Some(0.3),
            numerics: Numerics::Exact,
        };
        let index = ObstacleIndex::new(&obstacles, sensor.visible_range);
        let mut st = 9u64;
        for trial in 0..200 {
            let n = 2 + trial % 47;
            let mut pos: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(lcg(&mut st) * 4.0, lcg(&mut st) * 3.0))
                .collect();
            let mut vel: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(lcg(&mut st) - 0.5, lcg(&mut st) - 0.5))
                .collect();
            let phases: Vec<f64> = (0..n).map(|_| lcg(&mut st) * 6.0).collect();
            if n > 4 {
                pos[1].x = pos[0].x; // shared x
                pos[3] = pos[2]; // shared relative position, different velocity
                pos[4] = pos[2];
                vel[4] = vel[2]; // 2 and 4: identical but for the phase
            }
            let world = Snapshot {
                positions: &pos,
                velocities: &vel,
                phases: &phases,
                leader: trial % n,
                leader_heading: Vec2::new(0.6, 0.8),
                obstacles: &obstacles,
            };
            let mut order: Vec<u32> = (0..n as u32).collect();
            if trial % 2 == 0 {
                order.sort_by(|&a, &b| pos[a as usize].x.total_cmp(&pos[b as usize].x));
            } else {
                order.reverse();
            }
            let (mut a, mut b, mut cand) = (Observation::default(), Observation::default(), vec![]);
            let mut table = ScanTable::default();
            table.rebuild(&pos, &order, sensor.visible_range);
            for i in 0..n {
                sensor.observe(&world, i, &mut a);
                sensor.observe_scan(&world, i, &order, &table, &index, &mut cand, &mut b);
                assert_eq!(a, b, "trial {trial}, robot {i}");
            }
        }
    }
}
