"""Export to a ROS 2 bag (datasets/ros2_bag.py) and the `export` command
(pipelines/export_stage.py): the bag read back with rosbags' AnyReader and
with the mcap library equals the canonical MCAP's realisation exactly."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from mrslam.core.streams import Dataset, Odometry, RobotDetections, Scans
from mrslam.datasets import mcap_io
from mrslam.datasets.ros2_bag import CLOCK_PERIOD_NS, read_ros2_bag, write_ros2_bag, yaw_quaternions
from mrslam.pipelines import cli
from mrslam.pipelines.export_stage import add_parser
from mrslam.records import mcap_types
from mrslam.records.errors import ConfigError, DataError, MissingFileError

from helpers import toy_dataset


def edge_cases(ds: Dataset) -> Dataset:
    """The toy dataset with what an export must keep: beams without return
    (+inf), unknown velocities (NaN), several detections at one instant."""
    rs = ds.robots["robot1"]
    ranges = rs.scans.ranges.copy()
    ranges[::3, ::4] = np.inf
    rs.scans = Scans(
        t=rs.scans.t,
        ranges=ranges,
        angle_min=rs.scans.angle_min,
        angle_increment=rs.scans.angle_increment,
        range_min=rs.scans.range_min,
        range_max=rs.scans.range_max,
    )
    rs.odom.twist[::5] = np.nan
    d = rs.detections
    t = d.t.copy()
    t[1] = t[0]
    rs.detections = RobotDetections(t=t, robot=d.robot, range=d.range, bearing=d.bearing, heading=d.heading)
    return ds


@pytest.fixture(scope="module")
def canonical(tmp_path_factory) -> Path:
    """A two-robot realisation as a canonical MCAP."""
    return mcap_io.write_dataset(tmp_path_factory.mktemp("mcap") / "toy.mcap", edge_cases(toy_dataset()))


@pytest.fixture(scope="module")
def bag(canonical, tmp_path_factory) -> Path:
    return write_ros2_bag(tmp_path_factory.mktemp("bag") / "ros2", mcap_io.read_dataset(canonical))


def read_all(bag: Path) -> dict[str, list[tuple[int, object]]]:
    """Every message of the bag, deserialised by AnyReader from the bag's own
    definitions, by topic: (bag time ns, message)."""
    out: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([bag]) as reader:
        for conn, ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ns, reader.deserialize(raw, conn.msgtype)))
    return out


def ns_of(t: np.ndarray) -> np.ndarray:
    return np.array([mcap_types.stamp_ns(float(v)) for v in t], dtype=np.int64)


def test_the_bag_read_back_equals_the_canonical_realisation_exactly(canonical, bag):
    ds = mcap_io.read_dataset(canonical)
    assert_same_streams(ds, read_ros2_bag(bag))
    assert np.isinf(ds.robots["robot1"].scans.ranges).any() and np.isnan(ds.robots["robot1"].odom.twist).any()


def test_vicon_lab_exports_to_a_bag_read_back_exactly_every_message_deserialised(tmp_path):
    """The simulated lab recording (realisation 1) as the workflow converts it."""
    raw, mcap = tmp_path / "raw", tmp_path / "r1.mcap"
    assert cli.main(["simulate", "--dataset", "vicon_lab", "--realisation", "1", "--out", str(raw)]) == 0
    assert cli.main(["convert", "--dataset", "vicon_lab", "--raw", str(raw), "--out", str(mcap)]) == 0
    ds = mcap_io.read_dataset(mcap)
    bag = write_ros2_bag(tmp_path / "ros2", ds)
    assert_same_streams(ds, read_ros2_bag(bag))
    msgs = read_all(bag)  # every message deserialised from the bag's own definitions
    for r in ds.robot_names():
        assert len(msgs[f"/{r}/scan"]) == len(ds.robots[r].scans) and len(msgs[f"/{r}/odom"]) == len(ds.robots[r].odom)
    assert len(msgs["/tf"]) == sum(len(rs.odom) for rs in ds.robots.values())


def assert_same_streams(ds: Dataset, back: Dataset) -> None:
    """Every stream of `ds` in `back`, exactly; no ground truth in `back`."""
    assert (back.name, back.realisation) == (ds.name, ds.realisation)
    assert back.robot_names() == ds.robot_names()
    for r in ds.robot_names():
        a, b = ds.robots[r], back.robots[r]
        # times to the nanosecond, as float64 seconds identical to the canonical reader's
        np.testing.assert_array_equal(ns_of(b.odom.t), ns_of(a.odom.t))
        np.testing.assert_array_equal(b.odom.t, a.odom.t)
        np.testing.assert_array_equal(b.odom.pose, a.odom.pose)  # headings to the bit
        np.testing.assert_array_equal(b.odom.twist, a.odom.twist)  # NaN kept
        np.testing.assert_array_equal(b.scans.t, a.scans.t)
        assert b.scans.ranges.dtype == np.float32
        np.testing.assert_array_equal(b.scans.ranges, a.scans.ranges)  # +inf kept
        np.testing.assert_array_equal(b.scans.angles, a.scans.angles)
        for name in ("angle_min", "angle_increment", "range_min", "range_max"):
            assert getattr(b.scans, name) == getattr(a.scans, name), name
        for kind, names in (
            ("detections", ("t", "robot", "range", "bearing", "heading")),
            ("landmarks", ("t", "landmark_id", "range", "bearing")),
        ):
            assert (getattr(b, kind) is None) == (getattr(a, kind) is None), kind
            for name in names if getattr(a, kind) is not None else ():
                np.testing.assert_array_equal(getattr(getattr(b, kind), name), getattr(getattr(a, kind), name))
        assert b.ground_truth is None
    assert back.landmark_map is None and back.grid_map is None


def test_every_message_deserialises_and_the_frames_are_as_documented(canonical, bag):
    ds = mcap_io.read_dataset(canonical)
    msgs = read_all(bag)
    robots = ds.robot_names()
    expected = {"/clock", "/tf", "/tf_static"} | {
        f"/{r}/{t}" for r in robots for t in ("odom", "scan", "robot_detections", "landmarks")
    }
    assert set(msgs) == expected  # no ground truth, no true map or landmarks
    assert not any("ground_truth" in t or t.startswith("/world") for t in msgs)
    for topic, items in msgs.items():
        times = [ns for ns, _ in items]
        assert times == sorted(times), topic
        for ns, m in items:
            if hasattr(m, "header"):
                assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == ns, topic
    for r in robots:
        odom = msgs[f"/{r}/odom"]
        assert {(m.header.frame_id, m.child_frame_id) for _, m in odom} == {(f"{r}/odom", f"{r}/base_link")}
        assert {m.header.frame_id for _, m in msgs[f"/{r}/scan"]} == {f"{r}/laser"}
        for kind in ("robot_detections", "landmarks"):
            assert {m.header.frame_id for _, m in msgs[f"/{r}/{kind}"]} == {f"{r}/base_link"}
        # /tf: odom -> base_link at every odometry message (full rate), the odometry's pose
        tf = [(ns, m.transforms[0]) for ns, m in msgs["/tf"] if m.transforms[0].child_frame_id == f"{r}/base_link"]
        assert len(tf) == len(ds.robots[r].odom) == len(odom)
        for (ns, tr), (ns_odom, o) in zip(tf, odom, strict=True):
            assert ns == ns_odom and tr.header.frame_id == f"{r}/odom"
            p = o.pose.pose
            assert (tr.transform.translation.x, tr.transform.translation.y) == (p.position.x, p.position.y)
            assert (tr.transform.rotation.z, tr.transform.rotation.w) == (p.orientation.z, p.orientation.w)
    assert len(msgs["/tf"]) == sum(len(ds.robots[r].odom) for r in robots)
    # /tf_static: one message, each laser on its robot with the identity (no mounting recorded)
    ((ns_static, static),) = msgs["/tf_static"]
    first = min(ns for items in msgs.values() for ns, _ in items if items is not msgs["/clock"])
    assert ns_static == first
    mounts = {(t.header.frame_id, t.child_frame_id): t.transform for t in static.transforms}
    assert set(mounts) == {(f"{r}/base_link", f"{r}/laser") for r in robots}
    for tr in mounts.values():
        assert (tr.translation.x, tr.translation.y, tr.translation.z) == (0.0, 0.0, 0.0)
        assert (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w) == (0.0, 0.0, 0.0, 1.0)
    # /clock: every 10 ms, from at or before the first message to at or after the last
    clock = np.array([m.clock.sec * 10**9 + m.clock.nanosec for _, m in msgs["/clock"]])
    assert [ns for ns, _ in msgs["/clock"]] == clock.tolist()
    assert np.all(np.diff(clock) == CLOCK_PERIOD_NS) and clock[0] % CLOCK_PERIOD_NS == 0
    last = max(ns for items in msgs.values() for ns, _ in items if items is not msgs["/clock"])
    assert clock[0] <= first < clock[0] + CLOCK_PERIOD_NS and clock[-1] - CLOCK_PERIOD_NS < last <= clock[-1]


def test_metadata_yaml_describes_an_mcap_bag_with_a_latched_tf_static(bag):
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap" and info["version"] == 8
    assert info["relative_file_paths"] == ["ros2.mcap"] and (bag / "ros2.mcap").is_file()
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "ros2.mcap"]
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    counts = {topic: len(items) for topic, items in read_all(bag).items()}
    assert {t: v["message_count"] for t, v in topics.items()} == counts
    assert info["message_count"] == sum(counts.values())
    for topic, entry in topics.items():
        (qos,) = yaml.safe_load(entry["topic_metadata"]["offered_qos_profiles"])
        # rmw values: reliability 1 reliable; durability 1 transient_local, 2 volatile
        assert qos["reliability"] == 1, topic
        assert qos["durability"] == (1 if topic == "/tf_static" else 2), topic
        assert entry["topic_metadata"]["serialization_format"] == "cdr"
    assert info["custom_data"]["mrslam.dataset"] == "toy" and info["custom_data"]["mrslam.realisation"] == "1"


def test_a_second_decoder_reads_every_message_from_the_embedded_schemas(bag):
    """The mcap library's ROS 2 decoder (as Foxglove and the rosbag2 MCAP
    plugin read the storage): same messages, chunks and summary consistent."""
    with open(bag / "ros2.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        n = sum(1 for _ in reader.iter_decoded_messages(log_time_order=False))
    assert n == summary.statistics.message_count == sum(len(v) for v in read_all(bag).values())
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())


def test_a_radish_split_exports_to_a_bag_exactly(data_root, tmp_path):
    from mrslam.datasets import registry
    from mrslam.datasets.convert import build

    path = mcap_io.write_dataset(tmp_path / "intel.mcap", build(registry.load_entry("intel"), data_root))
    ds = mcap_io.read_dataset(path)
    back = read_ros2_bag(write_ros2_bag(tmp_path / "ros2", ds))
    for r in ds.robot_names():
        a, b = ds.robots[r], back.robots[r]
        for stream, names in (
            ("odom", ("t", "pose", "twist")),
            ("scans", ("t", "ranges")),
            ("detections", ("t", "robot", "range", "bearing", "heading")),
        ):
            for name in names:
                np.testing.assert_array_equal(getattr(getattr(b, stream), name), getattr(getattr(a, stream), name))
    assert len(read_all(tmp_path / "ros2")["/tf"]) == sum(len(rs.odom) for rs in ds.robots.values())


def test_headings_as_the_canonical_reader_decodes_them_come_back_to_the_bit():
    raw = np.random.default_rng(5).uniform(-np.pi, np.pi, 20000)
    raw = np.concatenate([raw, [-np.pi, 0.0, np.nextafter(np.pi, 0), 1e-300]])
    # every heading of a canonical MCAP is a decoded one
    theta = np.array([mcap_types.quat_to_yaw(*mcap_types.yaw_to_quat(float(a))) for a in raw])
    qz, qw = yaw_quaternions(theta)
    np.testing.assert_array_equal(mcap_types.quat_to_yaw(0.0, 0.0, qz, qw), theta)
    np.testing.assert_allclose(qz * qz + qw * qw, 1.0, atol=4e-16)
    plain = mcap_types.quat_to_yaw(0.0, 0.0, np.sin(theta / 2), np.cos(theta / 2))
    assert np.any(plain != theta)  # what the search is for
    # any other heading: within an ulp (no unit quaternion about z decodes to some doubles)
    qz, qw = yaw_quaternions(raw)
    np.testing.assert_allclose(mcap_types.quat_to_yaw(0.0, 0.0, qz, qw), raw, rtol=0, atol=4.5e-16)


def test_a_failed_write_keeps_the_bag_that_was_there(bag, tmp_path):
    dest = tmp_path / "ros2"
    write_ros2_bag(dest, read_ros2_bag(bag))
    before = {p.name: p.read_bytes() for p in dest.iterdir()}
    ds = read_ros2_bag(bag)
    rs = ds.robots["robot2"]
    rs.odom = Odometry(t=rs.odom.t - 100.0, pose=rs.odom.pose, twist=rs.odom.twist)
    with pytest.raises(DataError, match="before 0 s"):
        write_ros2_bag(dest, ds)
    assert {p.name: p.read_bytes() for p in dest.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ros2"]  # no temporary left


def test_reading_a_folder_that_is_no_bag_names_it(tmp_path):
    with pytest.raises(MissingFileError, match="nobag: no rosbag2 folder"):
        read_ros2_bag(tmp_path / "nobag")


def test_progress_reports_the_message_count(bag, tmp_path):
    calls = []
    write_ros2_bag(tmp_path / "b", read_ros2_bag(bag), progress=lambda done, total: calls.append((done, total)))
    total = sum(len(v) for v in read_all(tmp_path / "b").values())
    assert calls[-1] == (total, total)


# ---------------------------------------------------------------------------
# the `export` command


def export_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mrslam")
    add_parser(p.add_subparsers(dest="command", required=True))
    return p


def run_export(*argv: str) -> None:
    args = export_parser().parse_args(["export", *argv])
    args.func(args)


def test_export_writes_every_format_under_dataset_and_realisation(canonical, tmp_path, caplog):
    ds = mcap_io.read_dataset(canonical)
    ds.metadata["realisation"] = "2"
    second = mcap_io.write_dataset(tmp_path / "toy_r2.mcap", ds)
    out = tmp_path / "out"
    with caplog.at_level(logging.INFO, logger="mrslam"):
        run_export("--mcap", str(canonical), str(second), "--out", str(out))
    for k in (1, 2):
        base = out / "toy" / f"r{k}"
        assert sorted(p.name for p in base.iterdir()) == ["carmen", "ros2", "tum"]
        assert read_ros2_bag(base / "ros2").realisation == k
        assert sorted(p.name for p in (base / "carmen").iterdir()) == ["robot1.log", "robot2.log"]
        assert sorted(p.name for p in (base / "tum").iterdir()) == ["robot1.tum", "robot2.tum"]
    text = caplog.text
    assert "export 1 of 2" in text and "export 2 of 2" in text
    n = sum(len(v) for v in read_all(out / "toy" / "r1" / "ros2").values())
    assert f"toy r1: ros2: {n} messages" in text
    assert "toy r2: carmen: 2 logs" in text and "toy r2: tum: 2 files" in text


def test_export_of_one_format(canonical, tmp_path):
    run_export("--mcap", str(canonical), "--out", str(tmp_path), "--formats", "tum")
    assert [p.name for p in (tmp_path / "toy" / "r1").iterdir()] == ["tum"]


def test_a_missing_mcap_is_one_line_naming_it_and_nothing_is_written(canonical, tmp_path, caplog):
    missing = tmp_path / "nowhere" / "gone.mcap"
    args = export_parser().parse_args(["export", "--mcap", str(canonical), str(missing), "--out", str(tmp_path / "o")])
    with pytest.raises(MissingFileError, match="gone.mcap: no such MCAP file"):
        args.func(args)
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="mrslam"):
        assert cli._guarded(lambda: args.func(args)) == 2
    (record,) = caplog.records
    assert record.getMessage() == f"error: {missing}: no such MCAP file"
    assert not (tmp_path / "o").exists()


def test_bad_options_are_config_errors(canonical, tmp_path):
    with pytest.raises(ConfigError, match="--formats.*ros2, carmen, tum"):
        run_export("--mcap", str(canonical), "--out", str(tmp_path), "--formats", "ros2,gpx")
    with pytest.raises(ConfigError, match="--mcap.*toy.mcap is given twice"):
        run_export("--mcap", str(canonical), str(canonical), "--out", str(tmp_path))
    copy = tmp_path / "copy.mcap"
    copy.write_bytes(canonical.read_bytes())
    with pytest.raises(ConfigError, match="--mcap.*both toy realisation 1"):
        run_export("--mcap", str(canonical), str(copy), "--out", str(tmp_path / "o"))


def test_a_failed_format_leaves_no_partial_folder_and_keeps_the_old_export(canonical, tmp_path):
    out = tmp_path / "out"
    run_export("--mcap", str(canonical), "--out", str(out), "--formats", "carmen")
    old = (out / "toy" / "r1" / "carmen" / "robot1.log").read_bytes()
    # 240-degree scans: no FLASER line can carry them
    ds = mcap_io.read_dataset(canonical)
    sc = ds.robots["robot2"].scans
    ds.robots["robot2"].scans = Scans(
        t=sc.t, ranges=sc.ranges, angle_min=-2.0944, angle_increment=4.1888 / 36, range_min=0.0, range_max=10.0
    )
    wide = mcap_io.write_dataset(tmp_path / "wide.mcap", ds)
    with pytest.raises(DataError, match=r"wide\.mcap: carmen export: .*robot2: scans of 37 beams from -120 deg"):
        run_export("--mcap", str(wide), "--out", str(out), "--formats", "carmen")
    assert (out / "toy" / "r1" / "carmen" / "robot1.log").read_bytes() == old
    assert sorted(p.name for p in (out / "toy" / "r1").iterdir()) == ["carmen"]
    fresh = tmp_path / "fresh"
    with pytest.raises(DataError):
        run_export("--mcap", str(wide), "--out", str(fresh), "--formats", "carmen")
    assert not fresh.exists()  # the folders made for the export (out, dataset, realisation) are gone
