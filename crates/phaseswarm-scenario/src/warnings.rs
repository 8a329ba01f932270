//! What `phaseswarm check` warns about: a valid scenario that will not run as its author means
//! it to. Warnings never stop a run; each names the key (and line) it is about.
//!
//! - the target inside an obstacle or outside the field;
//! - a target radius that covers the whole field, or is wider than the field;
//! - a waypoint inside an obstacle;
//! - a path leg that comes within r_so of an obstacle or runs into it: the leader cannot follow
//!   such a leg, and with the paper's methods it presses against the obstacle where the leg
//!   meets it.

use crate::{ScenarioError, ScenarioSpec};
use phaseswarm_core::{Scenario, Vec2};

/// Legs are sampled at most this far apart (m) when their distance to an obstacle is measured.
const LEG_STEP: f64 = 0.005;
/// Most samples taken along one leg.
const MAX_LEG_SAMPLES: usize = 200_000;

/// The least distance from the leg `a → b` to obstacle `o`'s surface (negative inside), over
/// samples at most [`LEG_STEP`] apart (a long leg: [`MAX_LEG_SAMPLES`] evenly spaced), and the
/// point along the leg where it is least.
fn leg_clearance(o: &phaseswarm_core::obstacles::Obstacle, a: Vec2, b: Vec2) -> (f64, Vec2) {
    let len = a.distance(b);
    let samples = ((len / LEG_STEP).ceil() as usize).clamp(1, MAX_LEG_SAMPLES);
    let mut best = (f64::INFINITY, a);
    for k in 0..=samples {
        let p = a + (b - a) * (k as f64 / samples as f64);
        let d = o.nearest(p).distance;
        if d < best.0 {
            best = (d, p);
        }
    }
    best
}

impl ScenarioSpec {
    /// Warnings about the resolved scenario `s` of this spec (see the module docs), in the
    /// order target, target radius, waypoints, path legs.
    pub fn warnings(&self, s: &Scenario) -> Vec<ScenarioError> {
        let mut out = Vec::new();
        let inside = |p: Vec2| {
            s.obstacles
                .iter()
                .position(|o| o.nearest(p).distance < 0.0)
                .map(|k| format!("inside {}", self.obstacle_name(s, k)))
        };
        let t = s.target;
        if let Some(what) = inside(t) {
            out.push(self.error_at(
                "target.point",
                format!(
                    "the target ({}, {}) is {what}: the swarm centre can never settle there",
                    t.x, t.y
                ),
            ));
        }
        let (lo, hi) = s.field;
        if t.x < lo.x || t.x > hi.x || t.y < lo.y || t.y > hi.y {
            out.push(self.error_at(
                "target.point",
                format!(
                    "the target ({}, {}) is outside the field [{}, {}] × [{}, {}]",
                    t.x, t.y, lo.x, hi.x, lo.y, hi.y
                ),
            ));
        }
        let corners = [lo, hi, Vec2::new(lo.x, hi.y), Vec2::new(hi.x, lo.y)];
        let farthest = corners.iter().map(|c| (*c - t).norm()).fold(0.0, f64::max);
        if s.target_radius >= farthest {
            out.push(self.error_at(
                "target.radius",
                format!(
                    "the target radius {} m covers the whole field (its farthest corner is {farthest:.3} m from the target): every run reaches the target at once",
                    s.target_radius
                ),
            ));
        } else if s.target_radius > (hi.x - lo.x).min(hi.y - lo.y) {
            out.push(self.error_at(
                "target.radius",
                format!(
                    "the target radius {} m is larger than the field's width or height ({} × {} m)",
                    s.target_radius,
                    hi.x - lo.x,
                    hi.y - lo.y
                ),
            ));
        }
        for (i, w) in s.waypoints.iter().enumerate() {
            if let Some(what) = inside(*w) {
                out.push(self.error_at(
                    &format!("leader.waypoints[{i}]"),
                    format!(
                        "waypoint {i} ({}, {}) is {what}: the leader is led into it",
                        w.x, w.y
                    ),
                ));
            }
        }
        let r_so = s.params.obstacle_safety_distance;
        for (leg, w) in s.waypoints.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            for (k, o) in s.obstacles.iter().enumerate() {
                let (d, at) = leg_clearance(o, a, b);
                if d >= r_so {
                    continue;
                }
                let how = if d < 0.0 {
                    format!("runs {:.3} m into", -d)
                } else {
                    format!("passes {d:.3} m from")
                };
                out.push(self.error_at(
                    &format!("leader.waypoints[{}]", leg + 1),
                    format!(
                        "the path from waypoint {leg} ({}, {}) to waypoint {} ({}, {}) {how} {} near ({:.2}, {:.2}), closer than r_so = {r_so} m: the leader cannot follow it there and must be pushed round",
                        a.x,
                        a.y,
                        leg + 1,
                        b.x,
                        b.y,
                        self.obstacle_name(s, k),
                        at.x,
                        at.y
                    ),
                ));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use crate::{builtin_narrow_passage_spec, parse_spec};

    fn warnings(text: &str) -> Vec<String> {
        let spec = parse_spec(text, "w.toml").unwrap();
        let s = spec.resolve().unwrap();
        spec.warnings(&s).iter().map(|e| e.to_string()).collect()
    }

    const BASE: &str = "version = 1\nduration = 20.0\n[field]\nmin = [0.0, 0.0]\nmax = [16.0, 16.0]\n\
        [[obstacles]]\ntype = \"circle\"\ncenter = [8.0, CY]\nradius = 1.0\n\
        [robots]\npositions = [[2.0, 8.0], [1.0, 8.0]]\n\
        [leader]\nwaypoints = [[2.0, 8.0], [12.0, 8.0], [14.0, 12.0]]\ncruise_speed = 0.1\n\
        [target]\npoint = [TX, 12.0]\nradius = RADIUS\n";

    fn scene(cy: f64, tx: f64, radius: f64) -> String {
        BASE.replace("CY", &format!("{cy:?}"))
            .replace("TX", &format!("{tx:?}"))
            .replace("RADIUS", &format!("{radius:?}"))
    }

    #[test]
    fn the_shipped_scene_has_none() {
        let spec = builtin_narrow_passage_spec();
        assert!(spec.warnings(&spec.resolve().unwrap()).is_empty());
        assert!(warnings(&scene(10.0, 14.0, 2.0)).is_empty());
    }

    #[test]
    fn a_leg_into_or_near_an_obstacle_names_the_leg_and_the_obstacle() {
        // The first leg (y = 8) runs 0.27 m into a circle of radius 1 centred 0.73 m off it.
        let w = warnings(&scene(8.73, 14.0, 2.0));
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].contains("leader.waypoints[1]")
                && w[0].contains("the path from waypoint 0 (2, 8) to waypoint 1 (12, 8) runs 0.270 m into obstacles[0] (circle, line 6)")
                && w[0].contains("near (8.00, 8.00)"),
            "{w:?}"
        );
        // 0.2 m clear of it: closer than r_so = 0.4, a warning; 0.5 m clear: none.
        let w = warnings(&scene(9.2, 14.0, 2.0));
        assert!(
            w.len() == 1 && w[0].contains("passes 0.200 m from obstacles[0]"),
            "{w:?}"
        );
        assert!(warnings(&scene(9.5, 14.0, 2.0)).is_empty());
    }

    #[test]
    fn targets_inside_obstacles_or_outside_the_field_and_huge_radii() {
        // The target inside the circle (which the last leg then also runs into).
        let w = warnings(&scene(12.0, 8.5, 0.5).replace("[14.0, 12.0]]", "[8.5, 12.0]]"));
        assert!(
            w.iter()
                .any(|w| w.contains("target.point") && w.contains("inside obstacles[0]")),
            "{w:?}"
        );
        assert!(
            w.iter()
                .any(|w| w.contains("waypoint 2 (8.5, 12) is inside obstacles[0]")),
            "{w:?}"
        );
        let w = warnings(&scene(10.0, 14.0, 17.0));
        assert!(
            w.iter()
                .any(|w| w.contains("larger than the field's width or height")),
            "{w:?}"
        );
        let w = warnings(&scene(10.0, 14.0, 40.0));
        assert!(
            w.iter().any(|w| w.contains("covers the whole field")),
            "{w:?}"
        );
    }
}
