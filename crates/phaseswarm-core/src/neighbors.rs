//! Neighbour search: a uniform grid rebuilt every step (robots) and a frozen grid index
//! (obstacles), with brute force as the reference they are tested against.
//!
//! The robot grid is a counting sort of robots by cell (cell side ≥ the query radius), so every
//! robot within the radius of a point lies in the 3 × 3 block of cells around it. Rebuilding costs
//! O(N) and allocates nothing once the buffers have grown.

use crate::geometry::Vec2;
use crate::obstacles::Obstacle;

/// Uniform grid over robot positions.
#[derive(Debug, Clone, Default)]
pub struct NeighborGrid {
    origin: Vec2,
    inv_cell: f64,
    cols: usize,
    rows: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for cell `c`.
    cell_start: Vec<u32>,
    /// Robot indices grouped by cell.
    sorted: Vec<u32>,
    /// Cell of each robot.
    robot_cell: Vec<u32>,
}

impl NeighborGrid {
    /// An empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    /// Rebuild over `positions` with cells of side at least `min_cell` (the query radius).
    ///
    /// The cell side grows above `min_cell` only when the swarm is so spread out that the grid
    /// would have more than about 4 cells per robot. Non-finite positions go to cell 0.
    pub fn rebuild(&mut self, positions: &[Vec2], min_cell: f64) {
        let n = positions.len();
        assert!(n < u32::MAX as usize, "too many robots for the grid");
        let (mut lo, mut hi) = (
            Vec2::new(f64::INFINITY, f64::INFINITY),
            Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in positions.iter().filter(|p| p.is_finite()) {
            lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        if !lo.is_finite() {
            (lo, hi) = (Vec2::ZERO, Vec2::ZERO);
        }
        let (w, h) = (hi.x - lo.x, hi.y - lo.y);
        let max_cells = 4.0 * n as f64 + 16.0;
        let mut cell = min_cell;
        if (w / cell + 1.0) * (h / cell + 1.0) > max_cells {
            cell = cell.max(((w + cell) * (h + cell) / max_cells).sqrt());
            while (w / cell + 1.0) * (h / cell + 1.0) > max_cells {
                cell *= 1.25;
            }
        }
        self.origin = lo;
        self.inv_cell = 1.0 / cell;
        self.cols = (w * self.inv_cell) as usize + 1;
        self.rows = (h * self.inv_cell) as usize + 1;
        let cells = self.cols * self.rows;
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        self.robot_cell.clear();
        for p in positions {
            let c = self.cell_of(*p).unwrap_or(0) as u32;
            self.robot_cell.push(c);
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        self.sorted.resize(n, 0);
        // Scatter, using cell_start[c] as a cursor, then shift the starts back.
        for (i, &c) in self.robot_cell.iter().enumerate() {
            let slot = &mut self.cell_start[c as usize];
            self.sorted[*slot as usize] = i as u32;
            *slot += 1;
        }
        for c in (1..=cells).rev() {
            self.cell_start[c] = self.cell_start[c - 1];
        }
        self.cell_start[0] = 0;
    }

    #[inline]
    fn cell_coords(&self, p: Vec2) -> Option<(usize, usize)> {
        if !p.is_finite() {
            return None;
        }
        let cx = ((p.x - self.origin.x) * self.inv_cell).max(0.0) as usize;
        let cy = ((p.y - self.origin.y) * self.inv_cell).max(0.0) as usize;
        Some((cx.min(self.cols - 1), cy.min(self.rows - 1)))
    }

    #[inline]
    fn cell_of(&self, p: Vec2) -> Option<usize> {
        self.cell_coords(p).map(|(cx, cy)| cy * self.cols + cx)
    }

    /// Call `f` with every robot in the 3 × 3 cells around `x`: a superset of the robots within
    /// the grid's cell side of `x` (in cell order, not index order).
    #[inline]
    pub fn for_each_candidate(&self, x: Vec2, mut f: impl FnMut(usize)) {
        let Some((cx, cy)) = self.cell_coords(x) else {
            return;
        };
        let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(self.cols - 1));
        let (y0, y1) = (cy.saturating_sub(1), (cy + 1).min(self.rows - 1));
        for row in y0..=y1 {
            let base = row * self.cols;
            let (a, b) = (
                self.cell_start[base + x0] as usize,
                self.cell_start[base + x1 + 1] as usize,
            );
            for &j in &self.sorted[a..b] {
                f(j as usize);
            }
        }
    }

    /// Robots `j ≠ i` with `‖x_j − x_i‖ ≤ r` (r at most the cell side), sorted by index.
    pub fn within(&self, positions: &[Vec2], i: usize, r: f64, out: &mut Vec<usize>) {
        out.clear();
        let xi = positions[i];
        self.for_each_candidate(xi, |j| {
            if j != i && (positions[j] - xi).norm_sq() <= r * r {
                out.push(j);
            }
        });
        out.sort_unstable();
    }

    /// Heap bytes held by the grid's buffers.
    pub fn heap_bytes(&self) -> usize {
        4 * (self.cell_start.capacity() + self.sorted.capacity() + self.robot_cell.capacity())
    }
}

/// Reference: robots `j ≠ i` with `‖x_j − x_i‖ ≤ r`, by brute force, sorted by index.
pub fn brute_force_within(positions: &[Vec2], i: usize, r: f64, out: &mut Vec<usize>) {
    out.clear();
    let xi = positions[i];
    out.extend((0..positions.len()).filter(|&j| j != i && (positions[j] - xi).norm_sq() <= r * r));
}

/// The first pair `(i, j)`, `i < j`, in lexicographic order, closer than `r`, with its distance:
/// the pair a brute-force double loop would report, found in O(N) with a grid.
pub fn first_pair_closer_than(positions: &[Vec2], r: f64) -> Option<(usize, usize, f64)> {
    if positions.len() < 2 || r <= 0.0 {
        return None;
    }
    let mut grid = NeighborGrid::new();
    grid.rebuild(positions, r);
    let mut best: Option<(usize, usize, f64)> = None;
    for (i, xi) in positions.iter().enumerate() {
        if best.is_some_and(|b| b.0 < i) {
            break;
        }
        grid.for_each_candidate(*xi, |j| {
            if j > i {
                let d = positions[j].distance(*xi);
                if d < r && best.is_none_or(|b| (i, j) < (b.0, b.1)) {
                    best = Some((i, j, d));
                }
            }
        });
    }
    best
}

/// Obstacles indexed on a frozen grid: each cell lists (in obstacle order) the obstacles whose
/// bounding box, grown by the query radius, touches it. Outside the grid no obstacle is within
/// the radius.
#[derive(Debug, Clone, Default)]
pub struct ObstacleIndex {
    origin: Vec2,
    inv_cell: f64,
    cols: usize,
    rows: usize,
    cell_start: Vec<u32>,
    ids: Vec<u32>,
}

impl ObstacleIndex {
    /// Index `obstacles` for queries of radius `radius` (cells of side `radius`, enlarged if the
    /// grid would exceed about a million cells).
    pub fn new(obstacles: &[Obstacle], radius: f64) -> Self {
        if obstacles.is_empty() {
            return ObstacleIndex {
                inv_cell: 1.0,
                cols: 1,
                rows: 1,
                cell_start: vec![0, 0],
                ..Default::default()
            };
        }
        let grown: Vec<(Vec2, Vec2)> = obstacles
            .iter()
            .map(|o| {
                let (lo, hi) = o.bounds();
                (
                    lo - Vec2::new(radius, radius),
                    hi + Vec2::new(radius, radius),
                )
            })
            .collect();
        let mut lo = grown[0].0;
        let mut hi = grown[0].1;
        for (a, b) in &grown {
            lo = Vec2::new(lo.x.min(a.x), lo.y.min(a.y));
            hi = Vec2::new(hi.x.max(b.x), hi.y.max(b.y));
        }
        let mut cell = radius;
        while ((hi.x - lo.x) / cell + 1.0) * ((hi.y - lo.y) / cell + 1.0) > 1.0e6 {
            cell *= 2.0;
        }
        let inv_cell = 1.0 / cell;
        let cols = ((hi.x - lo.x) * inv_cell) as usize + 1;
        let rows = ((hi.y - lo.y) * inv_cell) as usize + 1;
        let range = |a: Vec2, b: Vec2| {
            let c = |v: f64, o: f64, n: usize| (((v - o) * inv_cell).max(0.0) as usize).min(n - 1);
            (
                c(a.x, lo.x, cols),
                c(b.x, lo.x, cols),
                c(a.y, lo.y, rows),
                c(b.y, lo.y, rows),
            )
        };
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); cols * rows];
        for (k, (a, b)) in grown.iter().enumerate() {
            let (x0, x1, y0, y1) = range(*a, *b);
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    lists[cy * cols + cx].push(k as u32);
                }
            }
        }
        let mut cell_start = Vec::with_capacity(lists.len() + 1);
        let mut ids = Vec::new();
        cell_start.push(0);
        for l in &lists {
            ids.extend_from_slice(l);
            cell_start.push(ids.len() as u32);
        }
        ObstacleIndex {
            origin: lo,
            inv_cell,
            cols,
            rows,
            cell_start,
            ids,
        }
    }

    /// Obstacle indices that may be within the radius of `x`, in obstacle order.
    #[inline]
    pub fn candidates(&self, x: Vec2) -> &[u32] {
        let fx = (x.x - self.origin.x) * self.inv_cell;
        let fy = (x.y - self.origin.y) * self.inv_cell;
        if !(fx >= 0.0 && fy >= 0.0) {
            return &[];
        }
        let (cx, cy) = (fx as usize, fy as usize);
        if cx >= self.cols || cy >= self.rows {
            return &[];
        }
        let c = cy * self.cols + cx;
        &self.ids[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator for test positions.
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn grid_matches_brute_force_on_random_swarms() {
        let mut st = 42u64;
        for (n, side, r) in [
            (1usize, 1.0, 1.5),
            (50, 5.0, 1.5),
            (400, 20.0, 1.5),
            (300, 2000.0, 1.5),
            (200, 3.0, 0.7),
        ] {
            let pos: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(lcg(&mut st) * side - 3.0, lcg(&mut st) * side * 0.5))
                .collect();
            let mut grid = NeighborGrid::new();
            grid.rebuild(&pos, r);
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for i in 0..n {
                grid.within(&pos, i, r, &mut a);
                brute_force_within(&pos, i, r, &mut b);
                assert_eq!(a, b, "n={n} side={side} robot {i}");
            }
        }
    }

    #[test]
    fn first_close_pair_is_the_lexicographic_one() {
        let pos = [
            Vec2::new(0.0, 0.0),
            Vec2::new(5.0, 0.0),
            Vec2::new(5.5, 0.0),
            Vec2::new(0.3, 0.0),
        ];
        assert_eq!(
            first_pair_closer_than(&pos, 0.8).map(|p| (p.0, p.1)),
            Some((0, 3))
        );
        assert_eq!(first_pair_closer_than(&pos, 0.2), None);
    }

    #[test]
    fn obstacle_index_never_misses_an_obstacle_within_the_radius() {
        let obstacles = vec![
            Obstacle::Segment {
                a: Vec2::new(0.0, 0.0),
                b: Vec2::new(16.0, 0.0),
            },
            Obstacle::Rect {
                min: Vec2::new(7.5, 0.0),
                max: Vec2::new(8.5, 6.75),
            },
            Obstacle::Circle {
                center: Vec2::new(3.0, 12.0),
                radius: 1.0,
            },
        ];
        let index = ObstacleIndex::new(&obstacles, 1.5);
        let mut st = 7u64;
        for _ in 0..5000 {
            let x = Vec2::new(lcg(&mut st) * 24.0 - 4.0, lcg(&mut st) * 24.0 - 4.0);
            let cands = index.candidates(x);
            for (k, o) in obstacles.iter().enumerate() {
                if o.nearest(x).distance <= 1.5 {
                    assert!(cands.contains(&(k as u32)), "{x:?} misses obstacle {k}");
                }
            }
            assert!(cands.windows(2).all(|w| w[0] < w[1]));
        }
    }
}
