//! The leader's path and `u_trace`, our reading of the leader's nominal input in Eq. (14).
//!
//! The paper says only that the leader "knows the target path". Our reading, with its two
//! distances as parameters (`lookahead`, `slowdown_radius`):
//! - the leader's **progress** `s` along its waypoint polyline is the arc length of the path point
//!   nearest to it, never decreasing (`s ← max(s, s_nearest(x_l))`);
//! - the **look-ahead point** is `p = path(s + lookahead)`, clamped to the last waypoint;
//! - `u_trace = η · v_cmd · unit(p − x_l)` with `v_cmd = v_cruise · min(1, ‖x_l − w_last‖ / slowdown_radius)`,
//!   so that in steady state (ẍ = 0 in Eq. 1) the leader moves at `v_cmd` towards `p`.

use crate::geometry::Vec2;

/// A waypoint polyline with cumulative arc lengths.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    points: Vec<Vec2>,
    cumulative: Vec<f64>,
}

impl Path {
    /// A path through `points` (at least one; validated scenarios have two or more).
    pub fn new(points: &[Vec2]) -> Path {
        assert!(!points.is_empty(), "a path needs at least one point");
        let mut cumulative = Vec::with_capacity(points.len());
        let mut s = 0.0;
        cumulative.push(0.0);
        for w in points.windows(2) {
            s += w[0].distance(w[1]);
            cumulative.push(s);
        }
        Path {
            points: points.to_vec(),
            cumulative,
        }
    }

    /// Total arc length.
    pub fn length(&self) -> f64 {
        *self.cumulative.last().expect("non-empty")
    }

    /// The last waypoint.
    pub fn end(&self) -> Vec2 {
        *self.points.last().expect("non-empty")
    }

    /// The waypoints.
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// Arc length of the path point nearest to `x` (the first one, on ties).
    pub fn nearest_arc_length(&self, x: Vec2) -> f64 {
        let mut best = (f64::INFINITY, 0.0);
        for (k, w) in self.points.windows(2).enumerate() {
            let ab = w[1] - w[0];
            let len2 = ab.norm_sq();
            let t = if len2 > 0.0 {
                ((x - w[0]).dot(ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d2 = (w[0] + ab * t - x).norm_sq();
            if d2 < best.0 {
                best = (d2, self.cumulative[k] + t * len2.sqrt());
            }
        }
        if self.points.len() == 1 { 0.0 } else { best.1 }
    }

    /// The point at arc length `s`, clamped to `[0, length]`.
    pub(crate) fn point_at(&self, s: f64) -> Vec2 {
        if s <= 0.0 {
            return self.points[0];
        }
        for k in 1..self.points.len() {
            if s <= self.cumulative[k] {
                let seg = self.cumulative[k] - self.cumulative[k - 1];
                let t = if seg > 0.0 {
                    (s - self.cumulative[k - 1]) / seg
                } else {
                    1.0
                };
                return self.points[k - 1] + (self.points[k] - self.points[k - 1]) * t;
            }
        }
        self.end()
    }
}

/// The leader's path follower.
#[derive(Debug, Clone, PartialEq)]
pub struct PathFollower {
    /// The path.
    pub path: Path,
    /// Cruise speed `v_cruise` (m/s).
    pub cruise_speed: f64,
    /// Look-ahead distance (m).
    pub lookahead: f64,
    /// Slow-down radius around the last waypoint (m).
    pub slowdown_radius: f64,
}

/// Output of [`PathFollower::trace`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trace {
    /// `u_trace` (N).
    pub force: Vec2,
    /// The updated progress `s` (m).
    pub progress: f64,
    /// The look-ahead point.
    pub(crate) lookahead_point: Vec2,
}

impl PathFollower {
    /// `u_trace` for a leader at `x` whose progress so far is `progress`; `damping` is η.
    pub fn trace(&self, x: Vec2, progress: f64, damping: f64) -> Trace {
        let s = progress.max(self.path.nearest_arc_length(x));
        let p = self.path.point_at(s + self.lookahead);
        let v_cmd =
            self.cruise_speed * (x.distance(self.path.end()) / self.slowdown_radius).min(1.0);
        let force = (p - x)
            .try_unit(1e-12)
            .map_or(Vec2::ZERO, |dir| dir * (damping * v_cmd));
        Trace {
            force,
            progress: s,
            lookahead_point: p,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path() -> Path {
        Path::new(&[
            Vec2::new(5.0, 8.0),
            Vec2::new(6.5, 8.0),
            Vec2::new(9.5, 8.0),
            Vec2::new(12.0, 8.0),
        ])
    }

    #[test]
    fn arc_length_and_points() {
        let p = path();
        assert_eq!(p.length(), 7.0);
        assert_eq!(p.nearest_arc_length(Vec2::new(7.0, 9.0)), 2.0);
        assert_eq!(p.point_at(3.0), Vec2::new(8.0, 8.0));
        assert_eq!(p.point_at(100.0), Vec2::new(12.0, 8.0));
        assert_eq!(p.point_at(-1.0), Vec2::new(5.0, 8.0));
    }

    #[test]
    fn trace_cruises_then_slows_and_never_goes_back() {
        let f = PathFollower {
            path: path(),
            cruise_speed: 0.1,
            lookahead: 0.5,
            slowdown_radius: 1.0,
        };
        let t = f.trace(Vec2::new(5.0, 8.0), 0.0, 20.0);
        assert_eq!(t.force, Vec2::new(2.0, 0.0)); // η v = 20 · 0.1
        assert_eq!(t.lookahead_point, Vec2::new(5.5, 8.0));
        // Progress never decreases: pushed back to x = 5, the leader still aims past s = 3.
        let t = f.trace(Vec2::new(5.0, 8.0), 3.0, 20.0);
        assert_eq!((t.progress, t.lookahead_point), (3.0, Vec2::new(8.5, 8.0)));
        // Half a metre from the end: half speed.
        let t = f.trace(Vec2::new(11.5, 8.0), 6.5, 20.0);
        assert!((t.force.x - 1.0).abs() < 1e-12 && t.force.y == 0.0);
        // At the end: no force.
        assert_eq!(f.trace(Vec2::new(12.0, 8.0), 7.0, 20.0).force, Vec2::ZERO);
    }
}
