//! Sensing in a large swarm: the neighbour grid's cells around a robot, merged in canonical order.

use super::{Observation, SensorModel, Snapshot, cut_to_one_length};
use crate::geometry::Vec2;
use crate::neighbors::{NeighborGrid, ObstacleIndex};

/// Swarms this small are scanned robot by robot instead of through the grid.
pub const BRUTE_FORCE_BELOW: usize = 48;

impl SensorModel {
    /// Fill `out` with what robot `i` observes, using a neighbour grid (cell ≥ r_v) and an
    /// obstacle index built for radius r_v. Gives exactly what [`SensorModel::observe`] gives.
    pub(crate) fn observe_indexed(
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
    pub(super) fn grid_sorting(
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
    /// within r_v written as they come, ties in `x_ij.x` sunk by `x_ij.y`
    /// ([`sink_by_y`](super::sink_by_y)) — the reasoning of
    /// [`SensorModel::observe_scan_fast`]: while the records are strictly
    /// increasing in (`x_ij.x`, `x_ij.y`) they are in the only order the canonical sort can
    /// give them, and they are the robots the general path keeps. `false` (`out` then holds a
    /// part of them) for the hashed layout, two robots at one relative position, a NaN, or
    /// runs out of order; the general path ([`SensorModel::grid_sorting`]) then decides.
    #[inline(always)]
    pub(super) fn grid_in_order(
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
}
