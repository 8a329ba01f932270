//! The open-field obstacle courses (`scenarios/course-*.toml`): they load and
//! validate, have what a course needs (50+ robots, circles and convex polygons, a curved
//! multi-waypoint path, the leader at the front of its lattice), and the robust methods keep the
//! safety distances on one of them end to end.

use phaseswarm_core::{Method, Obstacle, Simulation};
use std::path::PathBuf;

fn course(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/{name}.toml"))
}

#[test]
fn courses_load_and_have_the_required_features() {
    for name in ["course-slalom", "course-forest"] {
        let spec = phaseswarm_scenario::load_spec(&course(name)).unwrap();
        let s = spec.resolve().unwrap();
        assert!(s.robots.len() >= 50, "{name}: {} robots", s.robots.len());
        assert!(spec.jitter > 0.0);
        let circles = s
            .obstacles
            .iter()
            .filter(|o| matches!(o, Obstacle::Circle { .. }))
            .count();
        let polygons = s
            .obstacles
            .iter()
            .filter(|o| matches!(o, Obstacle::Polygon { .. }))
            .count();
        assert!(
            circles >= 5 && polygons >= 3,
            "{name}: {circles} circles, {polygons} polygons"
        );
        assert!(
            s.waypoints.len() >= 4,
            "{name}: {} waypoints",
            s.waypoints.len()
        );
        // Curved: the path turns by more than 45° in total.
        let dirs: Vec<f64> = s
            .waypoints
            .windows(2)
            .map(|w| (w[1] - w[0]).y.atan2((w[1] - w[0]).x))
            .collect();
        let turn: f64 = dirs.windows(2).map(|d| (d[1] - d[0]).abs()).sum();
        assert!(
            turn > std::f64::consts::FRAC_PI_4,
            "{name}: turns {turn} rad"
        );
        // The leader is in the front row: no robot is more than 0.75 m further along the first
        // leg (the leg may be slightly oblique to the rows; jitter adds up to 0.2 m).
        let x_l = s.robots[s.leader];
        let e = (s.waypoints[1] - s.waypoints[0]).try_unit(0.0).unwrap();
        assert!(
            s.robots.iter().all(|x| (*x - x_l).dot(e) <= 0.75),
            "{name}: a follower starts ahead of the leader"
        );
    }
}

/// The robust methods keep r_s and r_so over a whole run of course-slalom (56 robots, 360 s).
#[test]
fn robust_methods_are_safe_on_a_course() {
    for (method, seed) in [(Method::CbfRobust, 1u64), (Method::CbfRhr, 2)] {
        let mut spec = phaseswarm_scenario::load_spec(&course("course-slalom")).unwrap();
        spec.base.method = method;
        spec.base.seed = seed;
        let s = spec.resolve().unwrap();
        let m = Simulation::new(&s).unwrap().run(&mut ());
        let p = &s.params;
        assert!(
            m.min_pair_distance.value >= p.safety_distance - 1e-6,
            "{method}: {}",
            m.min_pair_distance.value
        );
        assert!(
            m.min_obstacle_clearance.value >= p.obstacle_safety_distance - 1e-6,
            "{method}: {}",
            m.min_obstacle_clearance.value
        );
    }
}

/// A scenario file selects the new methods by name.
#[test]
fn scenario_files_name_the_robust_methods() {
    let text = std::fs::read_to_string(course("course-forest")).unwrap();
    for m in ["cbf-rhr", "cbf-yield", "cbf-robust"] {
        let t = text.replace("method = \"cbf-cos\"", &format!("method = \"{m}\""));
        let spec = phaseswarm_scenario::parse_spec(&t, "course-forest.toml").unwrap();
        assert_eq!(spec.base.method.name(), m);
    }
    let bad = text.replace("method = \"cbf-cos\"", "method = \"cbf-robustt\"");
    let e = phaseswarm_scenario::parse_spec(&bad, "x.toml").unwrap_err();
    assert!(e.to_string().contains("cbf-robust"), "{e}");
}
