//! The measure stage: the swarm measures of the current state ([`Simulation::measure`]), with
//! failed robots left out as the failure model's presence says, folded into the metrics and
//! the diagnosis; and the obstacle clearance by brute force.

use super::Simulation;
use super::faults::FaultRuntime;
use crate::geometry::Vec2;
use crate::metrics;
use crate::record::SeriesRow;
use std::time::Instant;

/// Robots per chunk of [`Simulation::brute_force_clearance`] (fixed: the chunks must not depend
/// on the thread count).
const CLEARANCE_CHUNK: usize = 4096;

/// Swarms this large scan the obstacle clearance on the pool (when there is one). Since the
/// scan culls obstacles by blocks (about 50 instructions per robot at 100,000 robots), the
/// parallel scan loses at 10,000–20,000 robots on 2 threads (measure 7–10 → 13–14 ns per
/// robot-step, `phaseswarm bench`) and breaks even at 50,000–100,000.
const PARALLEL_CLEARANCE_MIN: usize = 65_536;

/// The smaller of two distances, ignoring NaN like `f64::min`, and `−0` before `+0`: unlike
/// `f64::min`, commutative and associative on every pair of values, so a minimum combined from
/// parts in any grouping or order is the same bits.
fn min_of(a: f64, b: f64) -> f64 {
    if a.is_nan() || b < a || (b == a && b.is_sign_negative()) {
        b
    } else {
        a
    }
}

impl Simulation {
    /// The swarm measures of the current state.
    ///
    /// After [`Simulation::decide`] on this state, the smallest pair distance and obstacle
    /// clearance come from what the robots sensed (exact whenever they are within r_v, since
    /// robots sense everything within r_v); otherwise they are computed by brute force.
    pub fn measure(&self) -> SeriesRow {
        self.measure_with_center().0
    }

    /// [`Simulation::measure`], and the swarm centre `metrics::center(positions)` when it was
    /// computed on the way (no robot can have failed): the measure stage needs it too, and a
    /// second pass over a large swarm is serial time.
    fn measure_with_center(&self) -> (SeriesRow, Option<Vec2>) {
        let n = self.state.positions.len();
        let r_v = self.config.scenario.params.visible_range;
        let sensed = self.work.sensed.filter(|s| s.step == self.state.step);
        if let Some(f) = self.faults.models.as_ref().filter(|f| f.has_failures()) {
            let row = self.measure_with_failures(
                f,
                sensed.map(|s| s.min_pair_sq),
                sensed.map(|s| s.min_clearance),
            );
            return (row, None);
        }
        let min_pair_distance = match sensed {
            Some(s) if s.min_pair_sq <= r_v * r_v => s.min_pair_sq.sqrt(),
            _ => metrics::min_pair_distance_grid(&self.state.positions),
        };
        let clearance = match sensed {
            Some(s) if s.min_clearance <= r_v => s.min_clearance,
            _ => self.brute_force_clearance(),
        };
        let leader = self.config.scenario.leader;
        let x_l = self.state.positions[leader];
        let r2 = self.config.scenario.params.visible_range.powi(2);
        // One pass over the swarm (it is serial: the sums must keep robot order); each sum is
        // its own accumulator, in robot order, so the bits are those of `Iterator::sum` and
        // `metrics::center`.
        let (mut speed_sum, mut position_sum, mut followers_ahead) = (-0.0, Vec2::ZERO, 0);
        for (j, (x, v)) in self
            .state
            .positions
            .iter()
            .zip(&self.state.velocities)
            .enumerate()
        {
            speed_sum += v.norm();
            position_sum += *x;
            let rel = *x - x_l;
            followers_ahead += usize::from(
                j != leader && rel.norm_sq() <= r2 && rel.dot(self.state.leader_heading) > 0.0,
            );
        }
        let center = position_sum / n as f64;
        let row = SeriesRow {
            t: self.time(),
            min_pair_distance,
            min_obstacle_clearance: clearance,
            center_distance: center.distance(self.config.scenario.target),
            mean_speed: speed_sum / n as f64,
            followers_ahead,
        };
        (row, Some(center))
    }

    /// The smallest robot-to-obstacle distance by a scan of every robot against every obstacle
    /// (skipping an obstacle whose bounding box is no nearer than the best so far).
    ///
    /// Large swarms far from every obstacle pay this every step, O(N·M), so the robots are
    /// scanned in fixed chunks of [`CLEARANCE_CHUNK`] (on the pool when there is one and the
    /// swarm has at least [`PARALLEL_CLEARANCE_MIN`] robots) and the
    /// chunks' minima combined by [`min_of`], which is commutative and associative: the result
    /// does not depend on the thread count or on the order chunks finish in. A swarm of at most
    /// one chunk is the one serial scan.
    fn brute_force_clearance(&self) -> f64 {
        let obstacles = &self.config.scenario.obstacles;
        let scan = |xs: &[Vec2]| brute_force_clearance(xs, obstacles);
        match &self.config.pool {
            Some(pool) if self.state.positions.len() >= PARALLEL_CLEARANCE_MIN => {
                use rayon::prelude::*;
                pool.install(|| {
                    self.state
                        .positions
                        .par_chunks(CLEARANCE_CHUNK)
                        .map(scan)
                        .reduce(|| f64::INFINITY, min_of)
                })
            }
            _ => self
                .state
                .positions
                .chunks(CLEARANCE_CHUNK)
                .map(scan)
                .fold(f64::INFINITY, min_of),
        }
    }

    /// [`Simulation::measure`] with failed robots (module docs of [`crate::faults::failures`]):
    /// pair distances and clearance over the robots present (stopped ones included), centre,
    /// speed and followers ahead over the running ones. `sensed`: the decide stage's minima
    /// (over what present robots sensed), if they are of this step.
    fn measure_with_failures(
        &self,
        f: &FaultRuntime,
        sensed_pair_sq: Option<f64>,
        sensed_clearance: Option<f64>,
    ) -> SeriesRow {
        let sim = self;
        let step = sim.state.step;
        let r_v = sim.config.scenario.params.visible_range;
        let present: Vec<Vec2> = (0..sim.state.positions.len())
            .filter(|&j| !f.vanished(j, step))
            .map(|j| sim.state.positions[j])
            .collect();
        let min_pair_distance = match sensed_pair_sq {
            Some(s) if s <= r_v * r_v => s.sqrt(),
            _ => metrics::min_pair_distance_grid(&present),
        };
        let clearance = match sensed_clearance {
            Some(c) if c <= r_v => c,
            _ => brute_force_clearance(&present, &sim.config.scenario.obstacles),
        };
        let run = f.running(step);
        let (running, _) = f.running_positions(step, &sim.state.positions);
        let speeds: Vec<f64> = (0..sim.state.positions.len())
            .filter(|&j| run(j))
            .map(|j| sim.state.velocities[j].norm())
            .collect();
        let acting = f.acting_leader();
        let x_l = sim.state.positions[acting];
        let heading = sim.state.leader_heading;
        let followers_ahead = if f.vanished(acting, step) {
            0
        } else {
            (0..sim.state.positions.len())
                .filter(|&j| {
                    let rel = sim.state.positions[j] - x_l;
                    j != acting && run(j) && rel.norm_sq() <= r_v * r_v && rel.dot(heading) > 0.0
                })
                .count()
        };
        SeriesRow {
            t: sim.time(),
            min_pair_distance,
            min_obstacle_clearance: clearance,
            center_distance: metrics::center(&running).distance(sim.config.scenario.target),
            mean_speed: speeds.iter().sum::<f64>() / speeds.len() as f64,
            followers_ahead,
        }
    }

    /// The measure stage of step `k`: the swarm measures, folded into the metrics and the
    /// diagnosis facts.
    pub(super) fn measure_and_fold(&mut self, k: usize) -> SeriesRow {
        let tm = self.measures.timing.map(|_| Instant::now());
        let (row, center) = self.measure_with_center();
        self.measures.accumulator.observe(k, &row);
        if let Some(g) = self.measures.gate.as_mut() {
            g.observe(row.t, &self.state.positions, &self.state.velocities);
        }
        let lead = &self.work.decisions[self.leader()];
        let running = self.running_positions();
        let positions = running.as_ref().map_or(&self.state.positions[..], |r| &r.0);
        // `None` exactly when robots can fail, and then of the running robots only.
        let center = center.unwrap_or_else(|| metrics::center(positions));
        self.measures
            .diagnosis
            .observe(k, &row, center, lead.nominal, lead.input);
        if self.measures.diagnosis.hold_check_step() == Some(k) {
            let groups =
                crate::diagnosis::components(positions, self.config.scenario.params.visible_range);
            self.measures.diagnosis.observe_hold_check(k, groups);
        }
        if let (Some(t), Some(tm)) = (self.measures.timing.as_mut(), tm) {
            t.measure += tm.elapsed();
        }
        row
    }

    /// With failures: the positions of the robots still running and the leader's index among
    /// them (what the success rule and the diagnosis look at); `None` when no robot can fail.
    pub(super) fn running_positions(&self) -> Option<(Vec<Vec2>, usize)> {
        self.faults
            .models
            .as_ref()
            .filter(|f| f.has_failures())
            .map(|f| f.running_positions(self.state.step, &self.state.positions))
    }
}

/// Robots per block of [`brute_force_clearance`], whose bounding box culls obstacles.
const CLEARANCE_BLOCK: usize = 64;

/// Smallest robot-to-obstacle-surface distance over `positions`: every robot against every
/// obstacle's bounding box first ([`Obstacle::distance_lower_bound`]), the surface only when
/// that box is nearer than the best so far.
///
/// The robots are taken in blocks of [`CLEARANCE_BLOCK`]; an obstacle whose box is no nearer
/// to the block's bounding box than the best so far is passed over for the whole block. That
/// skips only pairs the robot-by-robot test skips too: for a robot inside the block's box each
/// term of [`Obstacle::distance_lower_bound`] is at least the same term taken from the box's
/// side (rounding is monotone), so the robot's bound is at least the block's, hence at least
/// the best so far, which only decreases within the block. Robots and obstacles are still
/// visited in order, so the result is the robot-by-robot scan's bit for bit (tested against
/// it). A block with a non-finite position, and obstacles past the 64th, are not culled.
///
/// [`Obstacle::distance_lower_bound`]: crate::obstacles::Obstacle::distance_lower_bound
fn brute_force_clearance(positions: &[Vec2], obstacles: &[crate::obstacles::Obstacle]) -> f64 {
    let mut clearance = f64::INFINITY;
    let culled = obstacles.len().min(64);
    for block in positions.chunks(CLEARANCE_BLOCK) {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        let mut finite = true;
        for x in block {
            lo = Vec2::new(lo.x.min(x.x), lo.y.min(x.y));
            hi = Vec2::new(hi.x.max(x.x), hi.y.max(x.y));
            finite &= x.is_finite();
        }
        // Bit k: obstacle k may be nearer than `clearance` to a robot of the block.
        let mut near = if culled == 64 {
            u64::MAX
        } else {
            (1u64 << culled) - 1
        };
        if finite {
            for (k, o) in obstacles[..culled].iter().enumerate() {
                let (a, b) = o.bounds();
                let dx = (a.x - hi.x).max(lo.x - b.x).max(0.0);
                let dy = (a.y - hi.y).max(lo.y - b.y).max(0.0);
                if a.is_finite() && b.is_finite() && (dx * dx + dy * dy).sqrt() >= clearance {
                    near &= !(1u64 << k);
                }
            }
        }
        for x in block {
            let mut bits = near;
            while bits != 0 {
                let o = &obstacles[bits.trailing_zeros() as usize];
                bits &= bits - 1;
                if o.distance_lower_bound(*x) < clearance {
                    clearance = clearance.min(o.nearest(*x).distance);
                }
            }
            for o in &obstacles[culled..] {
                if o.distance_lower_bound(*x) < clearance {
                    clearance = clearance.min(o.nearest(*x).distance);
                }
            }
        }
    }
    clearance
}

#[cfg(test)]
mod tests {
    use super::{brute_force_clearance, min_of};
    use crate::geometry::Vec2;
    use crate::obstacles::Obstacle;

    /// The plain scan the culled one must equal: every robot, every obstacle, in order.
    fn plain_clearance(positions: &[Vec2], obstacles: &[Obstacle]) -> f64 {
        let mut clearance = f64::INFINITY;
        for x in positions {
            for o in obstacles {
                if o.distance_lower_bound(*x) < clearance {
                    clearance = clearance.min(o.nearest(*x).distance);
                }
            }
        }
        clearance
    }

    /// Culling obstacles by each block's bounding box gives the plain scan's bits: swarms far
    /// from, near and inside obstacles, in lattice and shuffled order, with ties at a cell
    /// edge, −0, NaN and infinite positions, and more than 64 obstacles.
    #[test]
    fn culled_clearance_is_the_plain_scan() {
        let mut st = 11u64;
        let mut rnd = move || {
            st = st
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (st >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut obstacles = vec![
            Obstacle::Rect {
                min: Vec2::new(7.5, 0.0),
                max: Vec2::new(8.5, 6.75),
            },
            Obstacle::Segment {
                a: Vec2::new(0.0, 0.0),
                b: Vec2::new(16.0, 0.0),
            },
            Obstacle::Circle {
                center: Vec2::new(3.0, 12.0),
                radius: 1.0,
            },
            Obstacle::Polygon {
                vertices: vec![
                    Vec2::new(10.0, 10.0),
                    Vec2::new(12.0, 10.0),
                    Vec2::new(11.0, 12.0),
                ],
            },
        ];
        for trial in 0..60 {
            if trial == 40 {
                // Past the 64 culled ones.
                for k in 0..70 {
                    obstacles.push(Obstacle::Circle {
                        center: Vec2::new(20.0 + k as f64, -5.0),
                        radius: 0.5,
                    });
                }
            }
            let n = 1 + trial * 37 % 700;
            let spread = [0.5, 3.0, 20.0, 200.0][trial % 4];
            let mut pos: Vec<Vec2> = (0..n)
                .map(|k| {
                    if trial % 3 == 0 {
                        Vec2::new(0.2 * (k % 40) as f64 - 30.0, 0.2 * (k / 40) as f64 + 3.0)
                    } else {
                        Vec2::new(rnd() * spread - 2.0, rnd() * spread - 2.0)
                    }
                })
                .collect();
            if trial % 5 == 1 && n > 3 {
                pos[n / 2] = Vec2::new(f64::NAN, 4.0);
                pos[1] = Vec2::new(-0.0, 1.0);
            }
            if trial % 7 == 2 && n > 2 {
                pos[n - 1] = Vec2::new(f64::INFINITY, -1.0);
                pos[0] = Vec2::new(7.5, 7.0);
            }
            let want = plain_clearance(&pos, &obstacles);
            let got = brute_force_clearance(&pos, &obstacles);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "trial {trial}: {got} vs {want}"
            );
        }
    }

    /// `min_of` is the minimum, ignores NaN, puts −0 before +0, and gives the same bits for
    /// every grouping and order of its arguments (what the chunked clearance relies on).
    #[test]
    fn min_of_is_order_independent() {
        let vals = [
            3.0,
            -0.0,
            0.0,
            f64::NAN,
            1.5,
            f64::INFINITY,
            -2.0,
            0.0,
            -0.0,
        ];
        assert_eq!(min_of(2.0, 1.0), 1.0);
        assert_eq!(min_of(f64::NAN, 1.0), 1.0);
        assert_eq!(min_of(1.0, f64::NAN), 1.0);
        assert!(min_of(0.0, -0.0).is_sign_negative() && min_of(-0.0, 0.0).is_sign_negative());
        for &a in &vals {
            for &b in &vals {
                assert_eq!(min_of(a, b).to_bits(), min_of(b, a).to_bits(), "{a} {b}");
                for &c in &vals {
                    let l = min_of(min_of(a, b), c);
                    let r = min_of(a, min_of(b, c));
                    assert_eq!(l.to_bits(), r.to_bits(), "{a} {b} {c}");
                }
            }
        }
    }
}
