//! A run as an MCAP file, for Foxglove, RViz and `ros2 bag play`.
//!
//! [`write_mcap`] turns what a run recorded (its scenario, frames and series) into MCAP
//! messages, one per recorded frame on each per-frame topic, stamped with the frame's time
//! (nanoseconds from the start of the run). Two profiles:
//!
//! - [`Profile::Foxglove`]: JSON-encoded channels with the Foxglove schemas (schema encoding
//!   `jsonschema`). `/scene` (`foxglove.SceneUpdate`): the robots as cylinders coloured by phase
//!   relative to the leader (viridis over the run, as in the snapshot figures; the leader
//!   white) and their safety discs (radius r_s/2, so two discs touch at r_s; orange while the
//!   robot's QP is relaxed); `/scene/static` (`foxglove.SceneUpdate`, repeated every frame so
//!   that seeking shows it): obstacles, path, target and field; `/robots`
//!   (`foxglove.PosesInFrame`): every robot's position and heading; `/tf`
//!   (`foxglove.FrameTransform`): frame `leader` in frame `world`; `/series` (JSON, schema
//!   `phaseswarm.Series`): the rows of `series.csv`, for plots.
//! - [`Profile::Ros2`]: CDR-encoded ROS 2 messages with their `ros2msg` definitions (MCAP
//!   profile `ros2`): `/markers` (`visualization_msgs/msg/MarkerArray`: robots, safety discs,
//!   obstacles, path, target in frame `world`) and `/poses` (`geometry_msgs/msg/PoseArray`).
//!
//! The summary of the run goes into a metadata record `phaseswarm`. Positions are metres in the
//! plane z = 0; headings follow the velocity (robots at rest face +x).

mod cdr;
mod foxglove;
mod ros2;

use crate::colormap::Scale;
use phaseswarm_core::{Frame, Obstacle, QpTag, Scenario, SeriesRow, Vec2};
use std::collections::BTreeMap;
use std::io::{Seek, Write};

/// Which ecosystem's schemas and encoding to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// JSON messages with the Foxglove schemas.
    Foxglove,
    /// CDR messages with ROS 2 message definitions.
    Ros2,
}

impl Profile {
    /// The name on the command line (`foxglove`, `ros2`).
    pub fn name(self) -> &'static str {
        match self {
            Profile::Foxglove => "foxglove",
            Profile::Ros2 => "ros2",
        }
    }

    /// The profile called `name`.
    pub fn from_name(name: &str) -> Option<Profile> {
        match name {
            "foxglove" => Some(Profile::Foxglove),
            "ros2" => Some(Profile::Ros2),
            _ => None,
        }
    }
}

/// The frame every position is given in.
pub const WORLD_FRAME: &str = "world";
/// The frame that follows the leader (Foxglove profile, `/tf`).
pub const LEADER_FRAME: &str = "leader";

/// Topics of the Foxglove profile: (topic, schema name), one message per recorded frame each
/// (`/series`: one per row of the series).
pub const FOXGLOVE_TOPICS: [(&str, &str); 5] = [
    ("/scene", "foxglove.SceneUpdate"),
    ("/scene/static", "foxglove.SceneUpdate"),
    ("/robots", "foxglove.PosesInFrame"),
    ("/tf", "foxglove.FrameTransform"),
    ("/series", "phaseswarm.Series"),
];

/// Topics of the ROS 2 profile: (topic, message type), one message per recorded frame each.
pub const ROS2_TOPICS: [(&str, &str); 2] = [
    ("/markers", "visualization_msgs/msg/MarkerArray"),
    ("/poses", "geometry_msgs/msg/PoseArray"),
];

/// What a run recorded, to be exported.
#[derive(Debug, Clone, Copy)]
pub struct Recording<'a> {
    /// The run's resolved scenario.
    pub scenario: &'a Scenario,
    /// Its recorded frames, in time order.
    pub frames: &'a [Frame],
    /// Its series rows, in time order.
    pub series: &'a [SeriesRow],
    /// Key–value pairs for the metadata record `phaseswarm` (e.g. the summary's fields).
    pub metadata: &'a BTreeMap<String, String>,
}

/// What [`write_mcap`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct McapReport {
    /// Messages per topic, in the order of the profile's topic list.
    pub topics: Vec<(String, u64)>,
    /// Messages in all.
    pub messages: u64,
}

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// The recording cannot be exported (no frames, robots missing, times out of order).
    #[error("{0}")]
    Input(String),
    /// The MCAP writer failed (e.g. an I/O error).
    #[error("cannot write the MCAP file: {0}")]
    Write(#[from] ::mcap::McapError),
}

/// Write `rec` as an MCAP file with `profile` to `w` (see the module docs).
pub fn write_mcap<W: Write + Seek>(
    w: W,
    rec: &Recording<'_>,
    profile: Profile,
) -> Result<McapReport, McapError> {
    check(rec)?;
    let opts = ::mcap::WriteOptions::new()
        .profile(match profile {
            Profile::Foxglove => "",
            Profile::Ros2 => "ros2",
        })
        .library(concat!("phaseswarm ", env!("CARGO_PKG_VERSION")))
        .compression(None);
    let mut out = opts.create(w)?;
    let topics = match profile {
        Profile::Foxglove => foxglove::write(&mut out, rec)?,
        Profile::Ros2 => ros2::write(&mut out, rec)?,
    };
    out.write_metadata(&::mcap::records::Metadata {
        name: "phaseswarm".into(),
        metadata: rec.metadata.clone(),
    })?;
    out.finish()?;
    let messages = topics.iter().map(|(_, n)| n).sum();
    Ok(McapReport { topics, messages })
}

fn check(rec: &Recording<'_>) -> Result<(), McapError> {
    let n = rec.scenario.robots.len();
    if rec.frames.is_empty() {
        return Err(McapError::Input("the run recorded no frames".into()));
    }
    let mut last = f64::NEG_INFINITY;
    for f in rec.frames {
        if f.robots.len() != n || f.leader >= n {
            return Err(McapError::Input(format!(
                "the frame at t = {} s has {} robots (leader {}), the scenario {n}",
                f.t,
                f.robots.len(),
                f.leader
            )));
        }
        if !(f.t.is_finite() && f.t >= 0.0 && f.t > last) {
            return Err(McapError::Input(format!(
                "frame times must be finite, non-negative and increasing: t = {} s after {last} s",
                f.t
            )));
        }
        last = f.t;
    }
    let mut last = f64::NEG_INFINITY;
    for r in rec.series {
        if !(r.t.is_finite() && r.t >= 0.0 && r.t >= last) {
            return Err(McapError::Input(format!(
                "series times must be finite, non-negative and in order: t = {} s after {last} s",
                r.t
            )));
        }
        last = r.t;
    }
    Ok(())
}

/// Nanoseconds from the start of the run (`t` ≥ 0, checked).
fn nanos(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

/// (sec, nsec) of a time in seconds ≥ 0.
fn sec_nsec(t: f64) -> (u32, u32) {
    let ns = nanos(t);
    ((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// A colour, components in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rgba(f32, f32, f32, f32);

const LEADER: Rgba = Rgba(1.0, 1.0, 1.0, 1.0);
const SAFETY: Rgba = Rgba(0.55, 0.65, 0.8, 0.25);
const SAFETY_RELAXED: Rgba = Rgba(1.0, 0.55, 0.1, 0.5);
const FAILED: Rgba = Rgba(0.35, 0.35, 0.35, 1.0);
const OBSTACLE: Rgba = Rgba(0.45, 0.45, 0.5, 1.0);
const PATH: Rgba = Rgba(0.9, 0.3, 0.3, 1.0);
const TARGET: Rgba = Rgba(0.2, 0.8, 0.3, 0.35);
const FIELD: Rgba = Rgba(0.6, 0.6, 0.6, 1.0);

/// Heights (m) of what is drawn in the plane.
const ROBOT_HEIGHT: f64 = 0.3;
const DISC_HEIGHT: f64 = 0.02;
const OBSTACLE_HEIGHT: f64 = 0.5;
const LINE_WIDTH: f64 = 0.04;
const WALL_WIDTH: f64 = 0.08;

/// A shape of the scene, before it becomes a Foxglove primitive or a ROS marker.
#[derive(Debug, Clone, PartialEq)]
enum Shape {
    /// An upright box standing on the plane.
    Box {
        center: Vec2,
        size: Vec2,
        height: f64,
        color: Rgba,
    },
    /// An upright cylinder standing on the plane.
    Cylinder {
        center: Vec2,
        diameter: f64,
        height: f64,
        color: Rgba,
    },
    /// A polyline in the plane.
    Line {
        points: Vec<Vec2>,
        closed: bool,
        width: f64,
        color: Rgba,
    },
}

/// What does not move: obstacles, the path, the target, the field.
fn static_shapes(s: &Scenario) -> Vec<(&'static str, Shape)> {
    let mut out = Vec::new();
    for o in &s.obstacles {
        let shape = match o {
            Obstacle::Rect { min, max } => Shape::Box {
                center: Vec2::new(0.5 * (min.x + max.x), 0.5 * (min.y + max.y)),
                size: Vec2::new(max.x - min.x, max.y - min.y),
                height: OBSTACLE_HEIGHT,
                color: OBSTACLE,
            },
            Obstacle::Circle { center, radius } => Shape::Cylinder {
                center: *center,
                diameter: 2.0 * radius,
                height: OBSTACLE_HEIGHT,
                color: OBSTACLE,
            },
            Obstacle::Polygon { vertices } => Shape::Line {
                points: vertices.clone(),
                closed: true,
                width: WALL_WIDTH,
                color: OBSTACLE,
            },
            Obstacle::Segment { a, b } => Shape::Line {
                points: vec![*a, *b],
                closed: false,
                width: WALL_WIDTH,
                color: OBSTACLE,
            },
        };
        out.push(("obstacles", shape));
    }
    let mut path = s.waypoints.clone();
    if path.last() != Some(&s.target) {
        path.push(s.target);
    }
    out.push((
        "path",
        Shape::Line {
            points: path,
            closed: false,
            width: LINE_WIDTH,
            color: PATH,
        },
    ));
    out.push((
        "target",
        Shape::Cylinder {
            center: s.target,
            diameter: 2.0 * s.target_radius,
            height: DISC_HEIGHT,
            color: TARGET,
        },
    ));
    let (lo, hi) = s.field;
    out.push((
        "field",
        Shape::Line {
            points: vec![lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)],
            closed: true,
            width: LINE_WIDTH,
            color: FIELD,
        },
    ));
    out
}

/// The colour scale of phases relative to the leader over the whole recording.
fn phase_scale(frames: &[Frame]) -> Scale {
    Scale::covering(frames.iter().flat_map(|f| {
        let lead = f.robots[f.leader].phase;
        f.robots.iter().map(move |r| r.phase - lead)
    }))
}

/// The robots of one frame (bodies) and their safety discs.
fn robot_shapes(s: &Scenario, f: &Frame, scale: &Scale) -> (Vec<Shape>, Vec<Shape>) {
    let r_s = s.params.safety_distance;
    let lead = f.robots[f.leader].phase;
    let mut bodies = Vec::with_capacity(f.robots.len());
    let mut discs = Vec::with_capacity(f.robots.len());
    for (i, r) in f.robots.iter().enumerate() {
        let color = if r.qp == QpTag::Failed {
            FAILED
        } else if i == f.leader {
            LEADER
        } else {
            let c = scale.color(r.phase - lead);
            Rgba(
                f32::from(c.0) / 255.0,
                f32::from(c.1) / 255.0,
                f32::from(c.2) / 255.0,
                1.0,
            )
        };
        bodies.push(Shape::Cylinder {
            center: r.position,
            diameter: 0.5 * r_s,
            height: ROBOT_HEIGHT,
            color,
        });
        discs.push(Shape::Cylinder {
            center: r.position,
            diameter: r_s,
            height: DISC_HEIGHT,
            color: if r.qp == QpTag::Relaxed {
                SAFETY_RELAXED
            } else {
                SAFETY
            },
        });
    }
    (bodies, discs)
}

/// The heading of a robot as a quaternion (x, y, z, w) about +z: along its velocity, +x at rest.
fn heading(v: Vec2) -> [f64; 4] {
    let yaw = if v.is_finite() && v.norm_sq() > 1e-18 {
        v.y.atan2(v.x)
    } else {
        0.0
    };
    [0.0, 0.0, (0.5 * yaw).sin(), (0.5 * yaw).cos()]
}

#[cfg(test)]
mod tests;
