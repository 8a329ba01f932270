use super::*;
use phaseswarm_core::sim::{Recorder, Simulation};
use std::io::Cursor;

/// A short run of the narrow passage: its scenario and recording.
fn recorded() -> (Scenario, Vec<Frame>, Vec<SeriesRow>) {
    let mut s = phaseswarm_core::scenario::narrow_passage();
    s.duration = 1.0;
    s.output_every = 5;
    let mut sim = Simulation::new(&s).unwrap();
    let mut rec = Recorder::new(true);
    sim.run(&mut rec);
    (s, rec.frames, rec.series)
}

fn export(s: &Scenario, frames: &[Frame], series: &[SeriesRow], p: Profile) -> Vec<u8> {
    let meta = BTreeMap::from([("method".to_string(), s.method.name().to_string())]);
    let rec = Recording {
        scenario: s,
        frames,
        series,
        metadata: &meta,
    };
    let mut buf = Cursor::new(Vec::new());
    let report = write_mcap(&mut buf, &rec, p).unwrap();
    let bytes = buf.into_inner();
    let per_frame = frames.len() as u64;
    for (topic, n) in &report.topics {
        let expect = if topic == "/series" {
            series.len() as u64
        } else {
            per_frame
        };
        assert_eq!(*n, expect, "{topic}");
    }
    bytes
}

/// Messages by topic: (schema name, schema encoding, message encoding, [(log time, data)]).
type Topics = BTreeMap<String, (String, String, String, Vec<(u64, Vec<u8>)>)>;

fn read_back(bytes: &[u8]) -> Topics {
    let mut out: Topics = BTreeMap::new();
    for m in ::mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        let e = out.entry(m.channel.topic.clone()).or_insert_with(|| {
            (
                schema.name.clone(),
                schema.encoding.clone(),
                m.channel.message_encoding.clone(),
                Vec::new(),
            )
        });
        e.3.push((m.log_time, m.data.into_owned()));
    }
    out
}

#[test]
fn foxglove_files_read_back_with_the_foxglove_schemas() {
    let (s, frames, series) = recorded();
    assert_eq!(frames.len(), 11);
    let bytes = export(&s, &frames, &series, Profile::Foxglove);
    let summary = ::mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert_eq!(summary.channels.len(), FOXGLOVE_TOPICS.len());
    let topics = read_back(&bytes);
    assert_eq!(topics.len(), FOXGLOVE_TOPICS.len());
    for (topic, schema) in FOXGLOVE_TOPICS {
        let (name, enc, msg_enc, msgs) = &topics[topic];
        assert_eq!(
            (name.as_str(), enc.as_str(), msg_enc.as_str()),
            (schema, "jsonschema", "json")
        );
        let expect = if topic == "/series" {
            series.len()
        } else {
            frames.len()
        };
        assert_eq!(msgs.len(), expect, "{topic}");
        for (_, data) in msgs {
            let _: serde_json::Value = serde_json::from_slice(data).unwrap();
        }
    }
    // The robots' cylinders are at the recorded positions, stamped with the frame's time.
    let (_, _, _, scene) = &topics["/scene"];
    let k = 7;
    let v: serde_json::Value = serde_json::from_slice(&scene[k].1).unwrap();
    assert_eq!(scene[k].0, (frames[k].t * 1e9).round() as u64);
    let robots = &v["entities"][0];
    assert_eq!(robots["id"], "robots");
    assert_eq!(robots["frame_id"], WORLD_FRAME);
    let cyl = robots["cylinders"].as_array().unwrap();
    assert_eq!(cyl.len(), s.robots.len());
    for (c, r) in cyl.iter().zip(&frames[k].robots) {
        assert_eq!(c["pose"]["position"]["x"].as_f64().unwrap(), r.position.x);
        assert_eq!(c["pose"]["position"]["y"].as_f64().unwrap(), r.position.y);
        assert_eq!(
            c["size"]["x"].as_f64().unwrap(),
            0.5 * s.params.safety_distance
        );
    }
    // The leader is white, the followers coloured by relative phase.
    assert_eq!(cyl[s.leader]["color"]["r"], 1.0);
    assert_eq!(
        v["entities"][1]["cylinders"][0]["size"]["x"].as_f64(),
        Some(s.params.safety_distance)
    );
    // Static scene: a cube per rectangle, a line per wall segment; path, target, field.
    let (_, _, _, st) = &topics["/scene/static"];
    let v: serde_json::Value = serde_json::from_slice(&st[0].1).unwrap();
    let ids: Vec<&str> = v["entities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["obstacles", "path", "target", "field"]);
    let obst = &v["entities"][0];
    let count = |k: &str| obst[k].as_array().unwrap().len();
    let walls = s
        .obstacles
        .iter()
        .filter(|o| matches!(o, Obstacle::Segment { .. }))
        .count();
    assert!(walls > 0);
    assert_eq!(count("lines"), walls);
    assert_eq!(
        count("cubes") + count("cylinders") + count("lines"),
        s.obstacles.len()
    );
    assert_eq!(obst["lines"][0]["thickness"].as_f64(), Some(WALL_WIDTH));
    let (_, _, _, poses) = &topics["/robots"];
    let v: serde_json::Value = serde_json::from_slice(&poses[3].1).unwrap();
    assert_eq!(v["poses"].as_array().unwrap().len(), s.robots.len());
    assert_eq!(
        v["poses"][2]["position"]["x"].as_f64().unwrap(),
        frames[3].robots[2].position.x
    );
    let (_, _, _, tf) = &topics["/tf"];
    let v: serde_json::Value = serde_json::from_slice(&tf[10].1).unwrap();
    assert_eq!(
        (v["parent_frame_id"].as_str(), v["child_frame_id"].as_str()),
        (Some("world"), Some("leader"))
    );
    assert_eq!(
        v["translation"]["y"].as_f64().unwrap(),
        frames[10].robots[s.leader].position.y
    );
    let (_, _, _, rows) = &topics["/series"];
    let v: serde_json::Value = serde_json::from_slice(&rows[2].1).unwrap();
    assert_eq!(
        v["center_distance"].as_f64().unwrap(),
        series[2].center_distance
    );
    // The schema names the fields written.
    let sch = summary
        .schemas
        .values()
        .find(|x| x.name == "foxglove.SceneUpdate")
        .unwrap();
    let sch: serde_json::Value = serde_json::from_slice(&sch.data).unwrap();
    let entity = &sch["properties"]["entities"]["items"]["properties"];
    for f in [
        "timestamp",
        "frame_id",
        "id",
        "lifetime",
        "frame_locked",
        "cylinders",
        "cubes",
        "lines",
    ] {
        assert!(entity.get(f).is_some(), "{f}");
    }
}

/// A little-endian CDR reader for the tests.
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn new(b: &'a [u8]) -> Reader<'a> {
        assert_eq!(&b[..4], &[0, 1, 0, 0], "CDR_LE encapsulation");
        Reader { b, at: 4 }
    }
    fn align(&mut self, n: usize) {
        while (self.at - 4) % n != 0 {
            assert_eq!(self.b[self.at], 0, "padding is zero");
            self.at += 1;
        }
    }
    fn take(&mut self, n: usize) -> &'a [u8] {
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        s
    }
    fn u8(&mut self) -> u8 {
        self.take(1)[0]
    }
    fn u32(&mut self) -> u32 {
        self.align(4);
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn i32(&mut self) -> i32 {
        self.u32() as i32
    }
    fn f32(&mut self) -> f32 {
        self.align(4);
        f32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn f64(&mut self) -> f64 {
        self.align(8);
        f64::from_le_bytes(self.take(8).try_into().unwrap())
    }
    fn string(&mut self) -> String {
        let n = self.u32() as usize;
        let s = self.take(n);
        assert_eq!(s[n - 1], 0, "strings end with NUL");
        String::from_utf8(s[..n - 1].to_vec()).unwrap()
    }
    fn header(&mut self) -> (i32, u32, String) {
        (self.i32(), self.u32(), self.string())
    }
    fn pose(&mut self) -> [f64; 7] {
        std::array::from_fn(|_| self.f64())
    }
    fn done(&self) {
        assert_eq!(
            self.at,
            self.b.len(),
            "the message ends where its fields end"
        );
    }
}

/// Decode one Marker; (ns, id, type, pose, scale, color, points).
#[allow(clippy::type_complexity)]
fn read_marker(r: &mut Reader<'_>) -> (String, i32, i32, [f64; 7], [f64; 3], [f32; 4], usize) {
    r.header();
    let ns = r.string();
    let id = r.i32();
    let ty = r.i32();
    assert_eq!(r.i32(), 0, "action ADD");
    let pose = r.pose();
    let scale = [r.f64(), r.f64(), r.f64()];
    let color = [r.f32(), r.f32(), r.f32(), r.f32()];
    assert_eq!((r.i32(), r.u32()), (0, 0), "lifetime");
    assert_eq!(r.u8(), 0, "frame_locked");
    let points = r.u32() as usize;
    for _ in 0..3 * points {
        r.f64();
    }
    assert_eq!(r.u32(), 0, "colors");
    assert_eq!(r.string(), "");
    r.header();
    assert_eq!(r.string(), "");
    assert_eq!(r.u32(), 0, "texture data");
    assert_eq!(r.u32(), 0, "uv_coordinates");
    assert_eq!(r.string(), "", "text");
    assert_eq!(r.string(), "", "mesh_resource");
    assert_eq!(r.string(), "", "mesh_file.filename");
    assert_eq!(r.u32(), 0, "mesh_file.data");
    assert_eq!(r.u8(), 0, "mesh_use_embedded_materials");
    (ns, id, ty, pose, scale, color, points)
}

#[test]
fn ros2_files_decode_as_pose_arrays_and_marker_arrays() {
    let (s, frames, series) = recorded();
    let bytes = export(&s, &frames, &series, Profile::Ros2);
    let header = ::mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    match header {
        ::mcap::records::Record::Header(h) => assert_eq!(h.profile, "ros2"),
        other => panic!("the file starts with {other:?}"),
    }
    let topics = read_back(&bytes);
    assert_eq!(topics.len(), 2);
    for (topic, ty) in ROS2_TOPICS {
        let (name, enc, msg_enc, msgs) = &topics[topic];
        assert_eq!(
            (name.as_str(), enc.as_str(), msg_enc.as_str()),
            (ty, "ros2msg", "cdr")
        );
        assert_eq!(msgs.len(), frames.len());
    }
    for (k, (t, data)) in topics["/poses"].3.iter().enumerate() {
        let f = &frames[k];
        assert_eq!(*t, (f.t * 1e9).round() as u64);
        let mut r = Reader::new(data);
        let (sec, nsec, frame) = r.header();
        assert_eq!(sec as u64 * 1_000_000_000 + nsec as u64, *t);
        assert_eq!(frame, "world");
        assert_eq!(r.u32() as usize, s.robots.len());
        for rob in &f.robots {
            let p = r.pose();
            assert_eq!((p[0], p[1], p[2]), (rob.position.x, rob.position.y, 0.0));
            let norm: f64 = p[3..].iter().map(|q| q * q).sum();
            assert!((norm - 1.0).abs() < 1e-12);
            if rob.velocity.norm() > 1e-6 {
                let yaw = 2.0 * p[5].atan2(p[6]);
                let want = rob.velocity.y.atan2(rob.velocity.x);
                assert!((yaw - want).sin().abs() < 1e-9, "heading {yaw} vs {want}");
            }
        }
        r.done();
    }
    for (k, (_, data)) in topics["/markers"].3.iter().enumerate() {
        let mut r = Reader::new(data);
        let n = r.u32() as usize;
        let markers: Vec<_> = (0..n).map(|_| read_marker(&mut r)).collect();
        r.done();
        let robots: Vec<_> = markers.iter().filter(|m| m.0 == "robots").collect();
        assert_eq!(robots.len(), s.robots.len());
        for (m, rob) in robots.iter().zip(&frames[k].robots) {
            assert_eq!(m.2, 3, "CYLINDER");
            assert_eq!((m.3[0], m.3[1]), (rob.position.x, rob.position.y));
        }
        assert_eq!(
            markers.iter().filter(|m| m.0 == "safety_discs").count(),
            s.robots.len()
        );
        assert_eq!(
            markers.iter().filter(|m| m.0 == "obstacles").count(),
            s.obstacles.len()
        );
        let path = markers.iter().find(|m| m.0 == "path").unwrap();
        assert_eq!(path.2, 4, "LINE_STRIP");
        assert!(path.6 >= 2);
    }
    let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
    let pa = summary
        .schemas
        .values()
        .find(|x| x.name == "geometry_msgs/msg/PoseArray")
        .unwrap();
    let text = std::str::from_utf8(&pa.data).unwrap();
    assert!(text.starts_with("std_msgs/Header header\ngeometry_msgs/Pose[] poses\n"));
    assert!(text.contains("\nMSG: geometry_msgs/Quaternion\n"));
}

#[test]
fn every_obstacle_shape_is_drawn() {
    let mut s = phaseswarm_core::scenario::narrow_passage();
    s.obstacles = vec![
        Obstacle::Circle {
            center: Vec2::new(1.0, 2.0),
            radius: 0.5,
        },
        Obstacle::Segment {
            a: Vec2::new(0.0, 0.0),
            b: Vec2::new(1.0, 0.0),
        },
        Obstacle::Polygon {
            vertices: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(0.0, 1.0),
            ],
        },
        Obstacle::Rect {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(2.0, 1.0),
        },
    ];
    let shapes = static_shapes(&s);
    assert!(matches!(shapes[0].1, Shape::Cylinder { diameter, .. } if diameter == 1.0));
    assert!(matches!(&shapes[1].1, Shape::Line { points, closed: false, .. } if points.len() == 2));
    assert!(matches!(&shapes[2].1, Shape::Line { points, closed: true, .. } if points.len() == 3));
    assert!(matches!(shapes[3].1, Shape::Box { size, .. } if size == Vec2::new(2.0, 1.0)));
    assert_eq!(shapes.len(), 4 + 3);
}

#[test]
fn bad_recordings_are_errors() {
    let (s, frames, series) = recorded();
    let meta = BTreeMap::new();
    let write = |frames: &[Frame], series: &[SeriesRow]| {
        let rec = Recording {
            scenario: &s,
            frames,
            series,
            metadata: &meta,
        };
        write_mcap(Cursor::new(Vec::new()), &rec, Profile::Foxglove).map(|_| ())
    };
    assert!(write(&frames, &series).is_ok());
    let e = write(&[], &series).unwrap_err().to_string();
    assert!(e.contains("no frames"), "{e}");
    let mut short = frames.clone();
    short[2].robots.pop();
    let e = write(&short, &series).unwrap_err().to_string();
    assert!(e.contains("robots"), "{e}");
    let mut back = frames.clone();
    back.swap(1, 2);
    let e = write(&back, &series).unwrap_err().to_string();
    assert!(e.contains("increasing"), "{e}");
    let mut rows = series.clone();
    rows[1].t = f64::NAN;
    assert!(write(&frames, &rows).is_err());
}
