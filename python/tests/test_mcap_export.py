"""`phaseswarm export --format mcap` read back by the ecosystems' own readers: the `mcap`
Python reader for the Foxglove profile (every message parsed as JSON, the schemas' field
names checked), and `rosbags` (a ROS-free ROS 2 bag reader) for the ROS 2 profile, every
message deserialized both with the definitions stored in the file and with ROS 2 Humble's."""

from __future__ import annotations

import csv
import json
import subprocess
from pathlib import Path

import pytest

from conftest import ROOT

mcap_reader = pytest.importorskip("mcap.reader", reason="pip install mcap (the MCAP Python reader)")
rosbags_highlevel = pytest.importorskip("rosbags.highlevel", reason="pip install rosbags")
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

FOXGLOVE_TOPICS = {
    "/scene": "foxglove.SceneUpdate",
    "/scene/static": "foxglove.SceneUpdate",
    "/robots": "foxglove.PosesInFrame",
    "/tf": "foxglove.FrameTransform",
    "/series": "phaseswarm.Series",
}
ROS2_TOPICS = {
    "/markers": "visualization_msgs/msg/MarkerArray",
    "/poses": "geometry_msgs/msg/PoseArray",
}


@pytest.fixture(scope="module")
def run_dir(cli, tmp_path_factory) -> Path:
    """The narrow passage (cbf-robust, 30 s), run by the CLI."""
    tmp = tmp_path_factory.mktemp("mcap")
    text = (ROOT / "scenarios" / "narrow-passage.toml").read_text(encoding="utf-8")
    assert "duration = 200.0" in text
    scen = tmp / "short.toml"
    scen.write_text(text.replace("duration = 200.0", "duration = 30.0"), encoding="utf-8")
    out = tmp / "run"
    subprocess.run(
        [str(cli), "run", str(scen), "--method", "cbf-robust", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    return out


def frames_of(run: Path) -> list[list[dict]]:
    """trajectories.csv as frames of robot rows."""
    frames: list[list[dict]] = []
    with open(run / "trajectories.csv", newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            if row["robot"] == "0":
                frames.append([])
            frames[-1].append(row)
    return frames


def export(cli, run: Path, profile: str) -> Path:
    out = run / f"{profile}.mcap"
    subprocess.run(
        [str(cli), "export", str(run), "--format", "mcap", "--profile", profile, "--out", str(out)],
        check=True,
        capture_output=True,
    )
    return out


def test_foxglove_profile_reads_back_with_the_mcap_reader(cli, run_dir):
    path = export(cli, run_dir, "foxglove")
    frames = frames_of(run_dir)
    with open(run_dir / "series.csv", newline="", encoding="utf-8") as f:
        series = list(csv.DictReader(f))
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == set(FOXGLOVE_TOPICS)
        for topic, schema_name in FOXGLOVE_TOPICS.items():
            c = channels[topic]
            schema = summary.schemas[c.schema_id]
            assert (schema.name, schema.encoding, c.message_encoding) == (schema_name, "jsonschema", "json")
            json.loads(schema.data)
        counts = summary.statistics.channel_message_counts
        for topic, c in channels.items():
            assert counts[c.id] == (len(series) if topic == "/series" else len(frames)), topic
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["phaseswarm"]["method"] == "cbf-robust"
        by_topic: dict[str, list] = {t: [] for t in FOXGLOVE_TOPICS}
        for _schema, channel, message in reader.iter_messages(log_time_order=True):
            by_topic[channel.topic].append((message.log_time, json.loads(message.data)))
    scenes = by_topic["/scene"]
    assert len(scenes) == len(frames)
    for (log_time, scene), frame in zip(scenes, frames):
        t = float(frame[0]["t"])
        assert log_time == round(t * 1e9)
        robots = scene["entities"][0]
        assert robots["id"] == "robots" and robots["frame_id"] == "world"
        assert robots["timestamp"]["sec"] * 10**9 + robots["timestamp"]["nsec"] == log_time
        cylinders = robots["cylinders"]
        assert len(cylinders) == len(frame)
        for cyl, row in zip(cylinders, frame):
            assert cyl["pose"]["position"]["x"] == pytest.approx(float(row["x"]), abs=0, rel=1e-15)
            assert cyl["pose"]["position"]["y"] == pytest.approx(float(row["y"]), abs=0, rel=1e-15)
            assert set(cyl) == {"pose", "size", "bottom_scale", "top_scale", "color"}
            assert set(cyl["color"]) == {"r", "g", "b", "a"}
    static = by_topic["/scene/static"][0][1]
    assert [e["id"] for e in static["entities"]] == ["obstacles", "path", "target", "field"]
    for _, poses in by_topic["/robots"]:
        assert poses["frame_id"] == "world" and len(poses["poses"]) == len(frames[0])
        for p in poses["poses"]:
            q = p["orientation"]
            assert q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2 + q["w"] ** 2 == pytest.approx(1.0)
    for _, tf in by_topic["/tf"]:
        assert set(tf) == {"timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"}
    rows = [r for _, r in by_topic["/series"]]
    assert [r["t"] for r in rows] == [float(r["t"]) for r in series]
    assert rows[-1]["center_distance"] == pytest.approx(float(series[-1]["center_distance"]))


def test_ros2_profile_deserializes_with_rosbags(cli, run_dir):
    path = export(cli, run_dir, "ros2")
    frames = frames_of(run_dir)
    humble = get_typestore(Stores.ROS2_HUMBLE)
    from_file = get_typestore(Stores.EMPTY)
    with rosbags_highlevel.AnyReader([path]) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert {t: c.msgtype for t, c in topics.items()} == ROS2_TOPICS
        for c in reader.connections:
            assert c.msgdef.data
            from_file.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        counts = {t: 0 for t in ROS2_TOPICS}
        for connection, timestamp, raw in reader.messages():
            msg = humble.deserialize_cdr(raw, connection.msgtype)
            again = from_file.deserialize_cdr(raw, connection.msgtype)
            k = counts[connection.topic]
            counts[connection.topic] += 1
            frame = frames[k]
            t = float(frame[0]["t"])
            assert timestamp == round(t * 1e9)
            if connection.topic == "/poses":
                assert msg.header.frame_id == "world"
                assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == timestamp
                assert len(msg.poses) == len(frame)
                for pose, p2, row in zip(msg.poses, again.poses, frame):
                    assert pose.position.x == float(row["x"]) == p2.position.x
                    assert pose.position.y == float(row["y"]) == p2.position.y
            else:
                ns = [m.ns for m in msg.markers]
                assert ns.count("robots") == len(frame)
                assert ns.count("safety_discs") == len(frame)
                assert "path" in ns and "target" in ns and "obstacles" in ns
                robots = [m for m in msg.markers if m.ns == "robots"]
                assert [m.id for m in robots] == list(range(len(frame)))
                for m, row in zip(robots, frame):
                    assert m.type == 3 and m.action == 0 and m.header.frame_id == "world"
                    assert m.pose.position.x == float(row["x"])
                assert [m.ns for m in again.markers] == ns
    assert counts == {t: len(frames) for t in ROS2_TOPICS}


def test_export_errors_leave_no_file(cli, tmp_path):
    missing = subprocess.run(
        [str(cli), "export", str(tmp_path / "nowhere")], capture_output=True, text=True
    )
    assert missing.returncode == 2
    assert "does not exist" in missing.stderr
    assert list(tmp_path.iterdir()) == []
