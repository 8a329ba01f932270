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
}

impl Observation {
    /// Remove everything, keeping the buffers.
    pub fn clear(&mut self) {
        self.neighbors.clear();
        self.obstacles.clear();
    }

    /// Put the neighbours in the canonical order (by relative position, then velocity).
    pub fn canonicalize(&mut self) {
        self.neighbors.sort_unstable_by(|a, b| {
            a.rel_position
                .x
                .total_cmp(&b.rel_position.x)
                .then_with(|| a.rel_position.y.total_cmp(&b.rel_position.y))
                .then_with(|| a.rel_velocity.x.total_cmp(&b.rel_velocity.x))
                .then_with(|| a.rel_velocity.y.total_cmp(&b.rel_velocity.y))
        });
    }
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
        let vi = world.velocities[i];
        let r2 = self.visible_range * self.visible_range;
        for j in candidates {
            if j == i {
                continue;
            }
            let rel = world.positions[j] - xi;
            if rel.norm_sq() > r2 {
                continue;
            }
            let is_leader = j == world.leader;
            let phase = match self.phase_shift {
                Some(c) if is_leader => oscillator::observed_leader_phase(
                    world.phases[j],
                    c,
                    world.leader_heading,
                    -rel,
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
        out.canonicalize();
        for o in world.obstacles {
            if o.distance_lower_bound(xi) > self.visible_range {
                continue;
            }
            let s = o.nearest(xi);
            if s.distance <= self.visible_range {
                out.obstacles.push(ObstacleObs::from_surface(s, xi));
            }
        }
    }
}
