//! The scans and the grid path against the brute-force `observe`, bit for bit.

use super::*;
use crate::neighbors::NeighborGrid;
use crate::pair::PairModel;

fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// The table marks robot `order[r]` visible from `i` exactly when `push_neighbor` would
/// take it (`j ≠ i`, not `‖x_j − x_i‖² > r_v²`), for one word and several, sorted and
/// unsorted scan orders, robots exactly r_v apart and a NaN position.
#[test]
fn scan_table_is_the_pairwise_test() {
    let mut st = 3u64;
    for (n, sorted, nan) in [
        (40, true, false),
        (40, false, false),
        (64, true, true),
        (65, true, false),
        (150, false, true),
    ] {
        let mut pos: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(lcg(&mut st) * 5.0, lcg(&mut st) * 3.0))
            .collect();
        pos[1] = pos[0] + Vec2::new(1.5, 0.0);
        pos[2] = pos[0] + Vec2::new(0.0, -1.5);
        if nan {
            pos[3].x = f64::NAN;
        }
        let mut order: Vec<u32> = (0..n as u32).collect();
        if sorted {
            order.sort_by(|&a, &b| pos[a as usize].x.total_cmp(&pos[b as usize].x));
        } else {
            order.reverse();
        }
        let mut table = ScanTable::default();
        table.rebuild(&pos, &order, 1.5);
        for i in 0..n {
            for (r, &j) in order.iter().enumerate() {
                let j = j as usize;
                let far = (pos[j] - pos[i]).norm_sq() > 2.25;
                let expect = j != i && !far;
                let bit = table.visible[i * table.words + r / 64] >> (r % 64) & 1 == 1;
                assert_eq!(bit, expect, "n {n}, sorted {sorted}: {i} sees {j}?");
            }
        }
    }
}

/// A snapshot of these robots with the leader heading (0.6, 0.8).
fn test_world<'a>(
    pos: &'a [Vec2],
    vel: &'a [Vec2],
    phases: &'a [f64],
    leader: usize,
    obstacles: &'a [Obstacle],
) -> Snapshot<'a> {
    Snapshot {
        positions: pos,
        velocities: vel,
        phases,
        leader,
        leader_heading: Vec2::new(0.6, 0.8),
        obstacles,
    }
}

/// `a` and `b` bit for bit (`==` would take −0 for +0 and never a NaN for itself); `Debug`
/// prints every float exactly (shortest round trip, the sign of zero).
fn assert_same(a: &Observation, b: &Observation, what: &str) {
    assert_eq!(format!("{a:?}"), format!("{b:?}"), "{what}");
}

/// Every robot of `world` sensed by `observe_scan_fast`, `observe_scan` and the general
/// path alone (`scan_sorting`) from a table for `order`, and read from a table built by
/// `rebuild_observing` when it has the robot's observation, each compared with the
/// brute-force `observe` bit for bit; `observe_scan`'s list must name each neighbour with
/// its robot; the observing table must mark the same pairs and report the smallest
/// `‖x_ij‖²` and obstacle distance of all observations. Returns how many robots the fast
/// path served; asserts that the observing table built exactly those.
fn check_scans(world: &Snapshot<'_>, order: &[u32], sensor: &SensorModel, what: &str) -> usize {
    let index = ObstacleIndex::new(world.obstacles, sensor.visible_range);
    let mut table = ScanTable::default();
    table.rebuild(world.positions, order, sensor.visible_range);
    assert_eq!(table.sensed_minima(), None, "{what}");
    let mut observing = ScanTable::default();
    let model = PairModel::new(&crate::params::ModelParams::default());
    // Twice: the second rebuild reuses the buffers of the first; the first without the
    // pairs' terms, the second with them (the observations are the same).
    for pairs in [None, Some((&model, Numerics::Exact))] {
        observing.rebuild_observing(world, order, sensor, &index, pairs);
    }
    assert_eq!(observing.visible, table.visible, "{what}: the pairs marked");
    let (mut want, mut got, mut cand) = (Observation::default(), Observation::default(), vec![]);
    let mut fast = 0;
    let (mut built, mut pair_sq, mut clearance) = (0, f64::INFINITY, f64::INFINITY);
    let finite = world.positions.iter().all(|p| p.is_finite());
    for i in 0..world.positions.len() {
        if finite {
            sensor.observe(world, i, &mut want);
        } else {
            // `observe`'s insertion sort and the sort by (key, index) may order NaN apart
            // (a NaN state ends a run before it is sensed): the general path is the
            // reference, as before the fast path.
            want.clear();
            sensor.scan_sorting(world, i, order, table.row(i), &mut cand, &mut want);
            sensor.push_obstacles(world, world.positions[i], &index, &mut want);
        }
        sensor.observe_scan_fast(world, i, &table, &index, &mut cand, &mut got);
        assert_same(
            &want,
            &got,
            &format!("{what}: robot {i}, observe_scan_fast"),
        );
        for nb in &got.neighbors {
            pair_sq = pair_sq.min(nb.rel_position.norm_sq());
        }
        for o in &got.obstacles {
            clearance = clearance.min(o.distance);
        }
        if let Some(o) = observing.observation(i) {
            assert_same(&want, o, &format!("{what}: robot {i}, rebuild_observing"));
            // Each record's terms, computed once per pair, are the record's own (up to
            // the sign of a zero coordinate, which `==` ignores; NaN for robots at one
            // point).
            let terms = observing.pair_terms(i).expect("terms with the observation");
            assert_eq!(terms.len(), o.neighbors.len(), "{what}: robot {i}");
            for (t, nb) in terms.iter().zip(&o.neighbors) {
                let own = PairTerms::of(nb, &model, f64::exp);
                let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
                let ok = same(t.r, own.r)
                    && same(t.inv_r, own.inv_r)
                    && same(t.n.x, own.n.x)
                    && same(t.n.y, own.n.y)
                    && same(t.spacing.x, own.spacing.x)
                    && same(t.spacing.y, own.spacing.y)
                    && same(t.budget, own.budget);
                assert!(ok, "{what}: robot {i}: {t:?} vs {own:?}");
            }
            built += 1;
        }
        sensor.observe_scan(world, i, order, &table, &index, &mut cand, &mut got);
        assert_same(&want, &got, &format!("{what}: robot {i}, observe_scan"));
        assert_eq!(cand.len(), got.neighbors.len(), "{what}: robot {i}");
        let (xi, vi) = (world.positions[i], world.velocities[i]);
        let same =
            |a: Vec2, b: Vec2| (a.x.to_bits(), a.y.to_bits()) == (b.x.to_bits(), b.y.to_bits());
        for (&(rel, j), nb) in cand.iter().zip(&got.neighbors) {
            let j = j as usize;
            assert!(j != i && same(rel, nb.rel_position), "{what}: robot {i}");
            assert!(same(world.positions[j] - xi, rel), "{what}: {i} lists {j}");
            assert!(
                same(world.velocities[j] - vi, nb.rel_velocity),
                "{what}: {i}, {j}"
            );
        }
        let mut listed: Vec<u32> = cand.iter().map(|c| c.1).collect();
        listed.sort_unstable();
        listed.dedup();
        assert_eq!(
            listed.len(),
            cand.len(),
            "{what}: robot {i} lists a robot twice"
        );
        got.clear();
        sensor.scan_sorting(world, i, order, table.row(i), &mut cand, &mut got);
        sensor.push_obstacles(world, world.positions[i], &index, &mut got);
        assert_same(&want, &got, &format!("{what}: robot {i}, general path"));
        got.clear();
        fast += usize::from(sensor.scan_table(world, i, &table, &mut cand, &mut got));
    }
    assert_eq!(built, fast, "{what}: observations built");
    let (p, c) = observing.sensed_minima().expect("an observing table");
    assert_eq!(
        (p.to_bits(), c.to_bits()),
        (pair_sq.to_bits(), clearance.to_bits()),
        "{what}: minima"
    );
    fast
}

/// A scan order sorted by x as the simulation keeps it (`<`: ties, −0 and +0, and NaN
/// in any order): here ties keep the robot order, or the reverse one.
fn by_x(pos: &[Vec2], reverse_ties: bool) -> Vec<u32> {
    let mut order: Vec<u32> = (0..pos.len() as u32).collect();
    if reverse_ties {
        order.reverse();
    }
    // The simulation's insertion sort (`sim::stages::sort_by_x`, tested against this one).
    insertion_sort_by(&mut order, |a, b| pos[*a as usize].x < pos[*b as usize].x);
    order
}

/// The scans give exactly what the brute-force `observe` gives, for sorted and unsorted
/// scan orders, including robots that share an x coordinate, a relative position, or
/// everything but the phase (ordered by index, as the stable sort of `observe` orders
/// them), a NaN position, and obstacles.
#[test]
fn scans_match_brute_force_for_any_order() {
    let obstacles = [Obstacle::Rect {
        min: Vec2::new(2.0, 0.0),
        max: Vec2::new(2.5, 1.0),
    }];
    let sensor = SensorModel {
        visible_range: 1.5,
        phase_shift: Some(0.3),
        numerics: Numerics::Exact,
    };
    let mut st = 9u64;
    for trial in 0..300 {
        let n = 2 + trial % 47;
        let mut pos: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(lcg(&mut st) * 4.0, lcg(&mut st) * 3.0))
            .collect();
        let mut vel: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(lcg(&mut st) - 0.5, lcg(&mut st) - 0.5))
            .collect();
        let phases: Vec<f64> = (0..n).map(|_| lcg(&mut st) * 6.0).collect();
        if n > 4 && trial % 3 != 0 {
            pos[1].x = pos[0].x; // shared x
            pos[3] = pos[2]; // shared relative position, different velocity
            pos[4] = pos[2];
            vel[4] = vel[2]; // 2 and 4: identical but for the phase
        }
        if n > 6 && trial % 5 == 0 {
            pos[5].y = f64::NAN;
            pos[6].x = f64::NAN;
        }
        let world = test_world(&pos, &vel, &phases, trial % n, &obstacles);
        let order = match trial % 3 {
            0 => by_x(&pos, false),
            1 => by_x(&pos, true),
            _ => (0..n as u32).rev().collect(),
        };
        let fast = check_scans(&world, &order, &sensor, &format!("trial {trial}"));
        if trial % 3 == 0 && trial % 5 != 0 {
            // Distinct random positions sorted by x: every robot takes the fast path.
            assert_eq!(fast, n, "trial {trial}");
        }
    }
}

/// Ties in `x_ij.x` the fast path orders itself (by `x_ij.y`): robots mirrored about a
/// horizontal line (shared x, the lattice of the narrow passage), distinct x that round
/// to the same difference, and −0 against +0. Robots at one position go to the general
/// path.
#[test]
fn fast_path_orders_ties_in_x_by_y() {
    let sensor = SensorModel {
        visible_range: 1.5,
        phase_shift: Some(0.3),
        numerics: Numerics::default(),
    };
    let mut st = 11u64;
    // The narrow passage's hexagonal block, mirrored about y = 8: pairs share x.
    let mut lattice = Vec::new();
    for c in 0..4 {
        for r in 0..5 {
            let x = 1.4 + c as f64 * 0.866_025;
            let y = 6.0 + r as f64 + if c % 2 == 1 { 0.5 } else { 0.0 };
            lattice.push(Vec2::new(x, y));
        }
    }
    // x_i negative, x_j ≥ 0.5 and its successor: x_j − x_i ≥ 1 rounds them together
    // about half the time.
    let mut rounding = Vec::new();
    let mut ties = 0;
    while ties < 6 {
        let xi = -0.3 - lcg(&mut st) * 0.5;
        let xj = 0.5 + lcg(&mut st) * 0.4;
        let xk = xj.next_up();
        if xk - xi == xj - xi {
            ties += 1;
            let y = lcg(&mut st) * 4.0;
            rounding.push(Vec2::new(xi, y));
            // The successor lower in y: a tie the fast path must reorder.
            rounding.push(Vec2::new(xj, y + 0.3));
            rounding.push(Vec2::new(xk, y - 0.2));
        }
    }
    let zeros = vec![
        Vec2::new(0.0, 1.0),
        Vec2::new(-0.0, 0.5),
        Vec2::new(0.0, 0.0),
        Vec2::new(-0.0, 1.5),
        Vec2::new(0.7, 0.2),
    ];
    for (name, pos, all_fast) in [
        ("lattice", lattice.clone(), true),
        ("rounding", rounding, true),
        ("zeros", zeros, true),
        (
            "duplicate",
            {
                let mut p = lattice;
                p[7] = p[3];
                p
            },
            false,
        ),
    ] {
        let n = pos.len();
        let vel: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(lcg(&mut st) - 0.5, lcg(&mut st) - 0.5))
            .collect();
        let phases: Vec<f64> = (0..n).map(|_| lcg(&mut st) * 6.0).collect();
        for leader in [0, n / 2] {
            let w = Snapshot {
                positions: &pos,
                velocities: &vel,
                phases: &phases,
                leader,
                leader_heading: Vec2::new(0.6, 0.8),
                obstacles: &[],
            };
            for reverse in [false, true] {
                let order = by_x(&pos, reverse);
                let what = format!("{name}, leader {leader}, reverse {reverse}");
                let fast = check_scans(&w, &order, &sensor, &what);
                if all_fast {
                    assert_eq!(fast, n, "{what}");
                } else {
                    assert!(fast < n, "{what}: the duplicate went the fast way");
                }
            }
        }
    }
}

/// `observe_indexed` on large swarms (the merged grid runs) gives exactly what the general
/// grid path (`grid_sorting`, the sorting path it replaced) gives, and what `observe`
/// gives when every position is finite: random swarms, lattices whose rows and columns
/// share x, coincident robots (also identical but for the phase), −0 and +0, robots
/// exactly r_v apart, a NaN position, and a far outlier (the hashed layout). Both
/// paths must be taken.
#[test]
fn indexed_merge_is_the_sorting_path() {
    let obstacles = [Obstacle::Rect {
        min: Vec2::new(2.0, 0.0),
        max: Vec2::new(2.5, 1.0),
    }];
    let mut st = 17u64;
    let (mut fast, mut general) = (0usize, 0usize);
    for trial in 0..120 {
        let n = BRUTE_FORCE_BELOW + 1 + (trial * 7) % 150;
        let sensor = SensorModel {
            visible_range: [1.5, 0.5, 1.0][trial % 3],
            phase_shift: if trial % 2 == 0 { Some(0.3) } else { None },
            numerics: Numerics::Exact,
        };
        let lattice = trial % 4 == 1;
        let mut pos: Vec<Vec2> = (0..n)
            .map(|k| {
                if lattice {
                    // Spacing 0.5 (exactly r_v apart at r_v = 0.5), mirrored about 0.
                    let (c, r) = ((k % 12) as f64 - 6.0, (k / 12) as f64 - 3.0);
                    Vec2::new(0.5 * c, 0.5 * r)
                } else {
                    Vec2::new(lcg(&mut st) * 6.0 - 1.0, lcg(&mut st) * 4.0 - 1.0)
                }
            })
            .collect();
        let mut vel: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(lcg(&mut st) - 0.5, lcg(&mut st) - 0.5))
            .collect();
        let phases: Vec<f64> = (0..n).map(|_| lcg(&mut st) * 6.0).collect();
        if trial % 3 != 0 {
            pos[1].x = pos[0].x; // shared x
            pos[7].y = pos[8].y; // shared y
        }
        if trial % 5 == 2 {
            pos[3] = pos[2]; // one relative position, different velocity
            pos[4] = pos[2];
            vel[4] = vel[2]; // 2 and 4: identical but for the phase
            pos[10] = Vec2::new(0.0, 0.0);
            pos[11] = Vec2::new(-0.0, 0.25);
            pos[12] = Vec2::new(0.0, -0.25);
        }
        if trial % 7 == 3 {
            pos[5].y = f64::NAN;
            pos[6].x = f64::NAN;
        }
        if trial % 11 == 4 {
            pos[9] = Vec2::new(1e6, -1e6); // the hashed layout
        }
        let world = test_world(&pos, &vel, &phases, trial % n, &obstacles);
        let index = ObstacleIndex::new(world.obstacles, sensor.visible_range);
        let mut grid = NeighborGrid::new();
        grid.rebuild(&pos, sensor.visible_range);
        let finite = pos.iter().all(|p| p.is_finite());
        let (mut want, mut got, mut brute) = (
            Observation::default(),
            Observation::default(),
            Observation::default(),
        );
        for (i, &xi) in pos.iter().enumerate() {
            let what = format!("trial {trial}, robot {i}");
            want.clear();
            sensor.grid_sorting(&world, i, &grid, &mut want);
            sensor.push_obstacles(&world, xi, &index, &mut want);
            sensor.observe_indexed(&world, i, &grid, &index, &mut got);
            assert_same(&want, &got, &what);
            if finite {
                sensor.observe(&world, i, &mut brute);
                assert_same(&brute, &got, &format!("{what}, observe"));
            }
            got.clear();
            if sensor.grid_in_order(&world, i, &grid, &mut got) {
                fast += 1;
            } else {
                general += 1;
            }
        }
    }
    assert!(
        fast > 1000 && general > 20,
        "fast {fast}, general {general}"
    );
}
