"""The ROS bag + Vicon CSV adapter: round trip and bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rosbags.rosbag1 import Writer

from mrslam.core.streams import (
    Dataset,
    GridMap,
    LandmarkMap,
    LandmarkObservations,
    Odometry,
    Poses,
    RobotDetections,
    RobotStreams,
    Scans,
)
from mrslam.datasets.rosbag_vicon import ODOMETRY, read_rosbag_vicon, ros1_typestore
from mrslam.datasets.rosbag_vicon_writer import write_rosbag_vicon
from mrslam.datasets.vicon_csv import read_vicon_csv, write_vicon_csv
from mrslam.records.errors import FormatError, MissingFileError

EPOCH = 1_500_000_000.0


def robot(k: int, rng: np.random.Generator, gap: slice = slice(0, 0)) -> RobotStreams:
    n = 40
    t = np.arange(n) * 0.05
    pose = np.column_stack(
        [np.cumsum(rng.normal(0, 0.01, n)), np.cumsum(rng.normal(0, 0.01, n)), np.linspace(-3.0, 3.1, n)]
    )
    ranges = rng.uniform(0.1, 5.0, (20, 11)).astype(np.float32)
    ranges[3, 4] = np.inf
    gt_t = np.arange(200) * 0.01
    keep = np.ones(200, dtype=bool)
    keep[gap] = False
    gt_pose = np.column_stack([1 + gt_t, 2 - gt_t, np.linspace(-3.1, 3.1, 200)])[keep]
    return RobotStreams(
        name=f"robot{k}",
        odom=Odometry(t=t, pose=pose, twist=rng.normal(size=(n, 2))),
        scans=Scans(
            t=np.arange(20) * 0.1,
            ranges=ranges,
            angle_min=-math.pi / 2,
            angle_increment=math.pi / 10,
            range_min=0.02,
            range_max=5.6,
        ),
        ground_truth=Poses(t=gt_t[keep], pose=gt_pose),
        # Two observations share a stamp: one camera frame, two landmarks.
        landmarks=LandmarkObservations(
            t=[0.2, 0.2, 0.6], landmark_id=[3, 5, 3], range=[1.0, 2.0, 1.5], bearing=[0.1, -0.2, 0.3]
        ),
        detections=RobotDetections(
            t=[0.4, 0.8], robot=[3 - k, 3 - k], range=[2.0, 2.5], bearing=[0.5, -0.5], heading=[1.0, np.nan]
        ),
    )


def toy(gap: slice = slice(50, 57)) -> Dataset:
    rng = np.random.default_rng(1)
    occ = np.zeros((4, 6), dtype=np.int8)
    occ[0, :] = 1
    occ[3, 5] = -1
    return Dataset(
        name="toy",
        robots={"robot1": robot(1, rng, gap), "robot2": robot(2, rng)},
        landmark_map=LandmarkMap(landmark_id=[3, 5], xy=[[1.0, 2.0], [3.0, 4.0]], sd=[[0.0, 0.0], [0.01, 0.02]]),
        grid_map=GridMap(occupancy=occ, origin=(-1.0, -2.0), resolution=0.5),
    )


def bags(folder, n=2):
    return {f"robot{k}": folder / f"robot{k}.bag" for k in range(1, n + 1)}


@pytest.fixture
def written(tmp_path):
    ds = toy()
    write_rosbag_vicon(tmp_path, ds, epoch=EPOCH)
    return ds, tmp_path


# ---------------------------------------------------------------------------
# round trip


def test_round_trip_keeps_every_stream(written):
    ds, folder = written
    back = read_rosbag_vicon(bags(folder), folder / "vicon.csv", name="toy")
    assert back.robot_names() == ["robot1", "robot2"]
    for r in ds.robot_names():
        a, b = ds.robots[r], back.robots[r]
        np.testing.assert_allclose(b.odom.t, a.odom.t, atol=1e-9)
        np.testing.assert_allclose(b.odom.pose, a.odom.pose, atol=1e-12)
        np.testing.assert_allclose(b.odom.twist, a.odom.twist, atol=1e-12)
        np.testing.assert_array_equal(b.scans.ranges, a.scans.ranges)
        assert (b.scans.angle_min, b.scans.angle_increment, b.scans.range_max) == (
            a.scans.angle_min,
            a.scans.angle_increment,
            a.scans.range_max,
        )
        np.testing.assert_allclose(b.scans.t, a.scans.t, atol=1e-9)
        np.testing.assert_allclose(b.ground_truth.t, a.ground_truth.t, atol=1e-9)
        np.testing.assert_allclose(b.ground_truth.pose, a.ground_truth.pose, atol=1e-6)
        assert b.landmarks.landmark_id.tolist() == a.landmarks.landmark_id.tolist()
        np.testing.assert_allclose(b.landmarks.t, a.landmarks.t, atol=1e-9)
        np.testing.assert_allclose(b.detections.heading, a.detections.heading, equal_nan=True)
        assert b.detections.robot.tolist() == a.detections.robot.tolist()
    assert back.landmark_map.landmark_id.tolist() == [3, 5]
    np.testing.assert_array_equal(back.landmark_map.sd, ds.landmark_map.sd)
    np.testing.assert_array_equal(back.grid_map.occupancy, ds.grid_map.occupancy)
    assert back.grid_map.origin == (-1.0, -2.0) and back.grid_map.resolution == 0.5
    assert float(back.metadata["time_origin_unix"]) == EPOCH


def test_occluded_vicon_frames_are_skipped_and_counted(written):
    _, folder = written
    back = read_rosbag_vicon(bags(folder), folder / "vicon.csv")
    assert json.loads(back.metadata["skipped.vicon_occluded"]) == {"robot1": 7, "robot2": 0}
    assert len(back.robots["robot1"].ground_truth) == 193
    lines = (folder / "vicon.csv").read_text().splitlines()
    assert lines[5 + 50].startswith("51,0,,,,,,,")


def test_vicon_start_places_frame_one_on_the_bag_clock(written):
    _, folder = written
    back = read_rosbag_vicon(bags(folder), folder / "vicon.csv", vicon_start=EPOCH + 0.25)
    assert back.robots["robot2"].ground_truth.t[0] == pytest.approx(0.25)


def test_writing_twice_gives_identical_bytes(tmp_path):
    for sub in ("a", "b"):
        write_rosbag_vicon(tmp_path / sub, toy(), epoch=EPOCH)
    for name in ("robot1.bag", "robot2.bag", "vicon.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_a_failed_write_leaves_the_earlier_files_and_nothing_partial(written):
    _, folder = written
    (folder / "notes.txt").write_text("mine")
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    ds = toy()
    ds.robots["robot2"].ground_truth = Poses(t=[0.0, 0.013], pose=np.zeros((2, 3)))
    # the bags are complete by then; the off-grid ground truth fails the CSV
    with pytest.raises(ValueError, match="not on a 100.0 Hz frame grid"):
        write_rosbag_vicon(folder, ds, epoch=EPOCH + 1.0, vicon_rate=100.0)
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before


def test_vicon_csv_has_the_tracker_header_layout(written):
    _, folder = written
    head = (folder / "vicon.csv").read_text().splitlines()[:5]
    assert head[0] == "Objects" and head[1] == "100"
    assert head[2] == ",,Global Angle robot1:robot1,,,,,,Global Angle robot2:robot2,,,,,"
    assert head[3] == "Frame,Sub Frame" + ",RX,RY,RZ,TX,TY,TZ" * 2
    assert head[4] == ",," + ",".join(["rad,rad,rad,mm,mm,mm"] * 2)


def test_reader_accepts_degrees_metres_segments_and_euler_angles(tmp_path):
    path = tmp_path / "v.csv"
    path.write_text(
        "Segments\n200\n,,robot1:robot1,,,,,\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ\n"
        ",,deg,deg,deg,m,m,m\n1,0,0,0,90,1.5,2.5,0.3\n2,0,0,0,-45,1.6,2.5,0.3\n"
    )
    for rotation in ("helical", "euler_xyz"):
        v = read_vicon_csv(path, rotation=rotation)
        assert v.rate == 200.0
        np.testing.assert_allclose(
            v.tracks["robot1"].pose, [[1.5, 2.5, math.pi / 2], [1.6, 2.5, -math.pi / 4]], atol=1e-12
        )


def test_yaw_is_the_floor_heading_of_a_slightly_tilted_object(tmp_path):
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_euler("z", 2.0) * Rotation.from_euler("x", 0.02)
    rx, ry, rz = rot.as_rotvec()
    path = tmp_path / "v.csv"
    path.write_text(
        "Objects\n100\n,,Global Angle r:r,,,,,\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ\n"
        f",,rad,rad,rad,mm,mm,mm\n1,0,{rx},{ry},{rz},0,0,0\n"
    )
    assert read_vicon_csv(path).tracks["r"].pose[0, 2] == pytest.approx(2.0, abs=1e-9)


# ---------------------------------------------------------------------------
# bad CSV input


def corrupt(folder, line_no: int, text: str) -> None:
    path = folder / "vicon.csv"
    lines = path.read_text().splitlines()
    lines[line_no - 1] = text
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    "line_no, text, problem",
    [
        (9, "4,0,0,0,abc,1.0,2.0,250,0,0,0,1,2,250", "non-numeric"),
        (9, "4,0,0,0,0.1,,2.0,250,0,0,0,1,2,250", "some of RX..TZ are empty"),
        (9, "4,0,0,0,0.1,1,2.0,250,0,0,0,1,2,250,7", "columns"),
        (9, "x4,0,0,0,0.1,1,2.0,250,0,0,0,1,2,250", "not an integer"),
        (9, "2,0,0,0,0.1,1,2.0,250,0,0,0,1,2,250", "time going backwards"),
        (1, "Trajectories", "Objects"),
        (2, "fast", "frame rate"),
        (5, ",,rad,rad,rad,mm,mm,inch,rad,rad,rad,mm,mm,mm", "unit 'inch'"),
    ],
)
def test_malformed_csv_lines_raise_format_errors_naming_the_line(written, line_no, text, problem):
    _, folder = written
    corrupt(folder, line_no, text)
    with pytest.raises(FormatError, match=problem) as err:
        read_rosbag_vicon(bags(folder), folder / "vicon.csv")
    assert err.value.line == line_no and err.value.path.endswith("vicon.csv")
    assert f"vicon.csv:{line_no}:" in str(err.value)


def test_csv_without_a_subject_for_a_robot_names_it(tmp_path):
    ds = toy()
    ds.robots["robot2"].ground_truth = None
    write_rosbag_vicon(tmp_path, ds, epoch=EPOCH)
    with pytest.raises(FormatError, match="no subject for robot2") as err:
        read_rosbag_vicon(bags(tmp_path), tmp_path / "vicon.csv")
    assert err.value.line == 3


def test_missing_csv_is_reported_as_a_missing_file(written):
    _, folder = written
    with pytest.raises(MissingFileError):
        read_rosbag_vicon(bags(folder), folder / "nope.csv")


# ---------------------------------------------------------------------------
# bad bags


def odom_msg(store, stamp_ns: int, x: float = 0.0):
    T = store.types
    v3 = T["geometry_msgs/msg/Vector3"]
    return T[ODOMETRY](
        header=T["std_msgs/msg/Header"](
            seq=0,
            stamp=T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
            frame_id="odom",
        ),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=x, y=0.0, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            ),
            covariance=np.zeros(36),
        ),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=v3(x=0.0, y=0.0, z=0.0), angular=v3(x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36),
        ),
    )


def write_odom_bag(path, stamps_ns, topic="/odom"):
    store = ros1_typestore()
    with Writer(path) as w:
        conn = w.add_connection(topic, ODOMETRY, typestore=store)
        for k, stamp in enumerate(stamps_ns):
            # Record times increase; only the header stamps may misbehave.
            w.write(conn, 10**18 + k, store.serialize_ros1(odom_msg(store, stamp, x=float(k)), ODOMETRY))


def test_bag_without_a_scan_topic_is_an_error_unless_scans_are_optional(tmp_path):
    ds = toy()
    ds.robots["robot2"].scans = None
    write_rosbag_vicon(tmp_path, ds, epoch=EPOCH)
    with pytest.raises(FormatError, match="missing topic /scan") as err:
        read_rosbag_vicon(bags(tmp_path), tmp_path / "vicon.csv")
    assert err.value.path.endswith("robot2.bag") and "/odom" in str(err.value)
    back = read_rosbag_vicon(bags(tmp_path), tmp_path / "vicon.csv", require_scan=False)
    assert back.robots["robot2"].scans is None and back.robots["robot1"].scans is not None


def test_bag_without_odometry_names_the_topic(tmp_path):
    store = ros1_typestore()
    path = tmp_path / "robot1.bag"
    with Writer(path) as w:
        conn = w.add_connection("/wheels", ODOMETRY, typestore=store)
        w.write(conn, 10**18, store.serialize_ros1(odom_msg(store, 10**18), ODOMETRY))
    with pytest.raises(FormatError, match=r"missing topic /odom .*/wheels"):
        read_rosbag_vicon({"robot1": path}, None, require_scan=False)
    back = read_rosbag_vicon({"robot1": path}, None, require_scan=False, topics={"odom": "/wheels"})
    assert len(back.robots["robot1"].odom) == 1


def test_topics_under_the_robot_namespace_are_found(tmp_path):
    path = tmp_path / "robot1.bag"
    write_odom_bag(path, [10**18, 10**18 + 5 * 10**7], topic="/robot1/odom")
    back = read_rosbag_vicon({"robot1": path}, None, require_scan=False)
    np.testing.assert_allclose(back.robots["robot1"].odom.t, [0.0, 0.05])


def test_odometry_stamps_going_backwards_are_an_error(tmp_path):
    path = tmp_path / "robot1.bag"
    write_odom_bag(path, [10**18, 10**18 + 10**8, 10**18 + 5 * 10**7])
    with pytest.raises(FormatError, match=r"/odom: message 3 .*time going backwards") as err:
        read_rosbag_vicon({"robot1": path}, None, require_scan=False)
    assert err.value.path.endswith("robot1.bag")


def test_repeated_odometry_stamp_is_an_error(tmp_path):
    path = tmp_path / "robot1.bag"
    write_odom_bag(path, [10**18, 10**18])
    with pytest.raises(FormatError, match="not after"):
        read_rosbag_vicon({"robot1": path}, None, require_scan=False)


def test_wrong_message_type_on_a_topic_is_an_error(tmp_path):
    store = ros1_typestore()
    path = tmp_path / "robot1.bag"
    with Writer(path) as w:
        w.add_connection("/odom", "sensor_msgs/msg/LaserScan", typestore=store)
    with pytest.raises(FormatError, match="expected nav_msgs/msg/Odometry"):
        read_rosbag_vicon({"robot1": path}, None, require_scan=False)


def test_a_file_that_is_not_a_bag_is_a_format_error(tmp_path):
    path = tmp_path / "robot1.bag"
    path.write_bytes(b"not a bag at all\n" * 10)
    with pytest.raises(FormatError, match="not a readable ROS 1 bag"):
        read_rosbag_vicon({"robot1": path}, None)


def test_robot_names_must_be_robot1_to_robotk(tmp_path):
    with pytest.raises(Exception, match="robot1..robot2"):
        read_rosbag_vicon({"robot1": tmp_path / "a.bag", "robot3": tmp_path / "b.bag"}, None)


def test_write_vicon_csv_leaves_missing_frames_empty(tmp_path):
    path = write_vicon_csv(tmp_path / "v.csv", {"robot1": (np.array([1, 3]), np.zeros((2, 3)))}, 50.0)
    rows = path.read_text().splitlines()[5:]
    assert rows == ["1,0,0,0,0,0,0,250", "2,0,,,,,,", "3,0,0,0,0,0,0,250"]
    v = read_vicon_csv(path)
    assert v.tracks["robot1"].frames.tolist() == [1, 3] and v.tracks["robot1"].occluded == 1


# ---------------------------------------------------------------------------
# what the fuzz suite found (tests/test_fuzz_readers.py)

CSV_HEAD = "Objects\n100\n,,robot1:robot1,,,,,\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ\n,,rad,rad,rad,mm,mm,mm\n"


def csv_file(tmp_path, rows: bytes | str, head: str = CSV_HEAD):
    path = tmp_path / "vicon.csv"
    path.write_bytes(head.encode() + (rows.encode() if isinstance(rows, str) else rows))
    return path


@pytest.mark.parametrize(
    "rows, line, problem",
    [
        # a UnicodeDecodeError without a line, and a csv.Error, before
        (b"1,0,0,0,0,1\xe9,2,3\n", 6, "non-numeric"),
        (b"1,0,0,0,0," + b"9" * 200_000 + b",2,3\n", 6, "not a CSV record: field larger than field limit"),
        (b"1,0,0,0,0,1,2,3\n2,0,0,0,0\x00,1,2,3\n", 7, "non-numeric"),
        # float() and int() read these; no Vicon export writes them
        ("1,0,0,0,0,1_000,2,3\n", 6, "non-numeric value"),
        ("1,0,0,0,0,1,2,3\n1_0,0,0,0,0,1,2,3\n", 7, r"frame number '1_0' / sub frame '0' is not an integer"),
        # frame numbers that no int64 holds, and frames before the first
        ("1" + "0" * 25 + ",0,0,0,0,1,2,3\n", 6, "not an integer of at most 64 bits"),
        ("9007199254740993,0,0,0,0,1,2,3\n", 6, r"count from 1 and stay below 2\*\*53"),
        ("0,0,0,0,0,1,2,3\n", 6, "count from 1"),
        # finite values whose time or heading is not
        ("1,0,0,0,0,1,2,3\n3,0,0,0,0,1,2,3\n", 7, "beyond any time"),
        ("1,0,0,0,1e300,1,2,3\n", 6, "has no finite heading"),
    ],
)
def test_bad_csv_input_is_one_line_naming_the_line(tmp_path, rows, line, problem):
    head = CSV_HEAD.replace("\n100\n", "\n1e-320\n") if "beyond any time" in problem else CSV_HEAD
    path = csv_file(tmp_path, rows, head)
    with pytest.raises(FormatError, match=problem) as err:
        read_vicon_csv(path)
    assert err.value.line == line and str(err.value).startswith(f"{path}:{line}: ")


def test_a_damaged_bag_header_is_a_format_error(written):
    _, folder = written
    path = folder / "robot1.bag"
    path.write_bytes(b"\x80" + path.read_bytes())  # UnicodeDecodeError inside rosbags before
    with pytest.raises(FormatError, match="not a readable ROS 1 bag: UnicodeDecodeError") as err:
        read_rosbag_vicon(bags(folder), folder / "vicon.csv")
    assert err.value.path == str(path)


def test_a_damaged_message_definition_is_one_line_naming_the_bag(tmp_path):
    from helpers.fuzz_bags import odom_bag

    path = odom_bag(tmp_path / "robot1.bag")
    path.write_bytes(path.read_bytes().replace(b"float64 x\nfloat64 y", b"float64 x\nfloat6! y"))
    # rosbags quotes the whole definition, newlines and all
    with pytest.raises(FormatError, match="not a readable ROS 1 bag: Could not parse") as err:
        read_rosbag_vicon({"robot1": path}, None, require_scan=False)
    assert "\n" not in str(err.value) and len(str(err.value)) < len(str(path)) + 400


def recorded(tmp_path, **topics):
    from helpers.fuzz_bags import BAG_NS, write_recording

    rec = {"odom": [(BAG_NS, [0.0] * 5), (BAG_NS + 10**8, [0.1, 0.0, 0.0, 0.0, 0.0])]}
    rec |= {k: [(BAG_NS + 10**7, v)] for k, v in topics.items()}
    rec["landmark_ids"] = [3]
    write_recording(tmp_path / "robot1.bag", rec)
    return tmp_path / "robot1.bag"


@pytest.mark.parametrize(
    "topics, problem",
    [
        ({"odom": [math.nan, 0.0, 0.0, 0.0, 0.0]}, r"/odom: message 1: pose \(x, y, yaw\) \(nan"),
        ({"odom": [0.0, 0.0, 0.0, math.inf, 0.0]}, r"/odom: message 1: twist .* is infinite"),
        ({"scan": [-1.57, 1.57, 5.0, 0.0, 1.0, -2.0]}, r"/scan: message 1: range of beam 1 .* is -2.0"),
        ({"scan": [math.nan, 1.57, 5.0, 0.0, 1.0, 2.0]}, r"/scan: message 1: beam geometry .* is not finite"),
        ({"landmarks": [math.nan, 0.5]}, r"/landmarks: message 1: range nan"),
        ({"detections": [1.0, math.inf, 0.0]}, r"/robot_detections: message 1: range 1.0, bearing inf"),
    ],
)
def test_non_finite_values_in_a_bag_name_topic_and_message(tmp_path, topics, problem):
    if "odom" in topics:
        from helpers.fuzz_bags import BAG_NS, write_recording

        write_recording(tmp_path / "robot1.bag", {"odom": [(BAG_NS, topics["odom"])]})
        path = tmp_path / "robot1.bag"
    else:
        path = recorded(tmp_path, **topics)
    with pytest.raises(FormatError, match=problem) as err:
        read_rosbag_vicon({"robot1": path}, None, require_scan=False)
    assert err.value.path == str(path)


def test_a_robot_detecting_itself_is_an_error(tmp_path):
    from helpers.fuzz_bags import BAG_NS, write_recording

    path = tmp_path / "robot2.bag"
    write_recording(path, {"odom": [(BAG_NS, [0.0] * 5)], "detections": [(BAG_NS, [1.0, 0.1, 0.0])]})
    with pytest.raises(FormatError, match="observed_index 2 is not another robot"):
        read_rosbag_vicon({"robot1": recorded(tmp_path), "robot2": path}, None, require_scan=False)


def world_bag(tmp_path, landmarks=None, grid=None):
    store = ros1_typestore()
    T = store.types
    path = tmp_path / "robot1.bag"
    header = T["std_msgs/msg/Header"](
        seq=0, stamp=T["builtin_interfaces/msg/Time"](sec=10**9, nanosec=0), frame_id="world"
    )
    with Writer(path) as w:
        conn = w.add_connection("/odom", ODOMETRY, typestore=store)
        w.write(conn, 10**18, store.serialize_ros1(odom_msg(store, 10**18), ODOMETRY))
        if landmarks is not None:
            kind = "mrslam_msgs/msg/LandmarkArray"
            conn = w.add_connection("/world/landmarks", kind, typestore=store)
            msg = T[kind](header=header, **landmarks)
            w.write(conn, 10**18, store.serialize_ros1(msg, kind))
        if grid is not None:
            kind = "nav_msgs/msg/OccupancyGrid"
            conn = w.add_connection("/world/map", kind, typestore=store)
            pose = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            )
            info = T["nav_msgs/msg/MapMetaData"](
                map_load_time=header.stamp, resolution=grid["resolution"], width=3, height=2, origin=pose
            )
            msg = T[kind](header=header, info=info, data=np.asarray(grid["data"], dtype=np.int8))
            w.write(conn, 10**18, store.serialize_ros1(msg, kind))
    return path


@pytest.mark.parametrize(
    "world, problem",
    [
        # np.column_stack / reshape raised ValueError
        (
            {
                "landmarks": {
                    "landmark_id": np.array([1, 2], np.int32),
                    **{k: np.zeros(1) for k in ("x", "y", "sd_x", "sd_y")},
                }
            },
            "2 ids but",
        ),
        ({"grid": {"resolution": 0.5, "data": [0, 100, -1, 0]}}, "4 cells for a 2 x 3 grid"),
        ({"grid": {"resolution": math.nan, "data": [0] * 6}}, "resolution nan must be finite"),
    ],
)
def test_a_broken_true_map_in_a_bag_names_the_bag_and_topic(tmp_path, world, problem):
    path = world_bag(tmp_path, **world)
    with pytest.raises(FormatError, match=problem) as err:
        read_rosbag_vicon({"robot1": path}, None, require_scan=False)
    assert err.value.path == str(path)


@pytest.mark.parametrize("compression", ["BZ2", "LZ4"])
def test_a_chunk_that_decompresses_beyond_the_bound_is_refused(tmp_path, monkeypatch, compression):
    from mrslam.datasets import rosbag_vicon, rosbag_vicon_writer

    class Compressed(rosbag_vicon_writer.Writer):
        def __init__(self, path):
            super().__init__(path)
            self.set_compression(getattr(self.CompressionFormat, compression))

    monkeypatch.setattr(rosbag_vicon_writer, "Writer", Compressed)
    write_rosbag_vicon(tmp_path, toy(), epoch=EPOCH)
    back = read_rosbag_vicon(bags(tmp_path), tmp_path / "vicon.csv")  # within the bound: read as ever
    assert len(back.robots["robot1"].odom) == len(toy().robots["robot1"].odom)
    monkeypatch.setattr(rosbag_vicon, "MAX_CHUNK_BYTES", 1000)
    with pytest.raises(
        FormatError, match=r"robot1.bag: not a readable ROS 1 bag: a chunk decompresses to more than 1000"
    ):
        read_rosbag_vicon(bags(tmp_path), tmp_path / "vicon.csv")
    import bz2

    import lz4.frame
    from rosbags.rosbag1 import reader

    # rosbags' own table is as it was once the bag is open
    assert reader.decompressors["bz2"] is bz2.decompress and reader.decompressors["lz4"] is lz4.frame.decompress
