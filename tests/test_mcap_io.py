"""The canonical MCAP file: round trips, third-party readers, atomic writes."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from mrslam.datasets import mcap_io
from mrslam.records import alignment, estimates, mcap_reader, mcap_types, mcap_writer, viewer_topics
from mrslam.records.errors import FormatError, MissingFileError

from helpers import toy_dataset

BIN = Path(sys.executable).parent


def assert_same_dataset(a, b):
    assert a.robot_names() == b.robot_names()
    for r in a.robot_names():
        ra, rb = a.robots[r], b.robots[r]
        np.testing.assert_allclose(rb.odom.t, ra.odom.t, atol=1e-9, rtol=0)
        np.testing.assert_allclose(rb.odom.pose, ra.odom.pose, atol=1e-12)
        np.testing.assert_array_equal(rb.odom.twist, ra.odom.twist)
        np.testing.assert_array_equal(rb.scans.ranges, ra.scans.ranges)
        assert rb.scans.angle_min == ra.scans.angle_min
        assert rb.scans.angle_increment == ra.scans.angle_increment
        np.testing.assert_allclose(rb.ground_truth.pose, ra.ground_truth.pose, atol=1e-12)
        np.testing.assert_array_equal(rb.landmarks.landmark_id, ra.landmarks.landmark_id)
        np.testing.assert_array_equal(rb.landmarks.range, ra.landmarks.range)
        np.testing.assert_array_equal(rb.detections.robot, ra.detections.robot)
        np.testing.assert_array_equal(rb.detections.heading, ra.detections.heading)  # NaN kept
    np.testing.assert_array_equal(b.landmark_map.xy, a.landmark_map.xy)
    np.testing.assert_array_equal(b.grid_map.occupancy, a.grid_map.occupancy)
    assert b.grid_map.origin == a.grid_map.origin


def test_write_then_read_preserves_every_value(tmp_path):
    ds = toy_dataset()
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", ds)
    back = mcap_io.read_dataset(path)
    assert_same_dataset(ds, back)
    assert back.metadata["citation"] == "a test"


def test_same_dataset_gives_identical_bytes(tmp_path):
    a = mcap_io.write_dataset(tmp_path / "a.mcap", toy_dataset(seed=3))
    b = mcap_io.write_dataset(tmp_path / "b.mcap", toy_dataset(seed=3))
    assert a.read_bytes() == b.read_bytes()


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(0, 2e6, allow_nan=False), min_size=1, max_size=20, unique=True), st.floats(-np.pi, np.pi - 1e-9)
)
def test_stamps_and_headings_survive_the_round_trip(times, theta):
    t = np.sort(np.array(times))
    for x in t:
        sec, nsec = mcap_types.split_stamp(x)
        assert 0 <= nsec < 1_000_000_000
        assert abs(sec + nsec * 1e-9 - x) <= 1e-9 * max(1.0, x) + 1e-9
    q = mcap_types.yaw_to_quat(theta)
    assert mcap_types.quat_to_yaw(*q) == pytest.approx(theta, abs=1e-12)


def test_file_uses_ros2_profile_cdr_and_full_type_names(tmp_path):
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset())
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    schemas = {s.name: s.encoding for s in summary.schemas.values()}
    assert set(schemas.values()) == {"ros2msg"}
    assert {
        "nav_msgs/msg/Odometry",
        "sensor_msgs/msg/LaserScan",
        "geometry_msgs/msg/PoseStamped",
        "mrslam_msgs/msg/LandmarkObservation",
        "mrslam_msgs/msg/RobotDetection",
        "mrslam_msgs/msg/LandmarkArray",
        "nav_msgs/msg/OccupancyGrid",
    } <= set(schemas)
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    topics = {c.topic for c in summary.channels.values()}
    assert {
        "/robot1/odom",
        "/robot1/scan",
        "/robot1/ground_truth",
        "/robot1/landmarks",
        "/robot1/robot_detections",
        "/world/landmarks",
        "/world/map",
    } <= topics


def test_mcap_ros2_decoder_reads_every_message(tmp_path):
    """mcap-ros2-support decodes from the embedded schema text alone, so this
    checks the schemas are complete and match the payloads."""
    ds = toy_dataset()
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", ds)
    n = 0
    frames = set()
    with open(path, "rb") as f:
        for _, channel, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            n += 1
            # a tf2_msgs/TFMessage has no header of its own: its transforms do
            for m in getattr(msg, "transforms", [msg]):
                frames.add((channel.topic, m.header.frame_id))
    assert n == sum(sum(mcap_io.topic_counts(path).values()) for _ in [0])
    assert ("/robot1/odom", "robot1/odom") in frames
    assert ("/robot2/scan", "robot2/laser") in frames
    assert ("/robot1/ground_truth", "world") in frames
    assert {
        ("/tf", "robot1/odom"),
        ("/tf_static", "robot2/base_link"),
        ("/robot1/ground_truth_path", "world"),
    } <= frames


def test_rosbags_reader_iterates_every_topic(tmp_path):
    from rosbags.highlevel import AnyReader

    ds = toy_dataset()
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", ds)
    counts = mcap_io.topic_counts(path)
    seen: dict[str, int] = {}
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
    assert seen == counts


def test_evo_traj_reads_ground_truth_and_odometry(tmp_path):
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset())
    out = subprocess.run(
        [str(BIN / "evo_traj"), "mcap", str(path), "/robot1/ground_truth", "/robot2/odom"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=os.environ | {"HOME": str(tmp_path)},
    )
    assert out.returncode == 0, out.stderr
    assert "/robot1/ground_truth" in out.stdout and "50 poses" in out.stdout


def test_failed_write_leaves_existing_file_untouched(tmp_path, monkeypatch):
    path = tmp_path / "toy.mcap"
    path.write_bytes(b"previous content")

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(mcap_io, "_write_scans", boom)
    with pytest.raises(RuntimeError):
        mcap_io.write_dataset(path, toy_dataset())
    assert path.read_bytes() == b"previous content"
    assert [p.name for p in tmp_path.iterdir()] == ["toy.mcap"]


def test_truncated_mcap_is_a_clear_error(tmp_path):
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset())
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(FormatError, match="cut.mcap"):
        mcap_io.read_dataset(cut)


def test_missing_mcap_names_the_file(tmp_path):
    with pytest.raises(MissingFileError, match="nope.mcap"):
        mcap_io.read_dataset(tmp_path / "nope.mcap")


def test_metadata_record_is_readable_without_decoding(tmp_path):
    ds = toy_dataset()
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", ds)
    meta = mcap_io.read_metadata(path)
    assert meta["name"] == "toy" and meta["robots"] == "robot1,robot2"
    buf = io.BytesIO(path.read_bytes())
    assert any(m.name == "dataset" for m in make_reader(buf).iter_metadata())


def test_a_dataset_name_that_could_leave_the_results_folder_is_refused_on_write_and_on_read(tmp_path, monkeypatch):
    import dataclasses
    import re

    bad = dataclasses.replace(toy_dataset(), name="../outside")
    with pytest.raises(ValueError, match="lower-case letters"):
        mcap_io.write_dataset(tmp_path / "bad.mcap", bad)
    with monkeypatch.context() as m:  # a file written by some other tool
        m.setattr(mcap_io, "NAME_RE", re.compile(".*"))
        path = mcap_io.write_dataset(tmp_path / "bad.mcap", bad)
    with pytest.raises(FormatError, match="names the dataset '../outside'"):
        mcap_io.read_dataset(path)


def test_a_chunk_claiming_more_than_the_limit_uncompressed_is_refused(tmp_path, monkeypatch):
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset())
    monkeypatch.setattr(mcap_reader, "MAX_CHUNK_BYTES", 64)
    claims = r"toy\.mcap: chunk at byte \d+: claims \d+ bytes uncompressed, over the 64 read"
    with pytest.raises(FormatError, match=claims):
        mcap_io.read_dataset(path)


def test_a_zstd_frame_declaring_more_than_its_chunk_record_is_refused(tmp_path, monkeypatch):
    import zstandard

    path = mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset())
    real = zstandard.frame_content_size
    # a frame header that claims 4 GiB where the record claims its true size
    monkeypatch.setattr(zstandard, "frame_content_size", lambda data: max(real(data), 4 << 30))
    with pytest.raises(
        FormatError, match=r"chunk at byte \d+: its zstd frame declares 4294967296 bytes, the record \d+"
    ):
        mcap_io.read_dataset(path)


def test_columnar_fast_path_agrees_with_per_message_decoding(tmp_path):
    from mrslam.records.cdr_columns import columns_from_messages, decode_columns

    path = mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset())
    store = mcap_types.typestore()
    by_topic: dict[str, tuple[str, list[bytes]]] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            by_topic.setdefault(channel.topic, (schema.name, []))[1].append(message.data)
    kinds = {
        "/robot1/odom": "odom",
        "/robot1/scan": "scan",
        "/robot2/ground_truth": "ground_truth",
        "/robot1/landmarks": "landmarks",
        "/robot2/robot_detections": "robot_detections",
    }
    for topic, kind in kinds.items():
        msgtype, raws = by_topic[topic]
        fast = decode_columns(store, msgtype, raws)
        assert fast is not None, topic
        slow = columns_from_messages([store.deserialize_cdr(r, msgtype) for r in raws], mcap_reader.FIELDS[kind])
        for field in mcap_reader.FIELDS[kind]:
            np.testing.assert_array_equal(np.asarray(fast[field]), np.asarray(slow[field]), err_msg=f"{topic} {field}")


def test_columnar_decoding_declines_messages_of_different_layouts():
    from mrslam.records.cdr_columns import decode_columns

    store = mcap_types.typestore()
    T = store.types

    def header(frame):
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=2), frame_id=frame)

    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    raws = [
        store.serialize_cdr(T[mcap_types.POSE_STAMPED](header=header(f), pose=pose), mcap_types.POSE_STAMPED)
        for f in ("ab", "cd")
    ]
    assert decode_columns(store, mcap_types.POSE_STAMPED, raws) is None  # same length, other string
    assert decode_columns(store, mcap_types.POSE_STAMPED, raws[:1])["pose.position.y"][0] == 2.0


# ---------------------------------------------------------------------------
# integrity and structure checks on read


def _chunk_span(path):
    """(start, length) of the first chunk record."""
    with open(path, "rb") as f:
        index = make_reader(f).get_summary().chunk_indexes[0]
    return index.chunk_start_offset, index.chunk_length


def _flipped(src, dst, positions):
    data = bytearray(src.read_bytes())
    for p in positions:
        data[p] ^= 0x5A
    dst.write_bytes(bytes(data))
    return dst


def test_files_carry_every_crc(tmp_path):
    from mcap.stream_reader import StreamReader

    path = mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset())
    records = list(StreamReader(io.BytesIO(path.read_bytes()), emit_chunks=True).records)
    data_end = next(r for r in records if type(r).__name__ == "DataEnd")
    footer = next(r for r in records if type(r).__name__ == "Footer")
    assert data_end.data_section_crc != 0 and footer.summary_crc != 0
    assert all(r.uncompressed_crc != 0 for r in records if type(r).__name__ == "Chunk")


@pytest.mark.parametrize("where", ["chunk", "summary", "record length", "metadata"])
def test_a_flipped_byte_anywhere_is_a_format_error(tmp_path, where):
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset())
    data = path.read_bytes()
    start, length = _chunk_span(path)
    at = {
        "chunk": [start + length // 2],
        "record length": [start + 6],
        "summary": [int.from_bytes(data[-28:-20], "little") + 40],
        "metadata": [data.rfind(b"a test", 0, len(data) - 200)],
    }[where]
    bad = _flipped(path, tmp_path / "bad.mcap", at)
    for read in (mcap_io.read_dataset, mcap_io.read_metadata, mcap_io.topic_counts):
        with pytest.raises(FormatError, match="bad.mcap") as info:
            read(bad)
        assert "\n" not in str(info.value)


def test_chunk_crcs_are_checked_in_files_without_a_data_section_crc(tmp_path, monkeypatch):
    writer = mcap_writer.Writer
    monkeypatch.setattr(mcap_writer, "Writer", lambda stream, **kw: writer(stream, **kw | {"enable_data_crcs": False}))
    path = mcap_io.write_dataset(tmp_path / "old.mcap", toy_dataset())
    assert_same_dataset(toy_dataset(), mcap_io.read_dataset(path))
    start, length = _chunk_span(path)
    bad = _flipped(path, tmp_path / "bad.mcap", range(start + length // 2, start + length // 2 + 200))
    with pytest.raises(FormatError, match="bad.mcap: chunk at byte"):
        mcap_io.read_dataset(bad)
    with pytest.raises(FormatError, match="bad.mcap: chunk at byte"):
        mcap_io.topic_counts(bad)


@pytest.mark.parametrize(
    "content, reason",
    [
        (b"", "empty file"),
        (b"not an mcap file at all\n", "not an MCAP file"),
        (mcap_reader.MAGIC + bytes(300) + mcap_reader.MAGIC, "Footer"),
    ],
)
def test_what_is_not_mcap_is_named_so(tmp_path, content, reason):
    path = tmp_path / "x.mcap"
    path.write_bytes(content)
    with pytest.raises(FormatError, match=reason):
        mcap_io.read_dataset(path)


def _odometry_file(tmp_path, msgtype, payload=None):
    """A file whose /robot1/odom carries `msgtype` (or raw `payload` bytes)."""
    store = mcap_types.typestore()
    path = tmp_path / "odd.mcap"
    with open(path, "wb") as f:
        out = mcap_writer.McapOut(f, store)
        T = out._t
        for k in range(3):
            if payload is None:
                msg = T[mcap_types.POSE_STAMPED](header=out.header(float(k), "w"), pose=out.pose(0.0, 0.0, 0.0))
                out.write("/robot1/odom", msgtype, msg, float(k))
            else:
                channel = out.channel("/robot1/odom", msgtype)
                out._writer.add_message(channel_id=channel, log_time=k, publish_time=k, data=payload)
        out.metadata("dataset", {"name": "odd", "robots": "robot1"})
        out.finish()
    return path


def test_payloads_of_another_type_are_a_format_error(tmp_path):
    path = _odometry_file(tmp_path, mcap_types.POSE_STAMPED)
    with pytest.raises(FormatError, match="/robot1/odom carries geometry_msgs/msg/PoseStamped, expected nav_msgs"):
        mcap_io.read_dataset(path)


@pytest.mark.parametrize("payload", [b"\x00\x01\x00\x00" + bytes(range(256)) * 2, b"\x00\x01\x00\x00", b"junk"])
def test_garbage_payloads_that_pass_the_crcs_are_a_format_error(tmp_path, payload):
    path = _odometry_file(tmp_path, mcap_types.ODOMETRY, payload)
    with pytest.raises(FormatError, match="odd.mcap: /robot1/odom"):
        mcap_io.read_dataset(path)


def test_a_listed_robot_without_odometry_is_a_format_error(tmp_path):
    from mrslam.core.streams import Odometry

    ds = toy_dataset()
    ds.robots["robot2"].odom = Odometry(t=np.zeros(0), pose=np.zeros((0, 3)), twist=np.zeros((0, 2)))
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", ds)
    for read in (mcap_io.read_dataset, mcap_io.read_metadata):
        with pytest.raises(FormatError, match=r"toy.mcap: robot2 has no odometry messages \(/robot2/odom\)"):
            read(path)


def test_an_estimate_needs_its_metadata(tmp_path):
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset())
    with pytest.raises(FormatError, match="no 'estimate' metadata"):
        estimates.read_trajectories(path)
    traj = {"robot1": toy_dataset().robots["robot1"].ground_truth}
    est = estimates.write_trajectories(tmp_path / "est.mcap", traj, {"robot1": "map"}, {"method": "m"})
    back, meta = estimates.read_trajectories(est)
    np.testing.assert_allclose(back["robot1"].pose, traj["robot1"].pose, atol=1e-12)
    assert meta == {"method": "m"}
    with pytest.raises(FormatError, match="no 'dataset' metadata"):
        mcap_io.read_dataset(est)


def test_an_estimate_with_its_viewer_topics_reads_back_the_same(tmp_path):
    ds = toy_dataset()
    traj = {r: ds.robots[r].ground_truth for r in ds.robot_names()}
    scene = estimates.EstimateScene(odom_frames=traj, grid_map=ds.grid_map, landmarks=ds.landmark_map, map_frame="map")
    est = estimates.write_trajectories(tmp_path / "est.mcap", traj, {r: "map" for r in traj}, {"method": "m"}, scene)
    assert {"/tf", "/estimate/map", "/estimate/landmarks", "/robot1/estimate_path"} <= set(mcap_io.topic_counts(est))
    back, meta = estimates.read_trajectories(est)
    for r in traj:
        np.testing.assert_allclose(back[r].pose, traj[r].pose, atol=1e-12)
    assert meta == {"method": "m"}


def test_an_estimate_topic_of_the_wrong_type_is_a_format_error(tmp_path):
    path = tmp_path / "est.mcap"
    with open(path, "wb") as f:
        out = mcap_writer.McapOut(f, mcap_types.typestore())
        msg = out._t[mcap_types.POSE_STAMPED](header=out.header(1.0, "map"), pose=out.pose(0.0, 0.0, 0.0))
        out.write("/estimate/map", mcap_types.POSE_STAMPED, msg, 1.0)
        out.metadata("estimate", {"method": "m"})
        out.finish()
    with pytest.raises(FormatError, match="/estimate/map carries geometry_msgs/msg/PoseStamped, expected nav_msgs"):
        estimates.read_trajectories(path)


def test_an_alignment_reads_back_the_same(tmp_path):
    path = alignment.write_alignment(tmp_path / "seed1.tf.mcap", {"map": (1.0, -2.0, 0.5)}, 3.0, {"seed": "1"})
    frames, meta = alignment.read_alignment(path)
    np.testing.assert_allclose(frames["map"], [1.0, -2.0, 0.5], atol=1e-12)
    assert meta == {"seed": "1"}
    with pytest.raises(FormatError, match="no 'alignment' metadata"):
        alignment.read_alignment(mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset()))


def test_thinning_keeps_the_first_time_of_each_period():
    t = np.arange(0, 1.0001, 0.05)
    assert list(viewer_topics.thinned(t, 0.1)) == list(range(0, len(t), 2))
    assert list(viewer_topics.thinned(np.array([0.0, 0.1, 0.2, 0.30000000000000004, 0.3999999999]), 0.1)) == [
        0,
        1,
        2,
        3,
        4,
    ]
    assert len(viewer_topics.thinned(np.zeros(0))) == 0
