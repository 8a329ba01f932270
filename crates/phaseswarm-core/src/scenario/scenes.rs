//! The built-in scenes: the one place they are built.
//!
//! * [`narrow_passage`] — the paper's Fig. 5 scene in our reading (20 robots; the shipped
//!   `scenarios/narrow-passage.toml` is checked against it by a test of `phaseswarm-scenario`),
//!   and [`narrow_passage_with_gap`] with another gap width;
//! * [`narrow_passage_robots`] — its start layout grown (or cut) to N robots on the same
//!   hexagonal lattice: what a sweep's `robots` axis builds on the built-in scene;
//! * [`scaled_passage`] — a passage scaled to N robots (field, gap and target grow with √N): what
//!   `phaseswarm run --robots N` and `phaseswarm bench` build, up to millions of robots;
//! * [`lattice`] — square and hexagonal lattices for generated swarms.

use super::Scenario;
use crate::config::{Integrator, Method, Numerics, ObstacleCbf};
use crate::geometry::Vec2;
use crate::obstacles::Obstacle;
use crate::params::ModelParams;
use crate::validation::ValidationError;
use serde::{Deserialize, Serialize};

/// Lattice shapes for generated swarms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LatticeKind {
    /// Square grid.
    Square,
    /// Hexagonal (triangular) packing: rows `spacing·√3/2` apart, every other row shifted by
    /// half a spacing.
    Hexagonal,
}

/// `count` points of a lattice with `columns` points per row, rows stacked in +y, the first
/// point at `origin`.
pub fn lattice(
    kind: LatticeKind,
    origin: Vec2,
    count: usize,
    columns: usize,
    spacing: f64,
) -> Vec<Vec2> {
    let columns = columns.max(1);
    (0..count)
        .map(|k| {
            let (row, col) = (k / columns, k % columns);
            match kind {
                LatticeKind::Square => origin + Vec2::new(col as f64, row as f64) * spacing,
                LatticeKind::Hexagonal => {
                    let shift = if row % 2 == 1 { 0.5 } else { 0.0 };
                    origin
                        + Vec2::new(
                            (col as f64 + shift) * spacing,
                            row as f64 * spacing * 3f64.sqrt() / 2.0,
                        )
                }
            }
        })
        .collect()
}

/// The paper's Fig. 5 scene in our reading (our reading of the paper's Section 4 and Fig. 5; ARCHITECTURE.md): field
/// `[0,16]²` closed by boundary walls (segments), one wall `x ∈ [7.5, 8.5]` with a 2.5 m gap at
/// `y ∈ [6.75, 9.25]`, 20 robots in a hexagonal block with the leader (index 0) at (5, 8), path
/// (5,8) → (6.5,8) → (9.5,8) → (12,8) at 0.10 m/s, target (12, 8) with radius 2 m, 200 s,
/// method `cbf-cos`. The shipped `scenarios/narrow-passage.toml` describes the same scene.
pub fn narrow_passage() -> Scenario {
    narrow_passage_with_gap(2.5)
}

/// [`narrow_passage`] with another gap width (m), centred on y = 8.
pub fn narrow_passage_with_gap(gap: f64) -> Scenario {
    let v = Vec2::new;
    let (lo, hi) = (v(0.0, 0.0), v(16.0, 16.0));
    let (g0, g1) = (8.0 - gap / 2.0, 8.0 + gap / 2.0);
    let obstacles = vec![
        Obstacle::Segment {
            a: v(0.0, 0.0),
            b: v(16.0, 0.0),
        },
        Obstacle::Segment {
            a: v(16.0, 0.0),
            b: v(16.0, 16.0),
        },
        Obstacle::Segment {
            a: v(16.0, 16.0),
            b: v(0.0, 16.0),
        },
        Obstacle::Segment {
            a: v(0.0, 16.0),
            b: v(0.0, 0.0),
        },
        Obstacle::Rect {
            min: v(7.5, 0.0),
            max: v(8.5, g0),
        },
        Obstacle::Rect {
            min: v(7.5, g1),
            max: v(8.5, 16.0),
        },
    ];
    let robots = NARROW_PASSAGE_ROBOTS
        .iter()
        .map(|&[x, y]| v(x, y))
        .collect();
    Scenario {
        name: "narrow-passage".into(),
        params: ModelParams::default(),
        method: Method::CbfCos,
        integrator: Integrator::Zoh,
        obstacle_cbf: ObstacleCbf::Surface,
        numerics: Numerics::Exact,
        field: (lo, hi),
        obstacles,
        robots,
        leader: 0,
        waypoints: vec![v(5.0, 8.0), v(6.5, 8.0), v(9.5, 8.0), v(12.0, 8.0)],
        cruise_speed: 0.10,
        target: v(12.0, 8.0),
        target_radius: 2.0,
        duration: 200.0,
        seed: 0,
        output_every: 10,
        faults: crate::faults::Faults::default(),
    }
}

/// A narrow passage scaled to `n` robots, for large-swarm runs and benchmarks.
///
/// `n` robots on a square lattice at spacing r_c (so a robot sees about 8 neighbours within
/// r_v = 1.5 m), `columns = ⌈√n⌉` wide; the leader (index 0) is the middle robot of the front
/// column; a wall 1 m thick stands 2 m ahead of the front with a gap of `2.5·√(n/20)` m (the
/// paper's 2.5 m at n = 20) centred on the leader; the path runs straight through the gap to a
/// target as far beyond the wall as the swarm is deep; target radius `2·√(n/20)` m (at least
/// 2 m); the field is closed by boundary walls. Default duration 200 s.
pub fn scaled_passage(n: usize) -> Scenario {
    let n = n.max(1);
    let v = Vec2::new;
    let p = ModelParams::default();
    let spacing = p.standard_distance;
    let side = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(side);
    let depth = (side - 1) as f64 * spacing;
    let height = (rows - 1) as f64 * spacing;
    // Lattice: columns along x (depth), rows along y; robot k at column k / rows, row k % rows,
    // so the last column (the front) holds the last robots.
    let origin = v(2.0, 2.0);
    let mut robots: Vec<Vec2> = (0..n)
        .map(|k| origin + v((k / rows) as f64 * spacing, (k % rows) as f64 * spacing))
        .collect();
    let front_x = robots.iter().map(|r| r.x).fold(f64::NEG_INFINITY, f64::max);
    let mid_y = origin.y + height / 2.0;
    // The leader: the front robot nearest the middle row, moved to index 0.
    let leader = (0..n)
        .filter(|&k| robots[k].x == front_x)
        .min_by(|&a, &b| {
            (robots[a].y - mid_y)
                .abs()
                .total_cmp(&(robots[b].y - mid_y).abs())
                .then(a.cmp(&b))
        })
        .expect("at least one robot");
    robots.swap(0, leader);
    let x_l = robots[0];
    let scale = (n as f64 / 20.0).sqrt().max(1.0);
    let gap = 2.5 * scale;
    let wall_x = front_x + 2.0;
    let target = v(wall_x + 1.0 + depth.max(4.0), x_l.y);
    let field_lo = v(0.0, 0.0);
    let field_hi = v(target.x + 2.0 * scale + 2.0, origin.y + height + 2.0);
    let (g0, g1) = (x_l.y - gap / 2.0, x_l.y + gap / 2.0);
    let mut obstacles = vec![
        Obstacle::Segment {
            a: v(field_lo.x, field_lo.y),
            b: v(field_hi.x, field_lo.y),
        },
        Obstacle::Segment {
            a: v(field_hi.x, field_lo.y),
            b: v(field_hi.x, field_hi.y),
        },
        Obstacle::Segment {
            a: v(field_hi.x, field_hi.y),
            b: v(field_lo.x, field_hi.y),
        },
        Obstacle::Segment {
            a: v(field_lo.x, field_hi.y),
            b: v(field_lo.x, field_lo.y),
        },
    ];
    if g0 > field_lo.y {
        obstacles.push(Obstacle::Rect {
            min: v(wall_x, field_lo.y),
            max: v(wall_x + 1.0, g0),
        });
    }
    if g1 < field_hi.y {
        obstacles.push(Obstacle::Rect {
            min: v(wall_x, g1),
            max: v(wall_x + 1.0, field_hi.y),
        });
    }
    Scenario {
        name: format!("scaled-passage-{n}"),
        params: p,
        method: Method::CbfCos,
        integrator: Integrator::Zoh,
        obstacle_cbf: ObstacleCbf::Surface,
        numerics: Numerics::Exact,
        field: (field_lo, field_hi),
        obstacles,
        robots,
        leader: 0,
        waypoints: vec![x_l, v(wall_x + 0.5, x_l.y), target],
        cruise_speed: 0.10,
        target,
        target_radius: 2.0 * scale,
        duration: 200.0,
        seed: 0,
        output_every: 10,
        faults: crate::faults::Faults::default(),
    }
}

/// Start positions of the narrow passage, leader first.
pub const NARROW_PASSAGE_ROBOTS: [[f64; 2]; 20] = [
    [5.0, 8.0],
    [4.0, 8.0],
    [4.0, 7.0],
    [3.133975, 7.5],
    [3.133975, 8.5],
    [4.0, 9.0],
    [3.133975, 6.5],
    [2.267949, 8.0],
    [3.133975, 9.5],
    [4.0, 6.0],
    [2.267949, 7.0],
    [2.267949, 9.0],
    [4.0, 10.0],
    [2.267949, 6.0],
    [1.401924, 7.5],
    [1.401924, 8.5],
    [2.267949, 10.0],
    [1.401924, 6.5],
    [1.401924, 9.5],
    [0.535898, 8.0],
];

/// The point the built-in swarm is grown around: the first follower, 1 m behind the leader.
pub const BLOCK_ORIGIN: Vec2 = Vec2 { x: 4.0, y: 8.0 };

/// Lattice points closer than this to the field boundary are not used (m). The shipped layout's
/// rearmost robot is 0.536 m from the left wall.
const BOUNDARY_CLEARANCE: f64 = 0.5;

/// Sort key of a lattice point: distance from [`BLOCK_ORIGIN`] (to 1 µm, so the rounding of the
/// shipped coordinates does not split ties), then the angle around it measured clockwise from
/// straight down.
fn ring_key(p: Vec2) -> (i64, f64) {
    let d = p - BLOCK_ORIGIN;
    let dist = (d.norm() * 1e6).round() as i64;
    let angle = d.y.atan2(d.x).to_degrees();
    (dist, (270.0 - angle).rem_euclid(360.0))
}

/// The shipped start positions as points.
fn shipped_robots() -> Vec<Vec2> {
    NARROW_PASSAGE_ROBOTS
        .iter()
        .map(|&[x, y]| Vec2::new(x, y))
        .collect()
}

/// Every further point of the hexagonal lattice (spacing 1 m) the shipped layout sits on:
/// columns x = 4 − k·√3/2 (k ≥ 0, so none ahead of the first follower), integer y in even
/// columns and half-integer y in odd ones, at least [`BOUNDARY_CLEARANCE`] inside the field
/// [0, 16]², not already in the shipped layout; in [`ring_key`] order; coordinates rounded to
/// 6 decimals like the shipped ones.
fn extra_lattice_points() -> Vec<Vec2> {
    let shipped = shipped_robots();
    let round6 = |v: f64| (v * 1e6).round() / 1e6;
    let mut pts = Vec::new();
    for k in 0.. {
        let x = 4.0 - k as f64 * 3f64.sqrt() / 2.0;
        if x < BOUNDARY_CLEARANCE {
            break;
        }
        let offset = if k % 2 == 1 { 0.5 } else { 0.0 };
        for j in 0..=16 {
            let y = j as f64 + offset;
            if !(BOUNDARY_CLEARANCE..=16.0 - BOUNDARY_CLEARANCE).contains(&y) {
                continue;
            }
            let p = Vec2::new(round6(x), y);
            if shipped.iter().all(|s| s.distance(p) > 1e-3) {
                pts.push(p);
            }
        }
    }
    pts.sort_by(|a, b| {
        let (ka, kb) = (ring_key(*a), ring_key(*b));
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    pts
}

/// Most robots [`narrow_passage_robots`] can place.
pub fn narrow_passage_capacity() -> usize {
    NARROW_PASSAGE_ROBOTS.len() + extra_lattice_points().len()
}

/// Start positions of `n` robots for the built-in narrow passage, leader (index 0) at (5, 8).
///
/// The shipped 20 positions are the leader and the 19 points of a hexagonal lattice (spacing
/// 1 m) nearest to the first follower at (4, 8) within the band 6 ≤ y ≤ 10, listed by distance
/// from (4, 8) and, at equal distance, clockwise from straight down. For `n ≤ 20` this gives the
/// first `n` shipped positions (so `n = 20` is exactly the shipped layout); beyond 20 the
/// shipped layout is kept and grown by the other lattice points behind the first follower, in
/// the same order (the band would make a long swarm leave the field). An error (key `robots`)
/// for 0 robots or more than [`narrow_passage_capacity`].
pub fn narrow_passage_robots(n: usize) -> Result<Vec<Vec2>, ValidationError> {
    if n == 0 {
        return Err(ValidationError::new(
            "robots",
            "at least one robot is needed",
        ));
    }
    let mut pts = shipped_robots();
    pts.extend(extra_lattice_points());
    if n > pts.len() {
        return Err(ValidationError::new(
            "robots",
            format!(
                "the narrow passage's start area holds at most {} robots, got {n}",
                pts.len()
            ),
        ));
    }
    pts.truncate(n);
    Ok(pts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn narrow_passage_is_valid() {
        let s = narrow_passage();
        s.validate().unwrap();
        assert_eq!(s.steps(), 10_000);
        assert_eq!(s.robots.len(), 20);
    }

    #[test]
    fn scaled_passage_is_valid_at_every_size() {
        for n in [1, 2, 20, 37, 1000, 10_000] {
            let s = scaled_passage(n);
            s.validate().unwrap_or_else(|e| panic!("n = {n}: {e}"));
            assert_eq!(s.robots.len(), n);
            let x_l = s.robots[0];
            assert!(
                s.robots.iter().all(|r| r.x <= x_l.x),
                "n = {n}: the leader is at the front"
            );
        }
    }

    #[test]
    fn lattices() {
        let sq = lattice(LatticeKind::Square, Vec2::ZERO, 5, 2, 1.0);
        assert_eq!(sq[4], Vec2::new(0.0, 2.0));
        let hx = lattice(LatticeKind::Hexagonal, Vec2::ZERO, 4, 2, 1.0);
        assert!((hx[2].x - 0.5).abs() < 1e-15 && (hx[2].y - 3f64.sqrt() / 2.0).abs() < 1e-15);
        assert!((hx[0].distance(hx[2]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn twenty_robots_are_the_shipped_layout() {
        let shipped = shipped_robots();
        assert_eq!(narrow_passage_robots(20).unwrap(), shipped);
        assert_eq!(narrow_passage_robots(10).unwrap(), shipped[..10].to_vec());
        // The shipped followers are in ring order, so every prefix is a compact block.
        for w in shipped[1..].windows(2) {
            let (a, b) = (ring_key(w[0]), ring_key(w[1]));
            assert!(a.0 < b.0 || (a.0 == b.0 && a.1 < b.1), "{w:?}");
        }
        assert_eq!(
            narrow_passage_robots(0).unwrap_err().to_string(),
            "robots: at least one robot is needed"
        );
        let max = narrow_passage_capacity();
        assert!(max > 60, "{max}");
        assert_eq!(narrow_passage_robots(max).unwrap().len(), max);
        assert!(narrow_passage_robots(max + 1).is_err());
    }

    #[test]
    fn forty_robots_make_a_valid_compact_scene() {
        let mut s = narrow_passage_with_gap(2.5);
        s.robots = narrow_passage_robots(40).unwrap();
        s.validate().unwrap();
        assert!(s.robots.iter().all(|p| p.x <= 5.0 && p.x >= 0.5));
        let spread = s
            .robots
            .iter()
            .map(|p| p.distance(BLOCK_ORIGIN))
            .fold(0.0, f64::max);
        assert!(spread < 4.5, "{spread}");
        // Every size of the study validates with the jitter the study uses.
        for n in [10, 20, 40] {
            s.robots = narrow_passage_robots(n).unwrap();
            for seed in 0..5 {
                s.jittered(0.1, seed).unwrap().validate().unwrap();
            }
        }
    }
}
