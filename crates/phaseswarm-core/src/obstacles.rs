//! Static obstacles and the distance queries the forces and the obstacle CBF need.
//!
//! Every query returns a [`SurfacePoint`]: the nearest point of the obstacle's surface, the
//! (signed, for closed shapes) centre-to-surface distance `d`, its gradient `∇d` (the unit normal
//! pointing from the surface to the robot), and the curvature term of `d`'s Hessian. The Hessian of
//! a distance function is `(I − n nᵀ)/ρ`, where `ρ` is the distance from the robot to the centre
//! of curvature of the nearest surface point: `ρ = ∞` on a flat face, `ρ = d` at a corner (the
//! nearest point is a vertex), `ρ = d + R` outside a circle of radius `R`.

use crate::geometry::Vec2;
use serde::{Deserialize, Serialize};

/// A static obstacle. Closed shapes (rectangles, polygons, circles) have a signed distance
/// (negative inside); segments are two-sided walls of zero thickness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum Obstacle {
    /// Axis-aligned rectangle `[min.x, max.x] × [min.y, max.y]`.
    Rect {
        /// Lower-left corner.
        min: Vec2,
        /// Upper-right corner.
        max: Vec2,
    },
    /// Convex polygon; vertices in either orientation (stored counter-clockwise).
    Polygon {
        /// Vertices, at least three, convex.
        vertices: Vec<Vec2>,
    },
    /// Disc.
    Circle {
        /// Centre.
        center: Vec2,
        /// Radius (> 0).
        radius: f64,
    },
    /// Line segment (a thin wall).
    Segment {
        /// One end.
        a: Vec2,
        /// The other end.
        b: Vec2,
    },
}

/// The nearest surface point of an obstacle, as a robot at `x` senses it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// Nearest point on the surface (world frame).
    pub point: Vec2,
    /// Centre-to-surface distance; negative inside a closed shape.
    pub distance: f64,
    /// `∇d`: unit normal from the surface towards the robot (outward).
    pub normal: Vec2,
    /// `1/ρ`: curvature of the distance function's level set at the robot; 0 on a flat face.
    pub inv_rho: f64,
}

/// Why an obstacle description is invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObstacleError {
    /// A coordinate is not finite.
    #[error("coordinates must be finite numbers")]
    NonFinite,
    /// Rectangle with `min >= max` in some coordinate.
    #[error("rectangle needs min < max in both coordinates (min = ({0}, {1}), max = ({2}, {3}))")]
    EmptyRect(f64, f64, f64, f64),
    /// Circle with non-positive radius.
    #[error("circle radius must be > 0, got {0}")]
    BadRadius(f64),
    /// Degenerate segment.
    #[error("segment end points must differ")]
    DegenerateSegment,
    /// Fewer than three vertices.
    #[error("polygon needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    /// Not strictly convex (or self-intersecting, or has repeated vertices).
    #[error("polygon must be convex with distinct vertices (vertex {0} breaks convexity)")]
    NotConvex(usize),
}

impl Obstacle {
    /// Check the shape and normalize it (polygons become counter-clockwise).
    pub fn validated(self) -> Result<Obstacle, ObstacleError> {
        match self {
            Obstacle::Rect { min, max } => {
                if !min.is_finite() || !max.is_finite() {
                    return Err(ObstacleError::NonFinite);
                }
                if min.x >= max.x || min.y >= max.y {
                    return Err(ObstacleError::EmptyRect(min.x, min.y, max.x, max.y));
                }
                Ok(Obstacle::Rect { min, max })
            }
            Obstacle::Circle { center, radius } => {
                if !center.is_finite() || !radius.is_finite() {
                    return Err(ObstacleError::NonFinite);
                }
                if radius <= 0.0 {
                    return Err(ObstacleError::BadRadius(radius));
                }
                Ok(Obstacle::Circle { center, radius })
            }
            Obstacle::Segment { a, b } => {
                if !a.is_finite() || !b.is_finite() {
                    return Err(ObstacleError::NonFinite);
                }
                if a == b {
                    return Err(ObstacleError::DegenerateSegment);
                }
                Ok(Obstacle::Segment { a, b })
            }
            Obstacle::Polygon { mut vertices } => {
                let n = vertices.len();
                if n < 3 {
                    return Err(ObstacleError::TooFewVertices(n));
                }
                if vertices.iter().any(|v| !v.is_finite()) {
                    return Err(ObstacleError::NonFinite);
                }
                let area2: f64 = (0..n)
                    .map(|k| vertices[k].cross(vertices[(k + 1) % n]))
                    .sum();
                if area2 < 0.0 {
                    vertices.reverse();
                }
                let mut turning = 0.0;
                for k in 0..n {
                    let (a, b, c) = (vertices[k], vertices[(k + 1) % n], vertices[(k + 2) % n]);
                    if (b - a).cross(c - b) <= 0.0 {
                        return Err(ObstacleError::NotConvex((k + 1) % n));
                    }
                    turning += (b - a).cross(c - b).atan2((b - a).dot(c - b));
                }
                // Left turns everywhere is not enough: a pentagram turns left at every vertex
                // but winds twice. A convex polygon turns exactly once.
                if (turning - std::f64::consts::TAU).abs() > 1e-6 {
                    return Err(ObstacleError::NotConvex(0));
                }
                Ok(Obstacle::Polygon { vertices })
            }
        }
    }

    /// The nearest surface point from a robot centre at `x`.
    pub fn nearest(&self, x: Vec2) -> SurfacePoint {
        match self {
            Obstacle::Circle { center, radius } => {
                let r = x - *center;
                let dist_c = r.norm();
                let normal = r.try_unit(0.0).unwrap_or(Vec2::new(1.0, 0.0));
                SurfacePoint {
                    point: *center + normal * *radius,
                    distance: dist_c - radius,
                    normal,
                    inv_rho: if dist_c > 0.0 { 1.0 / dist_c } else { 0.0 },
                }
            }
            Obstacle::Segment { a, b } => {
                let (p, at_end) = nearest_on_segment(x, *a, *b);
                let r = x - p;
                let d = r.norm();
                match r.try_unit(0.0) {
                    Some(n) => SurfacePoint {
                        point: p,
                        distance: d,
                        normal: n,
                        inv_rho: if at_end { 1.0 / d } else { 0.0 },
                    },
                    None => SurfacePoint {
                        point: p,
                        distance: 0.0,
                        normal: (*b - *a)
                            .perp()
                            .try_unit(0.0)
                            .unwrap_or(Vec2::new(1.0, 0.0)),
                        inv_rho: 0.0,
                    },
                }
            }
            Obstacle::Rect { min, max } => rect_nearest(x, *min, *max),
            Obstacle::Polygon { vertices } => polygon_nearest(x, vertices),
        }
    }

    /// A lower bound of the distance from `x` to the obstacle: the distance to its bounding
    /// box (0 inside the box). Cheap, for culling.
    #[inline]
    pub fn distance_lower_bound(&self, x: Vec2) -> f64 {
        let (lo, hi) = self.bounds();
        let dx = (lo.x - x.x).max(x.x - hi.x).max(0.0);
        let dy = (lo.y - x.y).max(x.y - hi.y).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        match self {
            Obstacle::Rect { min, max } => (*min, *max),
            Obstacle::Circle { center, radius } => (
                *center - Vec2::new(*radius, *radius),
                *center + Vec2::new(*radius, *radius),
            ),
            Obstacle::Segment { a, b } => (
                Vec2::new(a.x.min(b.x), a.y.min(b.y)),
                Vec2::new(a.x.max(b.x), a.y.max(b.y)),
            ),
            Obstacle::Polygon { vertices } => {
                let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
                let mut hi = -lo;
                for v in vertices {
                    lo = Vec2::new(lo.x.min(v.x), lo.y.min(v.y));
                    hi = Vec2::new(hi.x.max(v.x), hi.y.max(v.y));
                }
                (lo, hi)
            }
        }
    }

    /// Short name of the shape kind, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Obstacle::Rect { .. } => "rect",
            Obstacle::Polygon { .. } => "polygon",
            Obstacle::Circle { .. } => "circle",
            Obstacle::Segment { .. } => "segment",
        }
    }
}

/// Nearest point on segment `[a, b]` to `x`, and whether it is an end point.
fn nearest_on_segment(x: Vec2, a: Vec2, b: Vec2) -> (Vec2, bool) {
    let ab = b - a;
    let t = (x - a).dot(ab) / ab.norm_sq();
    if t <= 0.0 {
        (a, true)
    } else if t >= 1.0 {
        (b, true)
    } else {
        (a + ab * t, false)
    }
}

/// Signed distance query for an axis-aligned rectangle.
fn rect_nearest(x: Vec2, min: Vec2, max: Vec2) -> SurfacePoint {
    let c = Vec2::new(x.x.clamp(min.x, max.x), x.y.clamp(min.y, max.y));
    if c != x {
        // Outside: the clamped point is the nearest; a corner when both coordinates clamp.
        let r = x - c;
        let d = r.norm();
        let corner = c.x != x.x && c.y != x.y;
        return SurfacePoint {
            point: c,
            distance: d,
            normal: r / d,
            inv_rho: if corner { 1.0 / d } else { 0.0 },
        };
    }
    // Inside (or on the boundary): the nearest face, in the order left, right, bottom, top.
    let faces = [
        (x.x - min.x, Vec2::new(-1.0, 0.0), Vec2::new(min.x, x.y)),
        (max.x - x.x, Vec2::new(1.0, 0.0), Vec2::new(max.x, x.y)),
        (x.y - min.y, Vec2::new(0.0, -1.0), Vec2::new(x.x, min.y)),
        (max.y - x.y, Vec2::new(0.0, 1.0), Vec2::new(x.x, max.y)),
    ];
    let mut best = faces[0];
    for f in &faces[1..] {
        if f.0 < best.0 {
            best = *f;
        }
    }
    SurfacePoint {
        point: best.2,
        distance: -best.0,
        normal: best.1,
        inv_rho: 0.0,
    }
}

/// Signed distance query for a convex counter-clockwise polygon.
fn polygon_nearest(x: Vec2, v: &[Vec2]) -> SurfacePoint {
    let n = v.len();
    let mut inside = true;
    let mut best = (f64::INFINITY, Vec2::ZERO, false, 0usize);
    for k in 0..n {
        let (a, b) = (v[k], v[(k + 1) % n]);
        if (b - a).cross(x - a) < 0.0 {
            inside = false;
        }
        let (p, at_end) = nearest_on_segment(x, a, b);
        let d2 = (x - p).norm_sq();
        if d2 < best.0 {
            best = (d2, p, at_end, k);
        }
    }
    let (d2, p, at_end, k) = best;
    let d = d2.sqrt();
    let edge = v[(k + 1) % n] - v[k];
    let outward = Vec2::new(edge.y, -edge.x) / edge.norm();
    if inside {
        SurfacePoint {
            point: p,
            distance: -d,
            normal: outward,
            inv_rho: 0.0,
        }
    } else {
        let normal = (x - p).try_unit(0.0).unwrap_or(outward);
        SurfacePoint {
            point: p,
            distance: d,
            normal,
            inv_rho: if at_end && d > 0.0 { 1.0 / d } else { 0.0 },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn rect_faces_corners_and_inside() {
        let r = Obstacle::Rect {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(2.0, 1.0),
        };
        let s = r.nearest(Vec2::new(1.0, 3.0));
        assert_eq!(s.point, Vec2::new(1.0, 1.0));
        assert!(close(s.distance, 2.0) && s.normal == Vec2::new(0.0, 1.0) && s.inv_rho == 0.0);
        let s = r.nearest(Vec2::new(5.0, 5.0));
        assert_eq!(s.point, Vec2::new(2.0, 1.0));
        assert!(close(s.distance, 5.0) && close(s.inv_rho, 0.2));
        assert!(close(s.normal.x, 0.6) && close(s.normal.y, 0.8));
        let s = r.nearest(Vec2::new(1.9, 0.5));
        assert!(close(s.distance, -0.1) && s.normal == Vec2::new(1.0, 0.0));
    }

    /// The rectangle fast path agrees with the general polygon query.
    #[test]
    fn rect_matches_polygon() {
        let (min, max) = (Vec2::new(-1.0, 0.5), Vec2::new(2.0, 1.5));
        let poly = [min, Vec2::new(max.x, min.y), max, Vec2::new(min.x, max.y)];
        for k in 0..400 {
            let x = Vec2::new(
                -3.0 + 0.0137 * k as f64 * 7.0 % 7.0,
                -1.5 + (k as f64 * 0.731) % 4.5,
            );
            let (a, b) = (rect_nearest(x, min, max), polygon_nearest(x, &poly));
            assert!(
                (a.distance - b.distance).abs() < 1e-12,
                "{x:?}: {a:?} {b:?}"
            );
            assert!(
                (a.point - b.point).norm() < 1e-12 && (a.normal - b.normal).norm() < 1e-12,
                "{x:?}"
            );
            assert!((a.inv_rho - b.inv_rho).abs() < 1e-9, "{x:?}");
        }
    }

    #[test]
    fn circle_and_segment() {
        let c = Obstacle::Circle {
            center: Vec2::new(1.0, 1.0),
            radius: 0.5,
        };
        let s = c.nearest(Vec2::new(1.0, 3.0));
        assert!(close(s.distance, 1.5) && close(s.inv_rho, 0.5) && s.normal == Vec2::new(0.0, 1.0));
        let w = Obstacle::Segment {
            a: Vec2::new(0.0, 0.0),
            b: Vec2::new(0.0, 4.0),
        };
        let s = w.nearest(Vec2::new(-1.0, 2.0));
        assert!(close(s.distance, 1.0) && s.normal == Vec2::new(-1.0, 0.0) && s.inv_rho == 0.0);
        let s = w.nearest(Vec2::new(0.0, 6.0));
        assert!(close(s.distance, 2.0) && close(s.inv_rho, 0.5));
    }

    #[test]
    fn polygon_is_normalized_and_checked() {
        let cw = Obstacle::Polygon {
            vertices: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(0.0, 1.0),
                Vec2::new(1.0, 0.0),
            ],
        };
        let p = cw.validated().unwrap();
        let s = p.nearest(Vec2::new(-1.0, 0.5));
        assert!(close(s.distance, 1.0) && s.normal == Vec2::new(-1.0, 0.0));
        let bad = Obstacle::Polygon {
            vertices: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(2.0, 0.0),
                Vec2::new(1.0, 0.2),
                Vec2::new(1.0, 2.0),
            ],
        };
        assert!(matches!(bad.validated(), Err(ObstacleError::NotConvex(_))));
        assert!(
            Obstacle::Circle {
                center: Vec2::ZERO,
                radius: 0.0
            }
            .validated()
            .is_err()
        );
    }

    /// The gradient and curvature reported agree with finite differences of the distance.
    #[test]
    fn gradient_and_curvature_match_finite_differences() {
        let shapes = [
            Obstacle::Rect {
                min: Vec2::new(0.0, 0.0),
                max: Vec2::new(2.0, 1.0),
            },
            Obstacle::Circle {
                center: Vec2::new(1.0, 1.0),
                radius: 0.7,
            },
            Obstacle::Segment {
                a: Vec2::new(-1.0, 0.0),
                b: Vec2::new(1.0, 0.5),
            },
        ];
        let pts = [
            Vec2::new(3.1, 2.3),
            Vec2::new(1.2, -0.9),
            Vec2::new(-0.8, 1.7),
            Vec2::new(2.6, 0.4),
        ];
        let h = 1e-5;
        for o in &shapes {
            for &x in &pts {
                let s = o.nearest(x);
                let d = |p: Vec2| o.nearest(p).distance;
                let gx = (d(x + Vec2::new(h, 0.0)) - d(x - Vec2::new(h, 0.0))) / (2.0 * h);
                let gy = (d(x + Vec2::new(0.0, h)) - d(x - Vec2::new(0.0, h))) / (2.0 * h);
                assert!(
                    (gx - s.normal.x).abs() < 1e-6 && (gy - s.normal.y).abs() < 1e-6,
                    "{o:?} {x:?}"
                );
                // Second derivative along the tangent t = perp(n): tᵀ H t = 1/ρ.
                let t = s.normal.perp();
                let h2 = 1e-4;
                let dtt = (d(x + t * h2) - 2.0 * d(x) + d(x - t * h2)) / (h2 * h2);
                assert!(
                    (dtt - s.inv_rho).abs() < 1e-4,
                    "{o:?} {x:?}: {dtt} vs {}",
                    s.inv_rho
                );
            }
        }
    }
}
