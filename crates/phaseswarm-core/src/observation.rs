//! What one robot perceives at one step, as plain data: its neighbours ([`NeighborObs`]) and
//! the obstacles within r_v ([`ObstacleObs`]), in a canonical order. Produced by
//! [`crate::sense`], read by [`crate::oscillator`], [`crate::forces`], [`crate::cbf`] and
//! [`crate::controller`] (kept apart from `sense` so those modules do not depend on sensing).

use crate::config::Role;
use crate::geometry::Vec2;
use crate::obstacles::SurfacePoint;

/// The phase of a neighbour whose phase is unknown (`faults.messages`: no message within the
/// timeout, or a failed robot): NaN, left out of Eq. (8) and (9) (see
/// [`crate::faults::messages`]). Never produced without a fault model.
pub const PHASE_UNKNOWN: f64 = f64::NAN;

/// One neighbour as robot `i` sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeighborObs {
    /// `x_ij = x_j − x_i` (m).
    pub rel_position: Vec2,
    /// `ẋ_ij = ẋ_j − ẋ_i` (m/s).
    pub rel_velocity: Vec2,
    /// `ⁱφ_j`: the phase `i` observes for `j` (Eq. 16 shift included when it applies);
    /// [`PHASE_UNKNOWN`] when `i` does not know it.
    pub phase: f64,
    /// `j`'s role.
    pub role: Role,
}

impl NeighborObs {
    /// Whether `i` knows `j`'s phase (always, without `faults.messages` or failures).
    #[inline]
    pub fn phase_known(&self) -> bool {
        !self.phase.is_nan()
    }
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
    /// Which neighbours have failed and stopped (`faults.failures`, flagged by their beacon),
    /// by position in `neighbors`; empty when no robot can fail. A failed neighbour takes no
    /// share of the pair constraint: the observer takes all of it.
    pub failed: Vec<bool>,
}

impl Observation {
    /// Remove everything, keeping the buffers.
    pub fn clear(&mut self) {
        self.neighbors.clear();
        self.obstacles.clear();
        self.leader_heading = None;
        self.failed.clear();
    }

    /// Make `self` a copy of `other`, keeping `self`'s buffers (no allocation once they have
    /// grown; `clone_from` of a derived `Clone` allocates anew).
    pub(crate) fn copy_from(&mut self, other: &Observation) {
        self.neighbors.clear();
        self.neighbors.extend_from_slice(&other.neighbors);
        self.obstacles.clear();
        self.obstacles.extend_from_slice(&other.obstacles);
        self.leader_heading = other.leader_heading;
        self.failed.clear();
        self.failed.extend_from_slice(&other.failed);
    }

    /// Whether neighbour `k` (an index into `neighbors`) has failed.
    #[inline]
    pub fn neighbor_failed(&self, k: usize) -> bool {
        self.failed.get(k).copied().unwrap_or(false)
    }

    /// Put the neighbours in the canonical order: by relative position (x, then y), then by
    /// relative velocity. An insertion sort: the lists are short (≲ 20).
    pub fn canonicalize(&mut self) {
        insertion_sort_by(&mut self.neighbors, canonical_less);
    }
}

/// Sort `v` by `less`, stably: an insertion sort, which costs one comparison per element when
/// `v` is sorted already (the lists sensing sorts are short and nearly sorted).
#[inline]
pub(crate) fn insertion_sort_by<T: Copy>(v: &mut [T], less: impl Fn(&T, &T) -> bool) {
    for k in 1..v.len() {
        if !less(&v[k], &v[k - 1]) {
            continue;
        }
        let item = v[k];
        let mut j = k;
        while j > 0 && less(&item, &v[j - 1]) {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = item;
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
