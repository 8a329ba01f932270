//! The Foxglove profile: JSON messages with the Foxglove schemas (field names as in
//! `foxglove.SceneUpdate`, `foxglove.PosesInFrame`, `foxglove.FrameTransform`), each channel
//! carrying a JSON Schema of the fields written.

use super::{
    FOXGLOVE_TOPICS, LEADER_FRAME, Recording, Rgba, Shape, WORLD_FRAME, heading, nanos,
    phase_scale, robot_shapes, sec_nsec, static_shapes,
};
use phaseswarm_core::Vec2;
use serde_json::{Map, Value, json};
use std::collections::BTreeMap;
use std::io::{Seek, Write};

// --- JSON Schemas of the fields written -------------------------------------------------------

fn number() -> Value {
    json!({"type": "number"})
}

fn integer() -> Value {
    json!({"type": "integer"})
}

fn object(title: &str, fields: &[(&str, Value)]) -> Value {
    let mut props = Map::new();
    for (k, v) in fields {
        props.insert((*k).to_string(), v.clone());
    }
    let required: Vec<&str> = fields.iter().map(|(k, _)| *k).collect();
    json!({"title": title, "type": "object", "properties": props, "required": required})
}

fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}

fn time() -> Value {
    object("time", &[("sec", integer()), ("nsec", integer())])
}

fn vector3(title: &str) -> Value {
    object(title, &[("x", number()), ("y", number()), ("z", number())])
}

fn quaternion() -> Value {
    object(
        "foxglove.Quaternion",
        &[
            ("x", number()),
            ("y", number()),
            ("z", number()),
            ("w", number()),
        ],
    )
}

fn pose() -> Value {
    object(
        "foxglove.Pose",
        &[
            ("position", vector3("foxglove.Vector3")),
            ("orientation", quaternion()),
        ],
    )
}

fn color() -> Value {
    object(
        "foxglove.Color",
        &[
            ("r", number()),
            ("g", number()),
            ("b", number()),
            ("a", number()),
        ],
    )
}

fn scene_update_schema() -> Value {
    let cube = object(
        "foxglove.CubePrimitive",
        &[
            ("pose", pose()),
            ("size", vector3("foxglove.Vector3")),
            ("color", color()),
        ],
    );
    let cylinder = object(
        "foxglove.CylinderPrimitive",
        &[
            ("pose", pose()),
            ("size", vector3("foxglove.Vector3")),
            ("bottom_scale", number()),
            ("top_scale", number()),
            ("color", color()),
        ],
    );
    let line = object(
        "foxglove.LinePrimitive",
        &[
            (
                "type",
                json!({"title": "foxglove.LineType", "type": "integer", "minimum": 0, "maximum": 2}),
            ),
            ("pose", pose()),
            ("thickness", number()),
            ("scale_invariant", json!({"type": "boolean"})),
            ("points", array(vector3("foxglove.Point3"))),
            ("color", color()),
            ("colors", array(color())),
            ("indices", array(integer())),
        ],
    );
    let key_value = object(
        "foxglove.KeyValuePair",
        &[
            ("key", json!({"type": "string"})),
            ("value", json!({"type": "string"})),
        ],
    );
    // Kinds of primitive this writer never uses: arrays of objects, always empty.
    let unused = || array(json!({"type": "object"}));
    let entity = object(
        "foxglove.SceneEntity",
        &[
            ("timestamp", time()),
            ("frame_id", json!({"type": "string"})),
            ("id", json!({"type": "string"})),
            (
                "lifetime",
                object("duration", &[("sec", integer()), ("nsec", integer())]),
            ),
            ("frame_locked", json!({"type": "boolean"})),
            ("metadata", array(key_value)),
            ("arrows", unused()),
            ("cubes", array(cube)),
            ("spheres", unused()),
            ("cylinders", array(cylinder)),
            ("lines", array(line)),
            ("triangles", unused()),
            ("texts", unused()),
            ("models", unused()),
        ],
    );
    let deletion = object(
        "foxglove.SceneEntityDeletion",
        &[
            ("timestamp", time()),
            ("type", integer()),
            ("id", json!({"type": "string"})),
        ],
    );
    object(
        "foxglove.SceneUpdate",
        &[("deletions", array(deletion)), ("entities", array(entity))],
    )
}

fn poses_in_frame_schema() -> Value {
    object(
        "foxglove.PosesInFrame",
        &[
            ("timestamp", time()),
            ("frame_id", json!({"type": "string"})),
            ("poses", array(pose())),
        ],
    )
}

fn frame_transform_schema() -> Value {
    object(
        "foxglove.FrameTransform",
        &[
            ("timestamp", time()),
            ("parent_frame_id", json!({"type": "string"})),
            ("child_frame_id", json!({"type": "string"})),
            ("translation", vector3("foxglove.Vector3")),
            ("rotation", quaternion()),
        ],
    )
}

fn series_schema() -> Value {
    let nullable = || json!({"type": ["number", "null"]});
    object(
        "phaseswarm.Series",
        &[
            ("t", number()),
            ("min_pair_distance", nullable()),
            ("min_obstacle_clearance", nullable()),
            ("center_distance", nullable()),
            ("mean_speed", nullable()),
            ("followers_ahead", integer()),
        ],
    )
}

// --- Messages ---------------------------------------------------------------------------------

fn stamp(t: f64) -> Value {
    let (sec, nsec) = sec_nsec(t);
    json!({"sec": sec, "nsec": nsec})
}

fn rgba(c: Rgba) -> Value {
    json!({"r": c.0, "g": c.1, "b": c.2, "a": c.3})
}

fn point(p: Vec2, z: f64) -> Value {
    json!({"x": p.x, "y": p.y, "z": z})
}

fn pose_at(p: Vec2, z: f64, q: [f64; 4]) -> Value {
    json!({"position": point(p, z), "orientation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}})
}

const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

/// A scene entity holding `shapes`, as cubes, cylinders and lines.
fn entity(id: &str, t: f64, shapes: &[Shape]) -> Value {
    let (mut cubes, mut cylinders, mut lines) = (Vec::new(), Vec::new(), Vec::new());
    for s in shapes {
        match s {
            Shape::Box {
                center,
                size,
                height,
                color,
            } => cubes.push(json!({
                "pose": pose_at(*center, 0.5 * height, IDENTITY),
                "size": {"x": size.x, "y": size.y, "z": height},
                "color": rgba(*color),
            })),
            Shape::Cylinder {
                center,
                diameter,
                height,
                color,
            } => cylinders.push(json!({
                "pose": pose_at(*center, 0.5 * height, IDENTITY),
                "size": {"x": diameter, "y": diameter, "z": height},
                "bottom_scale": 1.0,
                "top_scale": 1.0,
                "color": rgba(*color),
            })),
            Shape::Line {
                points,
                closed,
                width,
                color,
            } => lines.push(json!({
                "type": if *closed { 1 } else { 0 },
                "pose": pose_at(Vec2::new(0.0, 0.0), 0.0, IDENTITY),
                "thickness": width,
                "scale_invariant": false,
                "points": points.iter().map(|p| point(*p, 0.01)).collect::<Vec<_>>(),
                "color": rgba(*color),
                "colors": [],
                "indices": [],
            })),
        }
    }
    json!({
        "timestamp": stamp(t),
        "frame_id": WORLD_FRAME,
        "id": id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": false,
        "metadata": [],
        "arrows": [],
        "cubes": cubes,
        "spheres": [],
        "cylinders": cylinders,
        "lines": lines,
        "triangles": [],
        "texts": [],
        "models": [],
    })
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// Write every channel and message of the Foxglove profile; messages per topic.
pub(super) fn write<W: Write + Seek>(
    out: &mut ::mcap::Writer<W>,
    rec: &Recording<'_>,
) -> Result<Vec<(String, u64)>, ::mcap::McapError> {
    let schemas = [
        scene_update_schema(),
        scene_update_schema(),
        poses_in_frame_schema(),
        frame_transform_schema(),
        series_schema(),
    ];
    let mut channels = Vec::new();
    for ((topic, schema_name), schema) in FOXGLOVE_TOPICS.iter().zip(&schemas) {
        let text = serde_json::to_vec(schema).expect("a JSON value serializes");
        let schema_id = out.add_schema(schema_name, "jsonschema", &text)?;
        channels.push(out.add_channel(schema_id, topic, "json", &BTreeMap::new())?);
    }
    let mut counts = vec![0u64; channels.len()];
    let mut put = |out: &mut ::mcap::Writer<W>, k: usize, t: f64, v: &Value| {
        let data = serde_json::to_vec(v).expect("a JSON value serializes");
        let header = ::mcap::records::MessageHeader {
            channel_id: channels[k],
            sequence: counts[k] as u32,
            log_time: nanos(t),
            publish_time: nanos(t),
        };
        counts[k] += 1;
        out.write_to_known_channel(&header, &data)
    };

    let s = rec.scenario;
    let scale = phase_scale(rec.frames);
    let statics = static_shapes(s);
    let mut series = rec.series.iter().peekable();
    for f in rec.frames {
        // Series rows up to this frame's time first, so that messages stay in time order.
        while let Some(r) = series.next_if(|r| r.t <= f.t) {
            put(out, 4, r.t, &series_row(r))?;
        }
        let (bodies, discs) = robot_shapes(s, f, &scale);
        let scene = json!({
            "deletions": [],
            "entities": [entity("robots", f.t, &bodies), entity("safety-discs", f.t, &discs)],
        });
        put(out, 0, f.t, &scene)?;
        let mut groups: Vec<(&str, Vec<Shape>)> = Vec::new();
        for (group, shape) in &statics {
            match groups.iter_mut().find(|(g, _)| g == group) {
                Some((_, v)) => v.push(shape.clone()),
                None => groups.push((group, vec![shape.clone()])),
            }
        }
        let entities: Vec<Value> = groups.iter().map(|(g, v)| entity(g, f.t, v)).collect();
        put(out, 1, f.t, &json!({"deletions": [], "entities": entities}))?;
        let poses: Vec<Value> = f
            .robots
            .iter()
            .map(|r| pose_at(r.position, 0.0, heading(r.velocity)))
            .collect();
        put(
            out,
            2,
            f.t,
            &json!({"timestamp": stamp(f.t), "frame_id": WORLD_FRAME, "poses": poses}),
        )?;
        let lead = &f.robots[f.leader];
        let q = heading(lead.velocity);
        put(
            out,
            3,
            f.t,
            &json!({
                "timestamp": stamp(f.t),
                "parent_frame_id": WORLD_FRAME,
                "child_frame_id": LEADER_FRAME,
                "translation": point(lead.position, 0.0),
                "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
            }),
        )?;
    }
    for r in series {
        put(out, 4, r.t, &series_row(r))?;
    }
    Ok(FOXGLOVE_TOPICS
        .iter()
        .zip(counts)
        .map(|((t, _), n)| ((*t).to_string(), n))
        .collect())
}

fn series_row(r: &phaseswarm_core::SeriesRow) -> Value {
    json!({
        "t": r.t,
        "min_pair_distance": finite_or_null(r.min_pair_distance),
        "min_obstacle_clearance": finite_or_null(r.min_obstacle_clearance),
        "center_distance": finite_or_null(r.center_distance),
        "mean_speed": finite_or_null(r.mean_speed),
        "followers_ahead": r.followers_ahead,
    })
}
