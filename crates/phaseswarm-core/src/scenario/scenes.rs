//! The built-in scenes: the one place they are built.
//!
//! * [`narrow_passage`] — the paper's Fig. 5 scene in our reading (20 robots; the shipped
//!   `scenarios/narrow-passage.toml` is checked against it by a test of `phaseswarm-scenario`),
//!   and [`narrow_passage_with_gap`] with another gap width;
//! * [`passage`] — the narrow passage for N robots: the paper's scene up to 78 robots, a grown
//!   field beyond; what `phaseswarm run --robots N` and a sweep's `robots` axis build;
//! * [`scaled_passage`] — the benchmark scene: a passage whose field, gap and target grow with
//!   √N, so that a swarm of millions flows; what `phaseswarm bench` builds;
//! * [`lattice`] — square and hexagonal lattices for generated swarms.

use super::Scenario;
use crate::config::{Integrator, Numerics, ObstacleCbf};
use crate::gate::Gate;
use crate::geometry::Vec2;
use crate::methods::Method;
use crate::obstacles::Obstacle;
use crate::params::ModelParams;
use crate::validation::{MAX_ROBOTS, ValidationError};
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

/// The four boundary walls of the field `[lo, hi]` as segments, in the order bottom, right, top,
/// left (what a scenario file's `field.walls = true` adds before its own obstacles).
pub fn field_walls(lo: Vec2, hi: Vec2) -> [Obstacle; 4] {
    let v = Vec2::new;
    [
        Obstacle::Segment {
            a: v(lo.x, lo.y),
            b: v(hi.x, lo.y),
        },
        Obstacle::Segment {
            a: v(hi.x, lo.y),
            b: v(hi.x, hi.y),
        },
        Obstacle::Segment {
            a: v(hi.x, hi.y),
            b: v(lo.x, hi.y),
        },
        Obstacle::Segment {
            a: v(lo.x, hi.y),
            b: v(lo.x, lo.y),
        },
    ]
}

/// The paper's Fig. 5 scene in our reading (our reading of the paper's Section 4 and Fig. 5; ARCHITECTURE.md): field
/// `[0,16]²` closed by boundary walls (segments), one wall `x ∈ [7.5, 8.5]` with a 2.5 m gap at
/// `y ∈ [6.75, 9.25]`, 20 robots in a hexagonal block with the leader (index 0) at (5, 8), path
/// (5,8) → (6.5,8) → (9.5,8) → (12,8) at 0.10 m/s, target (12, 8) with radius 2 m, 200 s,
/// method `cbf-cos`; a [`Gate`] across the gap at the wall's far face, x = 8.5, counts the
/// robots through it (a measurement only). The shipped `scenarios/narrow-passage.toml` describes the same scene.
pub fn narrow_passage() -> Scenario {
    narrow_passage_with_gap(2.5)
}

/// [`narrow_passage`] with another gap width (m), centred on y = 8.
pub fn narrow_passage_with_gap(gap: f64) -> Scenario {
    let v = Vec2::new;
    let (lo, hi) = (v(0.0, 0.0), v(16.0, 16.0));
    let (g0, g1) = (8.0 - gap / 2.0, 8.0 + gap / 2.0);
    let mut obstacles = field_walls(lo, hi).to_vec();
    obstacles.extend([
        Obstacle::Rect {
            min: v(7.5, 0.0),
            max: v(8.5, g0),
        },
        Obstacle::Rect {
            min: v(7.5, g1),
            max: v(8.5, 16.0),
        },
    ]);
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
        gate: Some(Gate::new(v(8.5, g0), v(8.5, g1))),
        duration: 200.0,
        seed: 0,
        output_every: 10,
        stop_when_decided: false,
        faults: crate::faults::Faults::default(),
    }
}

/// The benchmark scene: a narrow passage scaled to `n` robots, gap included, for throughput
/// benchmarks and scale tests (the gap grows with √N, unlike [`passage`]'s).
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
    let mut obstacles = field_walls(field_lo, field_hi).to_vec();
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
        gate: None,
        duration: 200.0,
        seed: 0,
        output_every: 10,
        stop_when_decided: false,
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

/// Where in the formation the leader starts: which robot of a layout leads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LeaderPlacement {
    /// The robot farthest ahead along the path's first leg.
    Front,
    /// The robot nearest the formation's centroid.
    Middle,
    /// The robot farthest behind along the path's first leg.
    Back,
}

crate::config::named_choices!(LeaderPlacement {
    Front => "front",
    Middle => "middle",
    Back => "back",
});

impl LeaderPlacement {
    /// The index of the robot that leads `robots` along `waypoints` (at least two points; the
    /// first leg gives "ahead"):
    /// - `Front` / `Back`: among the robots within 0.5 m (along the leg) of the one farthest
    ///   ahead / behind, the one nearest the line of the first leg;
    /// - `Middle`: the robot nearest the centroid of `robots`.
    ///
    /// Ties go to the lower index. `None` for no robots or a first leg of zero length.
    pub fn leader(self, robots: &[Vec2], waypoints: &[Vec2]) -> Option<usize> {
        let (w0, w1) = (*waypoints.first()?, *waypoints.get(1)?);
        let d = (w1 - w0).try_unit(0.0)?;
        if robots.is_empty() {
            return None;
        }
        let along = |p: Vec2| (p - w0).dot(d);
        let off_line = |p: Vec2| (p - w0).cross(d).abs();
        let nearest = |key: &dyn Fn(Vec2) -> f64, keep: &dyn Fn(Vec2) -> bool| {
            (0..robots.len())
                .filter(|&k| keep(robots[k]))
                .min_by(|&a, &b| key(robots[a]).total_cmp(&key(robots[b])).then(a.cmp(&b)))
        };
        match self {
            LeaderPlacement::Middle => {
                let c = robots.iter().fold(Vec2::ZERO, |acc, p| acc + *p) / robots.len() as f64;
                nearest(&|p| p.distance(c), &|_| true)
            }
            LeaderPlacement::Front => {
                let top = robots
                    .iter()
                    .map(|p| along(*p))
                    .fold(f64::NEG_INFINITY, f64::max);
                nearest(&off_line, &|p| along(p) >= top - 0.5)
            }
            LeaderPlacement::Back => {
                let bottom = robots
                    .iter()
                    .map(|p| along(*p))
                    .fold(f64::INFINITY, f64::min);
                nearest(&off_line, &|p| along(p) <= bottom + 0.5)
            }
        }
    }
}

/// The point the built-in swarm is grown around: the first follower, 1 m behind the leader.
pub const BLOCK_ORIGIN: Vec2 = Vec2 { x: 4.0, y: 8.0 };

/// Lattice points closer than this to the field boundary are not used (m). The shipped layout's
/// rearmost robot is 0.536 m from the left wall.
const BOUNDARY_CLEARANCE: f64 = 0.5;

/// Side of the paper's square field (m).
const PAPER_SIDE: f64 = 16.0;

/// Sort key of a lattice point: distance from the first follower `origin` (to 1 µm, so the
/// rounding of the shipped coordinates does not split ties), then the angle around it measured
/// clockwise from straight down.
fn ring_key(p: Vec2, origin: Vec2) -> (i64, f64) {
    let d = p - origin;
    let dist = (d.norm() * 1e6).round() as i64;
    let angle = d.y.atan2(d.x).to_degrees();
    (dist, (270.0 - angle).rem_euclid(360.0))
}

/// The start area of the grown passage in a field of height `side` (m): the leader at
/// `(5·side/16, side/2)` — (5, 8) in the paper's 16 m field — and the first follower 1 m behind.
#[derive(Debug, Clone, Copy)]
struct StartArea {
    side: f64,
    leader: Vec2,
}

impl StartArea {
    fn new(side: f64) -> Self {
        let round6 = |v: f64| (v * 1e6).round() / 1e6;
        StartArea {
            side,
            leader: Vec2::new(round6(5.0 * side / PAPER_SIDE), side / 2.0),
        }
    }

    fn first_follower(&self) -> Vec2 {
        self.leader - Vec2::new(1.0, 0.0)
    }

    /// The shipped start positions, moved with the leader.
    fn shipped(&self) -> Vec<Vec2> {
        let shift = self.leader - Vec2::new(5.0, 8.0);
        NARROW_PASSAGE_ROBOTS
            .iter()
            .map(|&[x, y]| Vec2::new(x, y) + shift)
            .collect()
    }

    /// Column `k` of the hexagonal lattice (spacing 1 m) the shipped layout sits on, counted
    /// back from the first follower: its x (rounded to 6 decimals like the shipped coordinates)
    /// and its row offset (0 in even columns, ½ in odd ones).
    fn column(&self, k: usize) -> (f64, f64) {
        let round6 = |v: f64| (v * 1e6).round() / 1e6;
        let x = round6(self.first_follower().x - k as f64 * 3f64.sqrt() / 2.0);
        (x, if k % 2 == 1 { 0.5 } else { 0.0 })
    }

    /// The rows of a column with offset `offset` that keep [`BOUNDARY_CLEARANCE`] from the field's
    /// bottom and top: y = `offset + j` for `j` in the range.
    fn rows(&self, offset: f64) -> std::ops::RangeInclusive<i64> {
        let lo = (BOUNDARY_CLEARANCE - offset).ceil() as i64;
        let hi = (self.side - BOUNDARY_CLEARANCE - offset).floor() as i64;
        lo..=hi
    }

    /// How many robots the start area holds: the leader and every lattice point behind it.
    fn capacity(&self) -> usize {
        let mut count = 1usize;
        for k in 0.. {
            let (x, offset) = self.column(k);
            if x < BOUNDARY_CLEARANCE {
                break;
            }
            let r = self.rows(offset);
            count += (r.end() - r.start() + 1).max(0) as usize;
        }
        count
    }

    /// The leader, the shipped followers, then every further lattice point at least
    /// [`BOUNDARY_CLEARANCE`] inside the field and not ahead of the first follower, in
    /// [`ring_key`] order around it; the first `n`.
    fn robots(&self, n: usize) -> Vec<Vec2> {
        let mut pts = self.shipped();
        if n > pts.len() {
            let origin = self.first_follower();
            let mut extra = Vec::new();
            for k in 0.. {
                let (x, offset) = self.column(k);
                if x < BOUNDARY_CLEARANCE {
                    break;
                }
                for j in self.rows(offset) {
                    let p = Vec2::new(x, offset + j as f64);
                    if pts.iter().all(|s| s.distance(p) > 1e-3) {
                        extra.push(p);
                    }
                }
            }
            let mut keyed: Vec<((i64, f64), Vec2)> = extra
                .into_iter()
                .map(|p| (ring_key(p, origin), p))
                .collect();
            keyed.sort_by(|a, b| a.0.0.cmp(&b.0.0).then(a.0.1.total_cmp(&b.0.1)));
            pts.extend(keyed.into_iter().map(|(_, p)| p));
        }
        pts.truncate(n);
        pts
    }
}

/// Most robots the paper's 16 m field holds in [`passage`]'s start layout: up to this many,
/// [`passage`] keeps the paper's field, wall and target.
pub fn narrow_passage_capacity() -> usize {
    StartArea::new(PAPER_SIDE).capacity()
}

/// The narrow passage for `n` robots with a wall gap of `gap` m: the one builder behind
/// `phaseswarm run --robots N`, a sweep's `robots` and `gap` axes on the built-in scene, and
/// `phaseswarm.narrow_passage(robots=N)` in Python.
///
/// - **Robots.** The leader (index 0) and the shipped 19 followers, then the further points of the
///   same hexagonal lattice (spacing 1 m) behind the first follower, nearest first (by distance
///   from the first follower and, at equal distance, clockwise from straight down), at least
///   0.5 m inside the field. So `n ≤ 20` gives the first `n` shipped positions and `n = 20` is
///   [`narrow_passage_with_gap`] exactly.
/// - **Field.** Up to [`narrow_passage_capacity`] robots (78), the paper's scene: field
///   `[0,16]²`, wall `x ∈ [7.5, 8.5]`, path (5,8) → (6.5,8) → (9.5,8) → (12,8), target (12, 8).
///   Beyond, the field grows: its height is the smallest even number of metres ≥ 18 whose
///   start area holds `n` robots, the leader starts at `(5·H/16, H/2)`, the wall (1 m thick,
///   across the whole field but for the gap, centred on the leader's row) stands 2.5 m ahead
///   of it, and the target lies `max(3.5, R)` beyond the wall, where `R = √(n·(√3/2)/π)` is
///   the radius of a disc the swarm fills at its lattice density; the field reaches
///   `max(4, R + 1)` beyond the target. The path runs from the leader 1.5 m to the wall, 3 m
///   through it, then to the target. The gate spans the gap at the wall's far face.
/// - **Time.** Target radius 2 m; duration `max(200, 4·n)` s (200 s up to 50 robots).
///
/// An error (key `robots` or `gap`) for 0 robots, more than [`MAX_ROBOTS`], or a gap outside
/// `(0, H)`.
pub fn passage(n: usize, gap: f64) -> Result<Scenario, ValidationError> {
    if n == 0 {
        return Err(ValidationError::new(
            "robots",
            "at least one robot is needed",
        ));
    }
    if n > MAX_ROBOTS {
        return Err(ValidationError::new(
            "robots",
            format!("{n} robots; at most {MAX_ROBOTS} are supported"),
        ));
    }
    let paper = StartArea::new(PAPER_SIDE);
    let area = if n <= paper.capacity() {
        paper
    } else {
        // Capacity grows about as 0.3·H²: start near the answer, then step up 2 m at a time.
        let guess = ((n as f64 / 0.3).sqrt() - 4.0).max(18.0);
        let mut side = 2.0 * (guess / 2.0).floor();
        while StartArea::new(side).capacity() < n {
            side += 2.0;
        }
        StartArea::new(side)
    };
    if !(gap > 0.0 && gap < area.side) {
        return Err(ValidationError::new(
            "gap",
            format!(
                "must be between 0 and {} m (the field's height), got {gap}",
                area.side
            ),
        ));
    }
    let mut s = if area.side == PAPER_SIDE {
        narrow_passage_with_gap(gap)
    } else {
        grown_passage_scene(&area, n, gap)
    };
    s.robots = area.robots(n);
    s.duration = (4.0 * n as f64).max(200.0);
    if n != 20 {
        s.name = format!("narrow-passage-{n}");
    }
    Ok(s)
}

/// The field, wall, path and target of [`passage`] beyond the paper's field.
fn grown_passage_scene(area: &StartArea, n: usize, gap: f64) -> Scenario {
    let v = Vec2::new;
    let x_l = area.leader;
    let radius = (n as f64 * 3f64.sqrt() / 2.0 / std::f64::consts::PI).sqrt();
    let wall = x_l.x + 2.5;
    let target = v(wall + 1.0 + radius.max(3.5), x_l.y);
    let hi = v(target.x + (radius + 1.0).max(4.0), area.side);
    let lo = v(0.0, 0.0);
    let (g0, g1) = (x_l.y - gap / 2.0, x_l.y + gap / 2.0);
    let mut s = narrow_passage_with_gap(gap);
    s.field = (lo, hi);
    s.obstacles = field_walls(lo, hi).to_vec();
    s.obstacles.extend([
        Obstacle::Rect {
            min: v(wall, lo.y),
            max: v(wall + 1.0, g0),
        },
        Obstacle::Rect {
            min: v(wall, g1),
            max: v(wall + 1.0, hi.y),
        },
    ]);
    s.waypoints = vec![x_l, v(wall - 1.0, x_l.y), v(wall + 2.0, x_l.y), target];
    s.gate = Some(Gate::new(v(wall + 1.0, g0), v(wall + 1.0, g1)));
    s.target = target;
    s
}

/// Start positions of `n` robots for the built-in narrow passage in the paper's 16 m field,
/// leader (index 0) at (5, 8): [`passage`]'s layout (the shipped layout cut, or grown on its
/// lattice behind the first follower). An error (key `robots`) for 0 robots or more than
/// [`narrow_passage_capacity`]; [`passage`] grows the field instead.
pub fn narrow_passage_robots(n: usize) -> Result<Vec<Vec2>, ValidationError> {
    if n == 0 {
        return Err(ValidationError::new(
            "robots",
            "at least one robot is needed",
        ));
    }
    let area = StartArea::new(PAPER_SIDE);
    let cap = area.capacity();
    if n > cap {
        return Err(ValidationError::new(
            "robots",
            format!("the narrow passage's start area holds at most {cap} robots, got {n}"),
        ));
    }
    Ok(area.robots(n))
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
        let area = StartArea::new(PAPER_SIDE);
        let shipped = area.shipped();
        assert_eq!(narrow_passage_robots(20).unwrap(), shipped);
        assert_eq!(narrow_passage_robots(10).unwrap(), shipped[..10].to_vec());
        // The shipped followers are in ring order, so every prefix is a compact block.
        for w in shipped[1..].windows(2) {
            let (a, b) = (ring_key(w[0], BLOCK_ORIGIN), ring_key(w[1], BLOCK_ORIGIN));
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

    #[test]
    fn passage_is_the_paper_scene_up_to_its_capacity() {
        assert_eq!(passage(20, 2.5).unwrap(), narrow_passage());
        let cap = narrow_passage_capacity();
        assert_eq!(cap, 78);
        for n in [1, 10, 40, cap] {
            let s = passage(n, 2.0).unwrap();
            assert_eq!(s.robots, narrow_passage_robots(n).unwrap());
            assert_eq!(s.field, narrow_passage_with_gap(2.0).field);
            assert_eq!(s.obstacles, narrow_passage_with_gap(2.0).obstacles);
            assert_eq!(s.duration, (4.0 * n as f64).max(200.0));
        }
        assert_eq!(passage(0, 2.5).unwrap_err().key, "robots");
        assert_eq!(passage(20, 16.0).unwrap_err().key, "gap");
        assert_eq!(passage(20, f64::NAN).unwrap_err().key, "gap");
    }

    #[test]
    fn passage_grows_its_field_beyond_the_paper_scene() {
        let mut last_side = 16.0;
        for n in [79, 80, 150, 300, 1000] {
            let s = passage(n, 2.5).unwrap();
            s.validate().unwrap_or_else(|e| panic!("n = {n}: {e}"));
            assert_eq!(s.robots.len(), n);
            let (lo, hi) = s.field;
            assert!(hi.y >= last_side && hi.y % 2.0 == 0.0, "n = {n}: {hi:?}");
            last_side = hi.y;
            let leader = s.robots[0];
            assert_eq!(leader.y, hi.y / 2.0);
            // Every follower behind the leader, inside the field by 0.5 m, 1 m from the others.
            for (k, p) in s.robots.iter().enumerate().skip(1) {
                assert!(p.x <= leader.x - 1.0 + 1e-9, "n = {n}: robot {k} at {p:?}");
                assert!(p.x >= lo.x + 0.5 && p.y >= lo.y + 0.5 && p.y <= hi.y - 0.5);
            }
            let mut nearest = f64::INFINITY;
            for i in 0..n.min(400) {
                for j in 0..i {
                    nearest = nearest.min(s.robots[i].distance(s.robots[j]));
                }
            }
            assert!(nearest > 0.999, "n = {n}: {nearest}");
            // The gap: 2.5 m on the leader's row, 2.5 m ahead of it; the target beyond the wall
            // by at least the swarm's disc radius.
            let gap_points: Vec<f64> = [hi.y / 2.0 - 1.24, hi.y / 2.0 + 1.24, hi.y / 2.0 - 1.26]
                .into_iter()
                .map(|y| {
                    s.obstacles
                        .iter()
                        .map(|o| o.nearest(Vec2::new(leader.x + 3.0, y)).distance)
                        .fold(f64::INFINITY, f64::min)
                })
                .collect();
            assert!(gap_points[0] > 0.0 && gap_points[1] > 0.0 && gap_points[2] <= 0.0);
            let radius = (n as f64 * 3f64.sqrt() / 2.0 / std::f64::consts::PI).sqrt();
            assert!(s.target.x - (leader.x + 3.5) >= radius.max(3.5) - 1e-9);
            assert!(hi.x - s.target.x >= radius);
            assert_eq!(s.duration, 4.0 * n as f64);
            for seed in 0..3 {
                s.jittered(0.1, seed).unwrap().validate().unwrap();
            }
        }
        // The smallest field that holds the swarm.
        let s = passage(300, 2.5).unwrap();
        let side = s.field.1.y;
        assert!(StartArea::new(side - 2.0).capacity() < 300);
        assert!(StartArea::new(side).capacity() >= 300);
    }

    #[test]
    fn leader_placements() {
        let s = narrow_passage();
        let at = |p: LeaderPlacement| p.leader(&s.robots, &s.waypoints).unwrap();
        // The shipped leader is the front robot; the rearmost (0.54, 8) is the back one.
        assert_eq!(at(LeaderPlacement::Front), 0);
        assert_eq!(
            s.robots[at(LeaderPlacement::Back)],
            Vec2::new(0.535898, 8.0)
        );
        let m = s.robots[at(LeaderPlacement::Middle)];
        let c = s.robots.iter().fold(Vec2::ZERO, |a, p| a + *p) / 20.0;
        assert!(s.robots.iter().all(|p| p.distance(c) >= m.distance(c)));
        // "Ahead" follows the first leg: reversed, front and back swap.
        let back: Vec<Vec2> = s.waypoints.iter().rev().copied().collect();
        assert_eq!(
            LeaderPlacement::Back.leader(&s.robots, &back),
            Some(at(LeaderPlacement::Front))
        );
        assert_eq!(LeaderPlacement::Front.leader(&[], &s.waypoints), None);
        assert_eq!(
            LeaderPlacement::from_name("middle"),
            Some(LeaderPlacement::Middle)
        );
    }
}
