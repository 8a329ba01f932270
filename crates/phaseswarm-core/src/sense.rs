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

use crate::geometry::Vec2;
use crate::neighbors::{NeighborGrid, ObstacleIndex};
use crate::obstacles::{Obstacle, SurfacePoint};
use crate::oscillator;
use crate::record::Role;

/// One neighbour as robot `i` sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeighborObs {
    /// `x_ij = x_j − x_i` (m).
    pub rel_position: Vec2,
    /// `ẋ_ij = ẋ_j − ẋ_i` (m/s).
    pub rel_velocity: Vec2,
    /// `ⁱφ_j`: the phase `i` observes for `j` (Eq. 16 shift included when it applies).
    pub phase: f64,
    /// `j`'s role.
    pub role: Role,
}

/// One obstacle as robot `i` sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleObs {
    /// Nearest surface point relative to the robot, `x_io` of Eq. (3) (m).
    pub rel_point: Vec2,
    /// Centre-to-surface distance `d` (m; negative inside a closed shape).
    pub distance: f64,
    /// `∇d`: unit normal from the surface to the robot.
    pub normal: Vec2,
    /// `1/ρ`: curvature of the distance function (0 on a flat face).
    pub inv_rho: f64,
}

impl ObstacleObs {
    /// From a surface query made at robot position `x`.
    pub fn from_surface(s: SurfacePoint, x: Vec2) -> Self {
        ObstacleObs {
            rel_point: s.point - x,
            distance: s.distance,
            normal: s.normal,
            inv_rho: s.inv_rho,
        }
    }
}

/// Everything robot `i` perceives at one step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Observation {
    /// Robots within r_v, in canonical order.
    pub neighbors: Vec<NeighborObs>,
    /// Obstacles within r_v, in the world's obstacle order.
    pub obstacles: Vec<ObstacleObs>,
    /// The leader's direction of movement (unit) when the leader is within r_v — the direction
    /// Eq. (16) already assumes followers perceive; read by the robust methods only
    /// (`crate::robust`), modelled there as one message from the leader to robots within r_v.
    pub leader_heading: Option<Vec2>,
}

impl Observation {
    /// Remove everything, keeping the buffers.
    pub fn clear(&mut self) {
        self.neighbors.clear();
        self.obstacles.clear();
        self.leader_heading = None;
    }

    /// Put the neighbours in the canonical order: by relative position (x, then y), then by
    /// relative velocity. An insertion sort: the lists are short (≲ 20).
    pub fn canonicalize(&mut self) {
        let v = &mut self.neighbors;
        for k in 1..v.len() {
            if !canonical_less(&v[k], &v[k - 1]) {
                continue;
            }
            let item = v[k];
            let mut j = k;
            while j > 0 && canonical_less(&item, &v[j - 1]) {
                v[j] = v[j - 1];
                j -= 1;
            }
            v[j] = item;
        }
    }
}

/// The canonical order of neighbours (see [`Observation::canonicalize`]): lexicographic on
/// (x_ij.x, x_ij.y, ẋ_ij.x, ẋ_ij.y) with plain float comparisons (the values are finite in a
/// valid run; two robots never share a relative position).
#[inline]
fn canonical_less(a: &NeighborObs, b: &NeighborObs) -> bool {
    let (pa, pb) = (a.rel_position, b.rel_position);
    if pa.x != pb.x {
        return pa.x < pb.x;
    }
    if pa.y != pb.y {
        return pa.y < pb.y;
    }
    let (va, vb) = (a.rel_velocity, b.rel_velocity);
    if va.x != vb.x {
        return va.x < vb.x;
    }
    va.y < vb.y
}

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

/// Sensing parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorModel {
    /// Visible range r_v (m).
    pub visible_range: f64,
    /// Phase-shift weight c of Eq. (16), or `None` when followers see true phases.
    pub phase_shift: Option<f64>,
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
            Some(c) if is_leader => {
                oscillator::observed_leader_phase(world.phases[j], c, world.leader_heading, -rel)
            }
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
