//! Bad input built in Rust gives an `Err`, never a panic: `Simulation::new` (through
//! `Scenario::validate`) and `Scenario::jittered` on scenes with broken obstacles or non-finite
//! values. One test per case; each names what is wrong.

use phaseswarm_core::scenario::{ValidationError, narrow_passage};
use phaseswarm_core::{Obstacle, Scenario, Simulation, Vec2};

/// The narrow passage with `o` appended as obstacle 6, far from every robot.
fn with_obstacle(o: Obstacle) -> Scenario {
    let mut s = narrow_passage();
    s.obstacles.push(o);
    s
}

/// `Simulation::new` fails on `s` (and `jittered` does not panic); the error of `new`.
fn rejected(s: &Scenario) -> ValidationError {
    let e = Simulation::new(s).expect_err("invalid scenario accepted");
    let j = s.jittered(0.1, 1);
    assert_eq!(
        s.validate().unwrap_err(),
        e,
        "validate and new give one error"
    );
    // jitter validates obstacles before moving robots (their distance queries need valid
    // shapes); other errors surface at validate.
    if e.key.starts_with("obstacles[") {
        assert_eq!(j.unwrap_err(), e);
    }
    e
}

/// The error names obstacle 6 and says `what`.
fn assert_obstacle_error(o: Obstacle, what: &str) {
    let e = rejected(&with_obstacle(o));
    assert_eq!(e.key, "obstacles[6]", "{e}");
    assert!(e.reason.starts_with("obstacle 6 ("), "{e}");
    assert!(e.reason.contains(what), "{e}");
}

const V: fn(f64, f64) -> Vec2 = Vec2::new;

#[test]
fn inverted_rectangle() {
    assert_obstacle_error(
        Obstacle::Rect {
            min: V(14.0, 14.0),
            max: V(13.0, 15.0),
        },
        "min < max",
    );
}

#[test]
fn flat_rectangle() {
    assert_obstacle_error(
        Obstacle::Rect {
            min: V(13.0, 14.0),
            max: V(15.0, 14.0),
        },
        "min < max",
    );
}

#[test]
fn nan_rectangle() {
    assert_obstacle_error(
        Obstacle::Rect {
            min: V(f64::NAN, 14.0),
            max: V(15.0, 15.0),
        },
        "finite",
    );
}

#[test]
fn empty_polygon() {
    assert_obstacle_error(
        Obstacle::Polygon { vertices: vec![] },
        "at least 3 vertices",
    );
}

#[test]
fn two_vertex_polygon() {
    assert_obstacle_error(
        Obstacle::Polygon {
            vertices: vec![V(13.0, 13.0), V(14.0, 14.0)],
        },
        "at least 3 vertices",
    );
}

#[test]
fn degenerate_polygon() {
    // Three collinear vertices: no area.
    assert_obstacle_error(
        Obstacle::Polygon {
            vertices: vec![V(13.0, 13.0), V(14.0, 14.0), V(15.0, 15.0)],
        },
        "convex",
    );
}

#[test]
fn polygon_with_repeated_vertex() {
    assert_obstacle_error(
        Obstacle::Polygon {
            vertices: vec![V(13.0, 13.0), V(15.0, 13.0), V(15.0, 13.0), V(14.0, 15.0)],
        },
        "convex",
    );
}

#[test]
fn non_convex_polygon() {
    // An arrow head: the vertex (14, 13.5) is a reflex corner.
    assert_obstacle_error(
        Obstacle::Polygon {
            vertices: vec![V(13.0, 13.0), V(14.0, 13.5), V(15.0, 13.0), V(14.0, 15.0)],
        },
        "convex",
    );
}

#[test]
fn clockwise_polygon() {
    // Valid shape, but stored clockwise: `Obstacle::validated` would reverse it, and the distance
    // queries assume the counter-clockwise order.
    let cw = vec![V(13.0, 13.0), V(14.0, 15.0), V(15.0, 13.0)];
    assert_obstacle_error(
        Obstacle::Polygon {
            vertices: cw.clone(),
        },
        "counter-clockwise",
    );
    // The same polygon as `validated` leaves it is accepted.
    let ccw = Obstacle::Polygon { vertices: cw }.validated().unwrap();
    Simulation::new(&with_obstacle(ccw)).expect("counter-clockwise polygon");
}

#[test]
fn nan_polygon_vertex() {
    assert_obstacle_error(
        Obstacle::Polygon {
            vertices: vec![V(13.0, 13.0), V(15.0, f64::NAN), V(14.0, 15.0)],
        },
        "finite",
    );
}

#[test]
fn circle_with_negative_radius() {
    assert_obstacle_error(
        Obstacle::Circle {
            center: V(14.0, 14.0),
            radius: -1.0,
        },
        "radius must be > 0",
    );
}

#[test]
fn circle_with_zero_radius() {
    assert_obstacle_error(
        Obstacle::Circle {
            center: V(14.0, 14.0),
            radius: 0.0,
        },
        "radius must be > 0",
    );
}

#[test]
fn circle_with_nan_radius() {
    assert_obstacle_error(
        Obstacle::Circle {
            center: V(14.0, 14.0),
            radius: f64::NAN,
        },
        "finite",
    );
}

#[test]
fn circle_with_infinite_centre() {
    assert_obstacle_error(
        Obstacle::Circle {
            center: V(f64::INFINITY, 14.0),
            radius: 1.0,
        },
        "finite",
    );
}

#[test]
fn degenerate_segment() {
    assert_obstacle_error(
        Obstacle::Segment {
            a: V(14.0, 14.0),
            b: V(14.0, 14.0),
        },
        "end points must differ",
    );
}

#[test]
fn nan_segment() {
    assert_obstacle_error(
        Obstacle::Segment {
            a: V(14.0, 14.0),
            b: V(f64::NAN, 14.0),
        },
        "finite",
    );
}

#[test]
fn nan_robot_position() {
    let mut s = narrow_passage();
    s.robots[7] = V(f64::NAN, 8.0);
    let e = rejected(&s);
    assert_eq!(e.key, "robots.positions[7]", "{e}");
    assert!(e.reason.contains("finite"), "{e}");
}

#[test]
fn nan_waypoint() {
    let mut s = narrow_passage();
    s.waypoints[2] = V(9.5, f64::NAN);
    let e = rejected(&s);
    assert_eq!(e.key, "leader.waypoints[2]", "{e}");
}

#[test]
fn nan_target_and_field() {
    let mut s = narrow_passage();
    s.target = V(f64::NAN, 8.0);
    assert_eq!(rejected(&s).key, "target.point");
    let mut s = narrow_passage();
    s.field.1 = V(f64::NAN, 16.0);
    assert_eq!(rejected(&s).key, "field");
}

#[test]
fn nan_duration_and_speed() {
    let mut s = narrow_passage();
    s.duration = f64::NAN;
    assert_eq!(rejected(&s).key, "duration");
    let mut s = narrow_passage();
    s.cruise_speed = f64::NAN;
    assert_eq!(rejected(&s).key, "leader.cruise_speed");
}

#[test]
fn robot_inside_an_obstacle_names_both() {
    let mut s = narrow_passage();
    s.robots[5] = V(8.0, 3.0);
    let e = rejected(&s);
    assert_eq!(e.key, "robots.positions[5]");
    assert!(e.reason.contains("inside obstacle 4 (rect)"), "{e}");
    let o = s.robot_obstacle_overlap().expect("an overlap");
    assert_eq!((o.robot, o.obstacle), (5, 4));
    assert!(o.distance < 0.0);
    assert!(narrow_passage().robot_obstacle_overlap().is_none());
}

/// A jitter whose square round some robot lies almost wholly outside the field fails at once,
/// naming the robot (it used to redraw for 10,000 rounds first: a fuzz finding); a large but
/// possible jitter still draws a layout, and one impossible only by spacing still fails after
/// its redraws.
#[test]
fn jitter_that_cannot_reach_the_field_fails_fast() {
    let s = narrow_passage();
    let t = std::time::Instant::now();
    let e = s.jittered(1000.0, 1).unwrap_err();
    assert_eq!(e.key, "robots.jitter");
    assert!(
        e.reason
            .starts_with("no jittered layout with amplitude 1000: robot 0's jitter square"),
        "{e}"
    );
    assert!(e.reason.contains("% inside the field, less than 1%"), "{e}");
    assert!(
        t.elapsed() < std::time::Duration::from_millis(50),
        "{:?}",
        t.elapsed()
    );
    // The field is 40 × 16 m: ±2 m squares lie well inside it, and a layout is found.
    let j = s.jittered(2.0, 7).expect("a ±2 m jitter is possible");
    assert_eq!(j.robots.len(), s.robots.len());
    // Every robot on one spot with a ±1 cm jitter: inside the field, but no spacing of r_s.
    let mut crowded = narrow_passage();
    let x = crowded.robots[0];
    crowded.robots.iter_mut().for_each(|r| *r = x);
    let e = crowded.jittered(0.01, 1).unwrap_err();
    assert!(
        e.reason
            .starts_with("no jittered layout with amplitude 0.01 keeps"),
        "{e}"
    );
}
