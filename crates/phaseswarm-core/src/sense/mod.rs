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

mod grid;
mod scan;
#[cfg(test)]
mod tests;

use crate::config::{Numerics, Role};
use crate::geometry::Vec2;
use crate::neighbors::ObstacleIndex;
use crate::observation::insertion_sort_by;
pub use crate::observation::{NeighborObs, Observation, ObstacleObs};
use crate::obstacles::Obstacle;
use crate::oscillator;
use crate::pair::PairTerms;
pub use grid::BRUTE_FORCE_BELOW;
pub(crate) use scan::ScanTable;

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

    /// The same observation as [`SensorModel::observe_scan`], with the robots within r_v found
    /// by testing every robot of `order` (any list that holds them all, e.g. a grid's
    /// candidates) instead of a table: for scans whose order has no [`ScanTable`].
    pub(crate) fn observe_listed(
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
    pub(crate) fn observe_among(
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
