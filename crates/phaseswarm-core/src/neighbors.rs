//! Neighbour search: a uniform grid rebuilt every step (robots) and a frozen grid index
//! (obstacles), with brute force as the reference they are tested against.
//!
//! The robot grid is a counting sort of robots by cell (cell side ≥ the query radius), so every
//! robot within the radius of a point lies in the 3 × 3 block of cells around it. Rebuilding costs
//! O(N) and allocates nothing once the buffers have grown.

use crate::geometry::Vec2;
use crate::obstacles::Obstacle;

/// Swarms this large have their grid rebuilt on the thread pool ([`NeighborGrid::rebuild_on`]).
///
/// Measured with `phaseswarm bench` on 2 threads (quiet machine): the parallel passes lose
/// against the serial rebuild at 10,000–20,000 robots (sense 13–17 → 25–33 ns per robot-step),
/// break even at 50,000 and win a little at 100,000 (22–25 → 18–21 ns).
pub(crate) const PARALLEL_REBUILD_MIN: usize = 65_536;

/// Robots per parallel chunk of [`NeighborGrid::rebuild_on`].
const REBUILD_CHUNK: usize = 4096;

/// Uniform grid over robot positions.
///
/// Cells have side `min_cell` whatever the spread of the swarm. When the swarm's bounding box
/// holds at most about 4 cells per robot the cells are stored densely (a row of three cells is
/// one contiguous range); otherwise — a swarm with far-away outliers — a cell `(cx, cy)` is
/// hashed into one of `2^k ≥ 2N` buckets, so memory stays O(N) and a query stays cheap. Either
/// way a counting sort groups robots by slot; robots of other cells that share a hash bucket are
/// extra candidates, removed by the caller's distance test.
#[derive(Debug, Clone, Default)]
pub struct NeighborGrid {
    inv_cell: f64,
    /// Dense layout: lowest cell coordinates (in cell units), columns and rows; `None` when
    /// hashed.
    dense: Option<(f64, f64, usize, usize)>,
    /// Hash mask (buckets − 1) in the hashed layout.
    mask: usize,
    /// `slot_start[s]..slot_start[s + 1]` indexes `sorted` for slot `s`.
    slot_start: Vec<u32>,
    /// Robot indices grouped by slot (by index within a slot).
    sorted: Vec<u32>,
    /// The same groups, each sorted by position x ([`NeighborGrid::rows_by_x`]).
    by_x: Vec<u32>,
    /// Whether every position of the last rebuild was finite (else `rows_by_x` gives `None`).
    finite: bool,
    /// Slot of each robot.
    robot_slot: Vec<u32>,
}

impl NeighborGrid {
    /// An empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    #[inline]
    fn cell(&self, p: Vec2) -> (i64, i64) {
        (
            floor_i64(p.x * self.inv_cell),
            floor_i64(p.y * self.inv_cell),
        )
    }

    #[inline]
    fn hashed(&self, cx: i64, cy: i64) -> usize {
        let h = (cx as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (cy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        ((h ^ (h >> 29)) as usize) & self.mask
    }

    /// The dense cell (column, row) of a point, clamped to the box.
    #[inline]
    fn dense_cell(
        p: Vec2,
        inv_cell: f64,
        (x0, y0, cols, rows): (f64, f64, usize, usize),
    ) -> (usize, usize) {
        let c = ((p.x * inv_cell - x0).max(0.0) as usize).min(cols - 1);
        let r = ((p.y * inv_cell - y0).max(0.0) as usize).min(rows - 1);
        (c, r)
    }

    #[inline]
    fn slot_of(&self, p: Vec2) -> usize {
        match self.dense {
            Some(d) => {
                let (c, r) = Self::dense_cell(p, self.inv_cell, d);
                r * d.2 + c
            }
            None => {
                let (cx, cy) = self.cell(p);
                self.hashed(cx, cy)
            }
        }
    }

    /// Rebuild over `positions` with cells of side `min_cell` (the query radius, > 0).
    pub fn rebuild(&mut self, positions: &[Vec2], min_cell: f64) {
        self.rebuild_on(positions, min_cell, None);
    }

    /// [`NeighborGrid::rebuild`], with the per-robot passes (each robot's cell, for the bounding
    /// box and for its slot) on `pool` when there is one and the swarm has at least
    /// [`PARALLEL_REBUILD_MIN`] robots. The grid is the same for any pool: the bounding box is
    /// a min/max of integers (exact in any grouping) and every robot's slot is computed on its
    /// own; counting and scattering stay serial, in robot order (tested in
    /// `parallel_rebuild_is_the_serial_one`).
    pub(crate) fn rebuild_on(
        &mut self,
        positions: &[Vec2],
        min_cell: f64,
        pool: Option<&rayon::ThreadPool>,
    ) {
        let n = positions.len();
        assert!(n < u32::MAX as usize, "too many robots for the grid");
        // A hair above the radius, so rounding never puts two robots exactly r apart two cells
        // apart.
        self.inv_cell = 1.0 / (min_cell * (1.0 + 1e-9));
        let pool = pool.filter(|_| n >= PARALLEL_REBUILD_MIN);
        // The box of cells, and whether every position is finite (in the same pass).
        let empty = ((i64::MAX, i64::MAX), (i64::MIN, i64::MIN), true);
        let bounds = |ps: &[Vec2]| {
            let (mut lo, mut hi, mut finite) = empty;
            for p in ps {
                let (cx, cy) = self.cell(*p);
                lo = (lo.0.min(cx), lo.1.min(cy));
                hi = (hi.0.max(cx), hi.1.max(cy));
                finite &= p.x.is_finite() && p.y.is_finite();
            }
            (lo, hi, finite)
        };
        let (lo, hi, finite) = match pool {
            Some(pool) => {
                use rayon::prelude::*;
                pool.install(|| {
                    positions.par_chunks(REBUILD_CHUNK).map(bounds).reduce(
                        || empty,
                        |(alo, ahi, af), (blo, bhi, bf)| {
                            (
                                (alo.0.min(blo.0), alo.1.min(blo.1)),
                                (ahi.0.max(bhi.0), ahi.1.max(bhi.1)),
                                af && bf,
                            )
                        },
                    )
                })
            }
            None => bounds(positions),
        };
        let (cols, rows) = if n == 0 {
            (1, 1)
        } else {
            ((hi.0 - lo.0) as u64 + 1, (hi.1 - lo.1) as u64 + 1)
        };
        let slots = if cols.saturating_mul(rows) <= 4 * n as u64 + 16 {
            self.dense = Some((lo.0 as f64, lo.1 as f64, cols as usize, rows as usize));
            (cols * rows) as usize
        } else {
            self.dense = None;
            let buckets = (2 * n).next_power_of_two().max(16);
            self.mask = buckets - 1;
            buckets
        };
        self.slot_start.clear();
        self.slot_start.resize(slots + 1, 0);
        self.robot_slot.clear();
        match pool {
            Some(pool) => {
                use rayon::prelude::*;
                self.robot_slot.resize(n, 0);
                // The slots read only the geometry just set (copied, so the slots can be written).
                let geometry = NeighborGrid {
                    inv_cell: self.inv_cell,
                    dense: self.dense,
                    mask: self.mask,
                    ..NeighborGrid::default()
                };
                pool.install(|| {
                    self.robot_slot
                        .par_chunks_mut(REBUILD_CHUNK)
                        .zip(positions.par_chunks(REBUILD_CHUNK))
                        .for_each(|(out, ps)| {
                            for (o, p) in out.iter_mut().zip(ps) {
                                *o = geometry.slot_of(*p) as u32;
                            }
                        })
                });
                for &s in &self.robot_slot {
                    self.slot_start[s as usize + 1] += 1;
                }
            }
            None => {
                for p in positions {
                    let s = self.slot_of(*p) as u32;
                    self.robot_slot.push(s);
                    self.slot_start[s as usize + 1] += 1;
                }
            }
        }
        for s in 0..slots {
            self.slot_start[s + 1] += self.slot_start[s];
        }
        self.sorted.clear();
        self.sorted.resize(n, 0);
        // Scatter, using slot_start[s] as a cursor, then shift the starts back.
        for (i, &s) in self.robot_slot.iter().enumerate() {
            let cursor = &mut self.slot_start[s as usize];
            self.sorted[*cursor as usize] = i as u32;
            *cursor += 1;
        }
        for s in (1..=slots).rev() {
            self.slot_start[s] = self.slot_start[s - 1];
        }
        self.slot_start[0] = 0;
        self.by_x.clear();
        self.by_x.extend_from_slice(&self.sorted);
        self.finite = finite;
        if self.dense.is_some() && self.finite {
            let cells = &mut self.by_x[..];
            let starts = &self.slot_start[..];
            match pool {
                Some(pool) => {
                    pool.install(|| sort_cells(starts, (0, slots), cells, 0, positions, true))
                }
                None => sort_cells(starts, (0, slots), cells, 0, positions, false),
            }
        }
    }

    /// The robots of [`NeighborGrid::for_each_candidate`] for `x` as up to three runs (one per
    /// row of the 3 × 3 block; empty runs for rows outside the box), each non-decreasing in
    /// position x: a row's cells are adjacent columns, and a robot's column never
    /// decreases with its x. `None` in the hashed layout, for an empty grid, a grid over a
    /// position that is not finite, or a query the candidate walk would leave without
    /// candidates. The runs hold exactly the robots the walk gives, in another order.
    #[inline]
    pub(crate) fn rows_by_x(&self, x: Vec2) -> Option<[&[u32]; 3]> {
        if self.slot_start.len() < 2 || !self.finite {
            return None;
        }
        let d @ (x0, y0, cols, rows) = self.dense?;
        let fx = x.x * self.inv_cell - x0;
        let fy = x.y * self.inv_cell - y0;
        if !(fx >= -1.0 && fy >= -1.0 && fx < cols as f64 + 1.0 && fy < rows as f64 + 1.0) {
            return None;
        }
        let (cx, cy) = Self::dense_cell(x, self.inv_cell, d);
        let (lx, hx) = (cx.saturating_sub(1), (cx + 1).min(cols - 1));
        let (ly, hy) = (cy.saturating_sub(1), (cy + 1).min(rows - 1));
        let mut out: [&[u32]; 3] = [&[], &[], &[]];
        for (k, r) in (ly..=hy).enumerate() {
            let base = r * cols;
            let (a, b) = (
                self.slot_start[base + lx] as usize,
                self.slot_start[base + hx + 1] as usize,
            );
            out[k] = &self.by_x[a..b];
        }
        Some(out)
    }

    /// Call `f` with every robot in the 3 × 3 cells around `x` (and any robot sharing their
    /// hash buckets): a superset of the robots within the cell side of `x`, each once.
    #[inline(always)]
    pub(crate) fn for_each_candidate(&self, x: Vec2, mut f: impl FnMut(usize)) {
        if self.slot_start.len() < 2 {
            return;
        }
        match self.dense {
            Some(d @ (x0, y0, cols, rows)) => {
                // Robots sit inside the box; clamp the 3 × 3 block to it (a query far outside
                // the box touches only edge cells, whose robots the distance test removes).
                let fx = x.x * self.inv_cell - x0;
                let fy = x.y * self.inv_cell - y0;
                if !(fx >= -1.0 && fy >= -1.0 && fx < cols as f64 + 1.0 && fy < rows as f64 + 1.0) {
                    return;
                }
                let (cx, cy) = Self::dense_cell(x, self.inv_cell, d);
                let (lx, hx) = (cx.saturating_sub(1), (cx + 1).min(cols - 1));
                let (ly, hy) = (cy.saturating_sub(1), (cy + 1).min(rows - 1));
                for r in ly..=hy {
                    let base = r * cols;
                    let (a, b) = (
                        self.slot_start[base + lx] as usize,
                        self.slot_start[base + hx + 1] as usize,
                    );
                    for &j in &self.sorted[a..b] {
                        f(j as usize);
                    }
                }
            }
            None => {
                let (cx, cy) = self.cell(x);
                let mut seen = [usize::MAX; 9];
                let mut count = 0;
                for dy in -1..=1i64 {
                    for dx in -1..=1i64 {
                        let b = self.hashed(cx.saturating_add(dx), cy.saturating_add(dy));
                        if seen[..count].contains(&b) {
                            continue;
                        }
                        seen[count] = b;
                        count += 1;
                        let (s, e) = (self.slot_start[b] as usize, self.slot_start[b + 1] as usize);
                        for &j in &self.sorted[s..e] {
                            f(j as usize);
                        }
                    }
                }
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
        4 * (self.slot_start.capacity()
            + self.sorted.capacity()
            + self.by_x.capacity()
            + self.robot_slot.capacity())
    }
}

/// Sort each cell of slots `lo..hi` by position x: `cells` holds their robots, from robot
/// `offset` of the grid's order on. `on_pool`: slot ranges of more than [`REBUILD_CHUNK`]
/// robots are halved and sorted in parallel (`rayon::join`, on the pool it is called in);
/// each cell is sorted on its own, so the result is the serial one.
fn sort_cells(
    starts: &[u32],
    (lo, hi): (usize, usize),
    cells: &mut [u32],
    offset: usize,
    positions: &[Vec2],
    on_pool: bool,
) {
    if on_pool && cells.len() > REBUILD_CHUNK && hi - lo >= 2 {
        let mid = lo + (hi - lo) / 2;
        let cut = starts[mid] as usize - offset;
        let (left, right) = cells.split_at_mut(cut);
        rayon::join(
            || sort_cells(starts, (lo, mid), left, offset, positions, true),
            || sort_cells(starts, (mid, hi), right, offset + cut, positions, true),
        );
        return;
    }
    for s in lo..hi {
        let (a, b) = (starts[s] as usize - offset, starts[s + 1] as usize - offset);
        let cell = &mut cells[a..b];
        if cell.len() > 32 {
            cell.sort_unstable_by(|&p, &q| {
                positions[p as usize].x.total_cmp(&positions[q as usize].x)
            });
            continue;
        }
        // A few robots: an insertion sort on `<` (finite values; −0 and +0 are one x to the
        // merge, in either order).
        for k in 1..cell.len() {
            let item = cell[k];
            let x = positions[item as usize].x;
            let mut m = k;
            while m > 0 && x < positions[cell[m - 1] as usize].x {
                cell[m] = cell[m - 1];
                m -= 1;
            }
            cell[m] = item;
        }
    }
}

/// `⌊v⌋` as an integer, without a libm call; `as` saturates (and maps NaN to 0), so any
/// position has a cell. Below `i64::MIN` the saturated value already compares above `v`: the
/// step down saturates too (a fuzz finding: a 10⁹⁵ m jitter overflowed here in a debug build).
#[inline]
fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    if (t as f64) > v {
        t.saturating_sub(1)
    } else {
        t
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
pub(crate) fn first_pair_closer_than(positions: &[Vec2], r: f64) -> Option<(usize, usize, f64)> {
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
pub(crate) struct ObstacleIndex {
    origin: Vec2,
    inv_cell: f64,
    cols: usize,
    /// `(cols, rows)` as floats.
    limit: Vec2,
    /// `ids[a..b]` of each cell, row by row.
    cells: Vec<(u32, u32)>,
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
                limit: Vec2::new(1.0, 1.0),
                cells: vec![(0, 0)],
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
        let mut cells = Vec::with_capacity(lists.len());
        let mut ids = Vec::new();
        for l in &lists {
            let a = ids.len() as u32;
            ids.extend_from_slice(l);
            cells.push((a, ids.len() as u32));
        }
        ObstacleIndex {
            origin: lo,
            inv_cell,
            cols,
            limit: Vec2::new(cols as f64, rows as f64),
            cells,
            ids,
        }
    }

    /// Obstacle indices that may be within the radius of `x`, in obstacle order.
    #[inline]
    pub fn candidates(&self, x: Vec2) -> &[u32] {
        let fx = (x.x - self.origin.x) * self.inv_cell;
        let fy = (x.y - self.origin.y) * self.inv_cell;
        // Inside the grid (false for NaN). `cols` and `rows` are exact as floats (the grid has
        // at most about a million cells), so for `0 ≤ f < cols` the truncated column is below
        // `cols`; it fits a `u32`, whose conversion is cheaper than a `usize` one.
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.limit.x && fy < self.limit.y) {
            return &[];
        }
        let c = fy as u32 as usize * self.cols + fx as u32 as usize;
        let (a, b) = self.cells[c];
        &self.ids[a as usize..b as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_saturates_at_both_ends() {
        assert_eq!(floor_i64(-2.5), -3);
        assert_eq!(floor_i64(2.5), 2);
        assert_eq!(floor_i64(-3.0), -3);
        assert_eq!(floor_i64(f64::NAN), 0);
        assert_eq!(floor_i64(-1e95), i64::MIN);
        assert_eq!(floor_i64(f64::NEG_INFINITY), i64::MIN);
        assert_eq!(floor_i64(1e95), i64::MAX);
    }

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

    /// The grid rebuilt on a pool (2 or 3 threads) is the serial one, buffer for buffer, dense
    /// and hashed (a far outlier), at sizes around the chunk and threshold sizes.
    /// `rows_by_x` gives the robots of `for_each_candidate`, each once, in runs whose x never
    /// decreases (shared x, −0 and +0 included); `None` once a position is NaN.
    #[test]
    fn rows_by_x_are_the_candidates_sorted() {
        let mut st = 5u64;
        for trial in 0..40 {
            let n = 50 + trial * 13;
            let mut pos: Vec<Vec2> = (0..n)
                .map(|k| {
                    if trial % 2 == 0 {
                        Vec2::new(lcg(&mut st) * 8.0, lcg(&mut st) * 5.0)
                    } else {
                        Vec2::new(0.25 * (k % 9) as f64, 0.5 * (k / 9) as f64)
                    }
                })
                .collect();
            pos[1] = Vec2::new(-0.0, 1.0);
            pos[2] = Vec2::new(0.0, 1.1);
            let mut grid = NeighborGrid::new();
            grid.rebuild(&pos, 1.0);
            for &q in pos.iter().take(30) {
                let mut want = vec![];
                grid.for_each_candidate(q, |j| want.push(j as u32));
                let rows = grid.rows_by_x(q).expect("a dense, finite grid");
                let mut got = vec![];
                for run in rows {
                    assert!(
                        run.windows(2)
                            .all(|w| pos[w[0] as usize].x <= pos[w[1] as usize].x)
                    );
                    got.extend_from_slice(run);
                }
                want.sort_unstable();
                got.sort_unstable();
                assert_eq!(want, got, "trial {trial}");
            }
            pos[3].y = f64::NAN;
            grid.rebuild(&pos, 1.0);
            assert!(grid.rows_by_x(pos[0]).is_none());
        }
    }

    #[test]
    fn parallel_rebuild_is_the_serial_one() {
        let pools: Vec<rayon::ThreadPool> = [2, 3]
            .map(|t| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .unwrap()
            })
            .into();
        let mut st = 5u64;
        // (robots, side of the square they are spread over, an outlier, a NaN position):
        // about 8 robots per cell, about 800 (cells sorted by `sort_unstable_by`), hashed.
        for (n, side, outlier, nan) in [
            (PARALLEL_REBUILD_MIN, 150.0, false, false),
            (PARALLEL_REBUILD_MIN + 11_809, 150.0, false, false),
            (PARALLEL_REBUILD_MIN + 11_809, 15.0, false, false),
            (PARALLEL_REBUILD_MIN + 11_809, 150.0, true, false),
            (PARALLEL_REBUILD_MIN + 11_809, 150.0, false, true),
        ] {
            let mut pos: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(lcg(&mut st) * side - 20.0, lcg(&mut st) * side))
                .collect();
            if outlier {
                pos[7] = Vec2::new(-3e9, 1e9);
            }
            if nan {
                pos[n - 3].x = f64::NAN;
            }
            let mut serial = NeighborGrid::new();
            serial.rebuild(&pos, 1.5);
            assert_eq!(serial.dense.is_none(), outlier);
            assert_eq!(serial.finite, !nan);
            for pool in &pools {
                let mut par = NeighborGrid::new();
                par.rebuild_on(&pos, 1.5, Some(pool));
                assert_eq!(par.inv_cell.to_bits(), serial.inv_cell.to_bits());
                assert_eq!(par.dense, serial.dense);
                assert_eq!(par.mask, serial.mask);
                assert_eq!(par.slot_start, serial.slot_start, "n = {n}");
                assert_eq!(par.sorted, serial.sorted, "n = {n}");
                assert_eq!(par.robot_slot, serial.robot_slot, "n = {n}");
                assert_eq!(par.by_x, serial.by_x, "n = {n}");
                assert_eq!(par.finite, serial.finite, "n = {n}");
            }
        }
    }

    /// Regression (review): one far-away robot used to inflate the grid's cells and make
    /// queries O(N). Candidates per query must stay small whatever the outlier's distance.
    #[test]
    fn an_outlier_does_not_inflate_the_candidates() {
        let mut pos: Vec<Vec2> = (0..10_000)
            .map(|k| Vec2::new((k % 100) as f64, (k / 100) as f64))
            .collect();
        pos.push(Vec2::new(1e12, -1e12));
        let mut grid = NeighborGrid::new();
        grid.rebuild(&pos, 1.5);
        let mut worst = 0;
        for x in pos.iter().step_by(97) {
            let mut c = 0;
            grid.for_each_candidate(*x, |_| c += 1);
            worst = worst.max(c);
        }
        assert!(worst <= 40, "{worst} candidates for one query");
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

    /// `candidates` (bounds tested on the floats, then `u32` conversions) gives the cell of
    /// the plain reading — truncate to `usize`, reject outside `cols × rows` — everywhere,
    /// including cell edges, the grid's edges, NaN and infinities.
    #[test]
    fn obstacle_cell_lookup_is_the_plain_one() {
        let obstacles = vec![
            Obstacle::Rect {
                min: Vec2::new(7.5, 0.0),
                max: Vec2::new(8.5, 6.75),
            },
            Obstacle::Circle {
                center: Vec2::new(-3.0, 12.0),
                radius: 1.0,
            },
        ];
        let index = ObstacleIndex::new(&obstacles, 1.5);
        let (cols, rows) = (index.cols, index.limit.y as usize);
        assert_eq!(index.cells.len(), cols * rows);
        let plain = |x: Vec2| -> &[u32] {
            let fx = (x.x - index.origin.x) * index.inv_cell;
            let fy = (x.y - index.origin.y) * index.inv_cell;
            if !(fx >= 0.0 && fy >= 0.0) {
                return &[];
            }
            let (cx, cy) = (fx as usize, fy as usize);
            if cx >= cols || cy >= rows {
                return &[];
            }
            let (a, b) = index.cells[cy * cols + cx];
            &index.ids[a as usize..b as usize]
        };
        let mut coords = vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1e300, 1e300];
        for k in -2..=(cols.max(rows) as i32 + 2) {
            let edge = k as f64 * 1.5;
            for d in [-1e-12, 0.0, 1e-12] {
                coords.push(index.origin.x + edge + d);
                coords.push(index.origin.y + edge + d);
            }
        }
        let mut st = 5u64;
        coords.extend((0..200).map(|_| lcg(&mut st) * 30.0 - 8.0));
        for &x in &coords {
            for &y in &coords {
                let p = Vec2::new(x, y);
                assert_eq!(index.candidates(p), plain(p), "at {p:?}");
            }
        }
        assert!(ObstacleIndex::default().candidates(Vec2::ZERO).is_empty());
    }
}
