//! The ROS 2 profile: CDR messages `visualization_msgs/msg/MarkerArray` and
//! `geometry_msgs/msg/PoseArray`, each channel with its `ros2msg` definition (the message's
//! fields, then every type it uses after a line of `=`, as rosbag2 writes them). The
//! definitions are those of ROS 2 Humble and later.

use super::cdr::Cdr;
use super::{
    ROS2_TOPICS, Recording, Rgba, Shape, WORLD_FRAME, heading, nanos, phase_scale, robot_shapes,
    sec_nsec, static_shapes,
};
use phaseswarm_core::Vec2;
use std::collections::BTreeMap;
use std::io::{Seek, Write};

const SEPARATOR: &str =
    "================================================================================";

const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const TIME: &str = "int32 sec\nuint32 nanosec\n";
const DURATION: &str = "int32 sec\nuint32 nanosec\n";
const POSE: &str = "Point position\nQuaternion orientation\n";
const POINT: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const COLOR: &str = "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n";
const COMPRESSED_IMAGE: &str = "std_msgs/Header header\nstring format\nuint8[] data\n";
const UV_COORDINATE: &str = "float32 u\nfloat32 v\n";
const MESH_FILE: &str = "string filename\nuint8[] data\n";
const MARKER: &str = "\
int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3
std_msgs/Header header
string ns
int32 id
int32 type
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
builtin_interfaces/Duration lifetime
bool frame_locked
geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors
string texture_resource
sensor_msgs/CompressedImage texture
UVCoordinate[] uv_coordinates
string text
string mesh_resource
MeshFile mesh_file
bool mesh_use_embedded_materials
";

/// A `ros2msg` definition: `main`, then each (type, fields) it uses.
fn definition(main: &str, deps: &[(&str, &str)]) -> String {
    let mut s = main.to_string();
    for (name, fields) in deps {
        s.push_str(SEPARATOR);
        s.push_str("\nMSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(fields);
    }
    s
}

/// The `ros2msg` schema text of `visualization_msgs/msg/MarkerArray`.
pub(crate) fn marker_array_definition() -> String {
    definition(
        "visualization_msgs/Marker[] markers\n",
        &[
            ("visualization_msgs/Marker", MARKER),
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
            ("geometry_msgs/Pose", POSE),
            ("geometry_msgs/Point", POINT),
            ("geometry_msgs/Quaternion", QUATERNION),
            ("geometry_msgs/Vector3", VECTOR3),
            ("std_msgs/ColorRGBA", COLOR),
            ("builtin_interfaces/Duration", DURATION),
            ("sensor_msgs/CompressedImage", COMPRESSED_IMAGE),
            ("visualization_msgs/UVCoordinate", UV_COORDINATE),
            ("visualization_msgs/MeshFile", MESH_FILE),
        ],
    )
}

/// The `ros2msg` schema text of `geometry_msgs/msg/PoseArray`.
pub(crate) fn pose_array_definition() -> String {
    definition(
        "std_msgs/Header header\ngeometry_msgs/Pose[] poses\n",
        &[
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
            ("geometry_msgs/Pose", POSE),
            ("geometry_msgs/Point", POINT),
            ("geometry_msgs/Quaternion", QUATERNION),
        ],
    )
}

fn header(c: &mut Cdr, t: f64) {
    let (sec, nsec) = sec_nsec(t);
    c.i32(sec as i32);
    c.u32(nsec);
    c.string(WORLD_FRAME);
}

fn pose(c: &mut Cdr, p: Vec2, z: f64, q: [f64; 4]) {
    c.f64(p.x);
    c.f64(p.y);
    c.f64(z);
    for v in q {
        c.f64(v);
    }
}

fn color(c: &mut Cdr, k: Rgba) {
    c.f32(k.0);
    c.f32(k.1);
    c.f32(k.2);
    c.f32(k.3);
}

const CUBE: i32 = 1;
const CYLINDER: i32 = 3;
const LINE_STRIP: i32 = 4;
const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

/// One `visualization_msgs/Marker` (action ADD, lifetime 0: until replaced).
fn marker(c: &mut Cdr, t: f64, ns: &str, id: i32, shape: &Shape) {
    header(c, t);
    c.string(ns);
    c.i32(id);
    let (kind, center, z, scale, col, points): (i32, Vec2, f64, [f64; 3], Rgba, Vec<Vec2>) =
        match shape {
            Shape::Box {
                center,
                size,
                height,
                color,
            } => (
                CUBE,
                *center,
                0.5 * height,
                [size.x, size.y, *height],
                *color,
                vec![],
            ),
            Shape::Cylinder {
                center,
                diameter,
                height,
                color,
            } => (
                CYLINDER,
                *center,
                0.5 * height,
                [*diameter, *diameter, *height],
                *color,
                vec![],
            ),
            Shape::Line {
                points,
                closed,
                width,
                color,
            } => {
                let mut p = points.clone();
                if *closed {
                    p.push(points[0]);
                }
                (
                    LINE_STRIP,
                    Vec2::new(0.0, 0.0),
                    0.0,
                    [*width, 0.0, 0.0],
                    *color,
                    p,
                )
            }
        };
    c.i32(kind);
    c.i32(0); // ADD
    pose(c, center, z, IDENTITY);
    for v in scale {
        c.f64(v);
    }
    color(c, col);
    c.i32(0); // lifetime
    c.u32(0);
    c.bool(false); // frame_locked
    c.len(points.len());
    for p in &points {
        c.f64(p.x);
        c.f64(p.y);
        c.f64(0.01);
    }
    c.len(0); // colors
    c.string(""); // texture_resource
    header(c, t); // texture: header, format, data
    c.string("");
    c.len(0);
    c.len(0); // uv_coordinates
    c.string(""); // text
    c.string(""); // mesh_resource
    c.string(""); // mesh_file: filename, data
    c.len(0);
    c.bool(false); // mesh_use_embedded_materials
}

/// Write every channel and message of the ROS 2 profile; messages per topic.
pub(super) fn write<W: Write + Seek>(
    out: &mut ::mcap::Writer<W>,
    rec: &Recording<'_>,
) -> Result<Vec<(String, u64)>, ::mcap::McapError> {
    let definitions = [marker_array_definition(), pose_array_definition()];
    let mut channels = Vec::new();
    for ((topic, ty), def) in ROS2_TOPICS.iter().zip(&definitions) {
        let schema_id = out.add_schema(ty, "ros2msg", def.as_bytes())?;
        channels.push(out.add_channel(schema_id, topic, "cdr", &BTreeMap::new())?);
    }
    let s = rec.scenario;
    let scale = phase_scale(rec.frames);
    let statics = static_shapes(s);
    for (k, f) in rec.frames.iter().enumerate() {
        let (bodies, discs) = robot_shapes(s, f, &scale);
        let mut c = Cdr::new();
        c.len(bodies.len() + discs.len() + statics.len());
        for (i, b) in bodies.iter().enumerate() {
            marker(&mut c, f.t, "robots", i as i32, b);
        }
        for (i, d) in discs.iter().enumerate() {
            marker(&mut c, f.t, "safety_discs", i as i32, d);
        }
        let mut ids: BTreeMap<&str, i32> = BTreeMap::new();
        for (ns, shape) in &statics {
            let id = ids.entry(ns).or_insert(0);
            marker(&mut c, f.t, ns, *id, shape);
            *id += 1;
        }
        let header_of = |channel| ::mcap::records::MessageHeader {
            channel_id: channel,
            sequence: k as u32,
            log_time: nanos(f.t),
            publish_time: nanos(f.t),
        };
        out.write_to_known_channel(&header_of(channels[0]), &c.into_bytes())?;
        let mut c = Cdr::new();
        header(&mut c, f.t);
        c.len(f.robots.len());
        for r in &f.robots {
            pose(&mut c, r.position, 0.0, heading(r.velocity));
        }
        out.write_to_known_channel(&header_of(channels[1]), &c.into_bytes())?;
    }
    let n = rec.frames.len() as u64;
    Ok(ROS2_TOPICS
        .iter()
        .map(|(t, _)| ((*t).to_string(), n))
        .collect())
}
