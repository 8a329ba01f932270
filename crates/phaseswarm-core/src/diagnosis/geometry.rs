//! The geometric facts of the diagnosis: connected components of the swarm, and the free width
//! and constriction width computed from the obstacles alone (the rules are in the module docs of
//! [`crate::diagnosis`]).

use super::{CHORD_DIRECTIONS, SAMPLE_ALL_ROBOTS_UP_TO, SAMPLE_SPACING};
use crate::geometry::Vec2;
use crate::obstacles::Obstacle;

/// Connected components of the graph linking robots whose centres are within `r` (a robot with
/// a non-finite position is a component of its own).
pub fn components(positions: &[Vec2], r: f64) -> usize {
    let n = positions.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut groups = n;
    let mut link = |parent: &mut Vec<usize>, i: usize, j: usize| {
        let (a, b) = (find(parent, i), find(parent, j));
        if a != b {
            parent[a] = b;
            groups -= 1;
        }
    };
    let r2 = r * r;
    let finite: Vec<usize> = (0..n).filter(|&i| positions[i].is_finite()).collect();
    if finite.len() <= crate::sense::BRUTE_FORCE_BELOW {
        for (a, &i) in finite.iter().enumerate() {
            for &j in &finite[a + 1..] {
                if (positions[i] - positions[j]).norm_sq() <= r2 {
                    link(&mut parent, i, j);
                }
            }
        }
    } else {
        let pts: Vec<Vec2> = finite.iter().map(|&i| positions[i]).collect();
        let mut grid = crate::neighbors::NeighborGrid::new();
        grid.rebuild(&pts, r);
        for (a, x) in pts.iter().enumerate() {
            grid.for_each_candidate(*x, |b| {
                if b > a && (pts[b] - *x).norm_sq() <= r2 {
                    link(&mut parent, finite[a], finite[b]);
                }
            });
        }
    }
    groups
}

/// An obstacle and its bounding box, as the chord searches query it (the box is computed once,
/// not at every query as [`Obstacle::distance_lower_bound`] does).
#[derive(Debug, Clone, Copy)]
struct Near<'a> {
    lo: Vec2,
    hi: Vec2,
    shape: Shape,
    obstacle: &'a Obstacle,
}

/// What [`Near::distance`] computes itself (the rest asks [`Obstacle::nearest`]).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    Rect,
    Segment(Vec2, Vec2),
    Other,
}

impl<'a> Near<'a> {
    fn new(obstacle: &'a Obstacle) -> Self {
        let (lo, hi) = obstacle.bounds();
        Near {
            lo,
            hi,
            shape: match obstacle {
                Obstacle::Rect { .. } => Shape::Rect,
                Obstacle::Segment { a, b } => Shape::Segment(*a, *b),
                _ => Shape::Other,
            },
            obstacle,
        }
    }

    /// [`Obstacle::distance_lower_bound`]: the same operations on the same box, so the same bits.
    #[inline]
    fn lower_bound(&self, x: Vec2) -> f64 {
        let dx = (self.lo.x - x.x).max(x.x - self.hi.x).max(0.0);
        let dy = (self.lo.y - x.y).max(x.y - self.hi.y).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }

    /// `nearest(x).distance`, given `lb = self.lower_bound(x)`. A rectangle is its own box:
    /// outside it (`lb > 0`) its nearest point is `x` clamped to it, and `x − clamp(x)` has the
    /// components `∓dx`, `∓dy` of the lower bound (IEEE subtraction is sign-symmetric), so the
    /// distance `sqrt(r.x² + r.y²)` is `lb` bit for bit. A segment's distance is computed here
    /// with `nearest`'s operations (projection clamped to the ends, `‖x − p‖`, 0 when that is
    /// not positive), without the normal and curvature it also divides out. Both tested
    /// against `nearest` bit for bit.
    #[inline]
    fn distance(&self, x: Vec2, lb: f64) -> f64 {
        match self.shape {
            Shape::Rect if lb > 0.0 => lb,
            Shape::Segment(a, b) => {
                let ab = b - a;
                let t = (x - a).dot(ab) / ab.norm_sq();
                let p = match t {
                    t if t <= 0.0 => a,
                    t if t >= 1.0 => b,
                    t => a + ab * t,
                };
                let d = (x - p).norm();
                if d > 0.0 { d } else { 0.0 }
            }
            _ => self.obstacle.nearest(x).distance,
        }
    }
}

/// Signed distance from `x` to the nearest obstacle surface among `obstacles` (negative inside
/// a closed shape), looking only at obstacles that could be closer than `cap`; `cap` if none.
fn clearance(obstacles: &[Near], x: Vec2, cap: f64) -> f64 {
    let mut best = cap;
    for o in obstacles {
        let lb = o.lower_bound(x);
        if lb < best {
            best = best.min(o.distance(x, lb));
        }
    }
    best
}

/// Distance from `q` along unit `u` to the first obstacle surface, by sphere tracing on the
/// distance function; `max` if none is hit within `max`.
fn ray(obstacles: &[Near], q: Vec2, u: Vec2, max: f64) -> f64 {
    const HIT: f64 = 1e-4;
    let mut s = 0.0;
    for _ in 0..200 {
        let d = clearance(obstacles, q + u * s, max);
        if d <= HIT {
            return s;
        }
        s += d;
        if s >= max {
            return max;
        }
    }
    s.min(max)
}

/// The [`CHORD_DIRECTIONS`](super::CHORD_DIRECTIONS) chord directions, spread over half a turn.
fn chord_directions() -> [Vec2; CHORD_DIRECTIONS] {
    std::array::from_fn(|k| {
        let a = std::f64::consts::PI * k as f64 / CHORD_DIRECTIONS as f64;
        Vec2::new(a.cos(), a.sin())
    })
}

/// The free width at `q` (module docs), searched up to `max`: the shortest chord through `q`
/// between obstacle surfaces over [`CHORD_DIRECTIONS`](super::CHORD_DIRECTIONS) directions; `max` when every chord is
/// at least that long, NaN when `q` is not in free space (inside an obstacle or within 1 mm of one).
pub fn free_width(obstacles: &[Obstacle], q: Vec2, max: f64) -> f64 {
    let near: Vec<Near> = obstacles.iter().map(Near::new).collect();
    let d = clearance(&near, q, max);
    free_width_among(&near, q, max, d, &chord_directions())
}

/// The room beside a robot stopped at `q` (searched up to `max`): along the shortest chord
/// through `q` (the chord [`free_width`] finds), the longer of the two distances from `q` to
/// the obstacle surfaces. A running robot passes the stopped one through that chord only if
/// this is at least `r_s + r_so` (its centre `r_s` from the stopped robot's and `r_so` from the
/// surface); below that the stopped robot closes the chord. NaN when `q` is not in free space.
pub fn room_beside(obstacles: &[Obstacle], q: Vec2, max: f64) -> f64 {
    let near: Vec<Near> = obstacles.iter().map(Near::new).collect();
    if clearance(&near, q, max) < FREE_MIN {
        return f64::NAN;
    }
    let mut best = (f64::INFINITY, max);
    for u in chord_directions() {
        let (a, b) = (ray(&near, q, u, max), ray(&near, q, -u, max));
        if a + b < best.0 {
            best = (a + b, a.max(b));
        }
    }
    best.1
}

/// A sample point closer than this to an obstacle surface (or inside one) is not free space (m).
const FREE_MIN: f64 = 1e-3;

/// [`free_width`] among `obstacles`, given `d = clearance(obstacles, q, max)`.
fn free_width_among(
    obstacles: &[Near],
    q: Vec2,
    max: f64,
    d: f64,
    dirs: &[Vec2; CHORD_DIRECTIONS],
) -> f64 {
    if d < FREE_MIN {
        return f64::NAN;
    }
    let mut best = max;
    for &u in dirs {
        let fwd = ray(obstacles, q, u, best);
        if fwd >= best {
            continue;
        }
        let chord = fwd + ray(obstacles, q, -u, best - fwd);
        best = best.min(chord);
    }
    best
}

/// The largest search radius of [`constriction_width`], in grid cells.
const MAX_SEARCH_CELLS: i64 = 1_000;

/// The constriction width of a swarm: the smallest [`free_width`] (searched up to `max`) over
/// the free points of a [`SAMPLE_SPACING`](super::SAMPLE_SPACING) grid within `r` of some robot (of the leader and
/// the centre only above [`SAMPLE_ALL_ROBOTS_UP_TO`](super::SAMPLE_ALL_ROBOTS_UP_TO) robots); `inf` if every chord is at least
/// `max`.
pub fn constriction_width(
    obstacles: &[Obstacle],
    positions: &[Vec2],
    leader: usize,
    r: f64,
    max: f64,
) -> f64 {
    let h = SAMPLE_SPACING;
    let mut seeds: Vec<Vec2> = if positions.len() <= SAMPLE_ALL_ROBOTS_UP_TO {
        positions
            .iter()
            .copied()
            .filter(|p| p.is_finite())
            .collect()
    } else {
        vec![positions[leader]]
    };
    let c = crate::metrics::center(positions);
    if c.is_finite() {
        seeds.push(c);
    }
    let all: Vec<Near> = obstacles.iter().map(Near::new).collect();
    // Grid cells (i, j) ↦ point (i h, j h) within r of a seed.
    let mut cells: Vec<(i64, i64)> = Vec::new();
    // At most MAX_SEARCH_CELLS cells either way (200 m at the 0.2 m spacing): the grid around a
    // seed has (2k + 1)² points.
    let k = if r > 0.0 {
        (r / h).ceil().min(MAX_SEARCH_CELLS as f64) as i64
    } else {
        0
    };
    // A point farther than max/2 from every obstacle has no chord shorter than `max` (a chord is
    // at least twice the point's clearance), so each seed's square of cells is cut to the box
    // around the obstacles' boxes grown by max/2: the same width, without enumerating the open
    // space of a huge visible range.
    let reach = max / 2.0;
    for p in &seeds {
        let (fi, fj) = ((p.x / h).round(), (p.y / h).round());
        // A robot flung beyond ±1e15 cells (2e14 m) has no grid index with room around it.
        if !(fi.abs() < 1e15 && fj.abs() < 1e15) {
            continue;
        }
        let (ci, cj) = (fi as i64, fj as i64);
        // The square [c - k, c + k]² cut to each grown box (`max`/`min` ignore a NaN bound and
        // keep the casts in range); the cells kept span the cut boxes.
        let cut = |c: i64, lo: f64, hi: f64| {
            let (a, b) = ((c - k) as f64, (c + k) as f64);
            let first = ((lo - reach) / h).floor().max(a);
            let last = ((hi + reach) / h).ceil().min(b);
            (first <= last).then_some((first as i64, last as i64))
        };
        let mut span: Option<(i64, i64, i64, i64)> = None;
        for o in &all {
            if let (Some((i0, i1)), Some((j0, j1))) =
                (cut(ci, o.lo.x, o.hi.x), cut(cj, o.lo.y, o.hi.y))
            {
                span = Some(span.map_or((i0, i1, j0, j1), |(a0, a1, b0, b1)| {
                    (a0.min(i0), a1.max(i1), b0.min(j0), b1.max(j1))
                }));
            }
        }
        let Some((i0, i1, j0, j1)) = span else {
            continue;
        };
        for i in i0..=i1 {
            for j in j0..=j1 {
                let q = Vec2::new(i as f64 * h, j as f64 * h);
                if q.distance(*p) <= r {
                    cells.push((i, j));
                }
            }
        }
    }
    cells.sort_unstable();
    cells.dedup();
    let dirs = chord_directions();
    let mut near: Vec<Near> = Vec::with_capacity(all.len());
    let mut best = max;
    for (i, j) in cells {
        let q = Vec2::new(i as f64 * h, j as f64 * h);
        // A chord through q is at least twice q's clearance: skip points that cannot beat `best`.
        near.clear();
        near.extend(all.iter().filter(|o| o.lower_bound(q) < best));
        if near.is_empty() {
            continue;
        }
        let d = clearance(&near, q, best);
        if d < FREE_MIN || 2.0 * d >= best {
            continue;
        }
        let w = free_width_among(&near, q, best, d, &dirs);
        if w < best {
            best = w;
        }
    }
    if best >= max { f64::INFINITY } else { best }
}

/// The grid spacing of [`cut_off`] (m); grown for a field so large that the grid would hold
/// more than [`CUT_OFF_MAX_CELLS`] points.
pub const CUT_OFF_SPACING: f64 = 0.05;
/// The most grid points [`cut_off`] uses.
pub const CUT_OFF_MAX_CELLS: usize = 2_000_000;
/// How far beyond the field [`cut_off`] searches (m): a field without walls does not confine a
/// way round.
pub const CUT_OFF_BEYOND: f64 = 2.0;

/// How many of the `running` robots the `stopped` ones (and the obstacles) **cut off** from the
/// target: a running robot is cut off when no path leads its centre into the target circle
/// while keeping r_s from every stopped robot's centre and r_so from every obstacle surface.
///
/// This is a certified count, never an over-count. The search runs on a square grid of spacing
/// h ([`CUT_OFF_SPACING`]) over the field grown by [`CUT_OFF_BEYOND`], 8-connected, and counts a
/// grid point as open when it is within δ = h/√2 of meeting those distances (and of the target
/// circle). Any free point lies within δ of its cell's grid point, and a continuous path passes
/// through a chain of 8-adjacent cells, so every free path maps to an open grid path: a robot
/// found without one has no free path at all. (The converse does not hold: a gap narrower than
/// about 2δ may count as open.) `None` when the target is not finite.
#[allow(clippy::too_many_arguments)]
pub fn cut_off(
    obstacles: &[Obstacle],
    field: (Vec2, Vec2),
    stopped: &[Vec2],
    running: &[Vec2],
    target: Vec2,
    target_radius: f64,
    r_s: f64,
    r_so: f64,
) -> Option<usize> {
    if running.is_empty() {
        return Some(0);
    }
    let lo = field.0 - Vec2::new(CUT_OFF_BEYOND, CUT_OFF_BEYOND);
    let hi = field.1 + Vec2::new(CUT_OFF_BEYOND, CUT_OFF_BEYOND);
    let (w, hgt) = (hi.x - lo.x, hi.y - lo.y);
    if !(target.is_finite() && target_radius.is_finite() && w.is_finite() && hgt.is_finite()) {
        return None;
    }
    let max_cells = CUT_OFF_MAX_CELLS as f64;
    let h = CUT_OFF_SPACING.max((w * hgt / max_cells).sqrt());
    let nx = (w / h).ceil() as usize + 1;
    let ny = (hgt / h).ceil() as usize + 1;
    if nx.saturating_mul(ny) > 4 * CUT_OFF_MAX_CELLS {
        return None;
    }
    let delta = h * std::f64::consts::FRAC_1_SQRT_2;
    let all: Vec<Near> = obstacles.iter().map(Near::new).collect();
    let point = |i: usize, j: usize| Vec2::new(lo.x + i as f64 * h, lo.y + j as f64 * h);
    let open = |q: Vec2| {
        stopped.iter().all(|s| q.distance(*s) >= r_s - delta)
            && clearance(&all, q, r_so) >= r_so - delta
    };
    // 0 unknown, 1 open and not yet reached, 2 closed, 3 reached from the target.
    let mut state = vec![0u8; nx * ny];
    let mut queue: Vec<usize> = Vec::new();
    let test = |k: usize, state: &mut Vec<u8>| -> bool {
        if state[k] == 0 {
            state[k] = if open(point(k % nx, k / nx)) { 1 } else { 2 };
        }
        state[k] == 1
    };
    // Seeds: the open grid points within δ of the target circle.
    let reach = target_radius + delta;
    let cell = |x: f64, n: usize| ((x / h).floor().max(0.0) as usize).min(n - 1);
    let (i0, i1) = (
        cell(target.x - reach - lo.x, nx),
        cell(target.x + reach - lo.x, nx) + 1,
    );
    let (j0, j1) = (
        cell(target.y - reach - lo.y, ny),
        cell(target.y + reach - lo.y, ny) + 1,
    );
    for j in j0..=j1.min(ny - 1) {
        for i in i0..=i1.min(nx - 1) {
            let k = j * nx + i;
            if point(i, j).distance(target) <= reach && test(k, &mut state) {
                state[k] = 3;
                queue.push(k);
            }
        }
    }
    while let Some(k) = queue.pop() {
        let (i, j) = ((k % nx) as i64, (k / nx) as i64);
        for (di, dj) in [
            (-1, -1),
            (0, -1),
            (1, -1),
            (-1, 0),
            (1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
        ] {
            let (a, b) = (i + di, j + dj);
            if a < 0 || b < 0 || a >= nx as i64 || b >= ny as i64 {
                continue;
            }
            let n = b as usize * nx + a as usize;
            if test(n, &mut state) {
                state[n] = 3;
                queue.push(n);
            }
        }
    }
    // A robot is connected when its nearest grid point (within δ of it) was reached.
    let reached = |x: Vec2| {
        let (fx, fy) = (((x.x - lo.x) / h).round(), ((x.y - lo.y) / h).round());
        if !(fx >= 0.0 && fy >= 0.0 && fx < nx as f64 && fy < ny as f64) {
            return true; // beyond the searched area: not shown to be cut off
        }
        state[fy as usize * nx + fx as usize] == 3
    };
    Some(
        running
            .iter()
            .filter(|x| x.is_finite() && !reached(**x))
            .count(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot flung far out (the `scenario` fuzz target found one at ~1e300 m, whose grid index
    /// overflowed), a huge visible range and a NaN one: the constriction width is still found
    /// from the other robots, quickly, with no overflow.
    #[test]
    fn far_robots_and_huge_ranges_do_not_overflow_the_grid() {
        let wall = [Obstacle::Rect {
            min: Vec2::new(7.5, 0.0),
            max: Vec2::new(8.5, 6.75),
        }];
        let near = [Vec2::new(7.0, 7.5), Vec2::new(6.0, 7.5)];
        let w = constriction_width(&wall, &near, 0, 1.5, 10.0);
        let far = [
            near[0],
            near[1],
            Vec2::new(1e300, -1e300),
            Vec2::new(9.3e18, 0.0),
        ];
        assert_eq!(constriction_width(&wall, &far, 0, 1.5, 10.0), w);
        let start = std::time::Instant::now();
        let huge = constriction_width(&wall, &near, 0, 1e300, 10.0);
        assert!(huge <= w, "{huge} > {w}");
        assert!(start.elapsed() < std::time::Duration::from_secs(30));
        assert!(constriction_width(&wall, &near, 0, f64::NAN, 10.0) >= w);
    }

    /// Cutting each seed's square to the obstacles' grown boxes changes no width: the cut search
    /// equals the whole square's, point for point, on walls with a gap, a forest of discs and a
    /// segment, for visible ranges from 0.5 m to 30 m and several search limits.
    #[test]
    fn cut_search_equals_the_whole_square() {
        fn whole_square(obstacles: &[Obstacle], positions: &[Vec2], r: f64, max: f64) -> f64 {
            let h = SAMPLE_SPACING;
            let dirs = chord_directions();
            let k = (r / h).ceil() as i64;
            let mut seeds = positions.to_vec();
            seeds.push(crate::metrics::center(positions));
            let mut best = max;
            for p in &seeds {
                let (ci, cj) = ((p.x / h).round() as i64, (p.y / h).round() as i64);
                for i in ci - k..=ci + k {
                    for j in cj - k..=cj + k {
                        let q = Vec2::new(i as f64 * h, j as f64 * h);
                        if q.distance(*p) > r {
                            continue;
                        }
                        // The same pruning as the search itself (a chord is at least
                        // twice q's clearance).
                        let near: Vec<Near> = obstacles
                            .iter()
                            .map(Near::new)
                            .filter(|o| o.lower_bound(q) < best)
                            .collect();
                        if near.is_empty() {
                            continue;
                        }
                        let d = clearance(&near, q, best);
                        if d < FREE_MIN || 2.0 * d >= best {
                            continue;
                        }
                        best = best.min(free_width_among(&near, q, best, d, &dirs));
                    }
                }
            }
            if best >= max { f64::INFINITY } else { best }
        }
        let walls = vec![
            Obstacle::Rect {
                min: Vec2::new(7.5, 0.0),
                max: Vec2::new(8.5, 3.75),
            },
            Obstacle::Rect {
                min: Vec2::new(7.5, 6.25),
                max: Vec2::new(8.5, 10.0),
            },
            Obstacle::Segment {
                a: Vec2::new(12.0, 1.0),
                b: Vec2::new(14.0, 2.5),
            },
        ];
        let forest: Vec<Obstacle> = (0..12)
            .map(|n| Obstacle::Circle {
                center: Vec2::new(3.0 + 1.7 * f64::from(n % 4), 2.0 + 2.3 * f64::from(n / 4)),
                radius: 0.3 + 0.05 * f64::from(n % 3),
            })
            .collect();
        let robots = [
            Vec2::new(5.0, 5.0),
            Vec2::new(6.1, 4.4),
            Vec2::new(9.3, 5.2),
            Vec2::new(4.2, 3.1),
        ];
        for obstacles in [&walls, &forest] {
            for r in [0.5, 1.5, 4.0, 30.0] {
                for max in [1.0, 3.8, 7.6] {
                    let cut = constriction_width(obstacles, &robots, 0, r, max);
                    let whole = whole_square(obstacles, &robots, r, max);
                    assert_eq!(cut.to_bits(), whole.to_bits(), "r {r}, max {max}");
                }
            }
        }
    }

    /// [`cut_off`] on the cases its certificate is about: nothing stopped, a robot ringed by
    /// four stopped ones (no way out: cut off), a stopped robot in the middle of a 2.5 m gap
    /// (a 5 cm lane for centres on either side: not cut off) and of a 2.2 m gap (closed: the
    /// robot behind it is cut off, the one already through is not).
    #[test]
    fn cut_off_counts_only_robots_with_no_free_path() {
        let field = (Vec2::new(0.0, 0.0), Vec2::new(20.0, 10.0));
        let (target, radius, r_s, r_so) = (Vec2::new(15.0, 5.0), 1.0, 0.8, 0.4);
        let count = |obstacles: &[Obstacle], stopped: &[Vec2], running: &[Vec2]| {
            cut_off(
                obstacles, field, stopped, running, target, radius, r_s, r_so,
            )
            .unwrap()
        };
        let me = Vec2::new(4.0, 5.0);
        assert_eq!(count(&[], &[], &[me]), 0);
        let ring: Vec<Vec2> = [(0.8, 0.0), (0.0, 0.8), (-0.8, 0.0), (0.0, -0.8)]
            .iter()
            .map(|&(x, y)| me + Vec2::new(x, y))
            .collect();
        assert_eq!(count(&[], &ring, &[me, Vec2::new(10.0, 2.0)]), 1);
        // Walls across the field and beyond the searched margin, with a gap round y = 5.
        let wall = |gap: f64| {
            vec![
                Obstacle::Rect {
                    min: Vec2::new(7.5, -5.0),
                    max: Vec2::new(8.5, 5.0 - gap / 2.0),
                },
                Obstacle::Rect {
                    min: Vec2::new(7.5, 5.0 + gap / 2.0),
                    max: Vec2::new(8.5, 15.0),
                },
            ]
        };
        let leader = [Vec2::new(8.0, 5.0)];
        let through = Vec2::new(12.0, 5.0);
        assert_eq!(count(&wall(2.5), &leader, &[me, through]), 0);
        assert_eq!(count(&wall(2.2), &leader, &[me, through]), 1);
        assert_eq!(count(&wall(2.2), &[], &[me, through]), 0);
    }

    /// The chord searches' distance queries give `distance_lower_bound` and `nearest().distance`
    /// bit for bit: points inside, on and around every kind of shape (rectangles take the
    /// shortcut outside), on a grid that hits the boundaries exactly.
    #[test]
    fn near_queries_match_the_obstacle_bit_for_bit() {
        let shapes = [
            Obstacle::Rect {
                min: Vec2::new(7.5, 0.0),
                max: Vec2::new(8.5, 6.75),
            },
            Obstacle::Rect {
                min: Vec2::new(-0.3, 1.1),
                max: Vec2::new(0.7, 1.3),
            },
            Obstacle::Circle {
                center: Vec2::new(1.0, -2.0),
                radius: 0.75,
            },
            Obstacle::Segment {
                a: Vec2::new(-1.0, 0.5),
                b: Vec2::new(2.0, 3.0),
            },
            // Field walls: vertical and horizontal, on the grid's lines.
            Obstacle::Segment {
                a: Vec2::new(4.0, 0.0),
                b: Vec2::new(4.0, 10.0),
            },
            Obstacle::Segment {
                a: Vec2::new(15.3, 1.0),
                b: Vec2::new(-2.0, 1.0),
            },
            Obstacle::Polygon {
                vertices: vec![
                    Vec2::new(0.0, 0.0),
                    Vec2::new(2.0, 0.5),
                    Vec2::new(0.5, 2.0),
                ],
            },
        ];
        let mut rect_outside = 0;
        for o in shapes {
            let o = o.validated().unwrap();
            let near = Near::new(&o);
            for i in -60..=60 {
                for j in -60..=60 {
                    let x = Vec2::new(i as f64 * 0.1 + 4.0, j as f64 * 0.125 + 1.0);
                    let lb = near.lower_bound(x);
                    assert_eq!(
                        lb.to_bits(),
                        o.distance_lower_bound(x).to_bits(),
                        "{o:?} {x:?}"
                    );
                    let d = near.distance(x, lb);
                    assert_eq!(d.to_bits(), o.nearest(x).distance.to_bits(), "{o:?} {x:?}");
                    rect_outside += usize::from(near.shape == Shape::Rect && lb > 0.0);
                }
            }
        }
        assert!(rect_outside > 10_000);
    }
}
