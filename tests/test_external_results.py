"""Reading an outside SLAM system's results (datasets/external_results.py)
in each shape `external_writer` writes (TUM per robot, a slam_toolbox bag
read through the TF chain, a Path bag) and a PoseStamped bag written here
with rosbags: back equal to what was written, and every bad input one
error naming the file and the place.

Tolerances: bag stamps are integer nanoseconds and poses float64, so times
agree to 1e-9 s and poses to 1e-9 (the TF chain's compose/inverse round
trip adds ~1e-15); TUM files hold positions to 1e-7 m and quaternions to
12 digits, so positions agree to 1e-7 and yaw to 1e-9.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer

from mrslam.core.se2 import compose, wrap
from mrslam.core.streams import GridMap, Poses
from mrslam.datasets.external_results import read_external
from mrslam.datasets.external_writer import write_path_bag, write_slam_toolbox_bag, write_tum_folder
from mrslam.records.errors import ConfigError, FormatError, MissingFileError
from mrslam.records.mcap_types import split_stamp, typestore, yaw_to_quat

ROBOTS = ["robot1", "robot2"]
T_ODOM = np.round(np.arange(0.0, 12.0, 0.1), 9)
T_EST = np.round(np.arange(0.55, 10.0, 0.5), 9)  # from 0.55 s: odometry before it has no map -> odom


def odometry(k: int) -> Poses:
    t = T_ODOM
    return Poses(t=t, pose=np.column_stack([0.3 * t + k, np.sin(t + k), wrap(0.4 * t - 3.0 + k)]))


def estimate(k: int) -> Poses:
    t = T_EST
    return Poses(t=t, pose=np.column_stack([0.31 * t - k, np.cos(t) + 2.0, wrap(3.1 - 0.6 * t * k)]))


def grid() -> GridMap:
    occ = np.array([[1, 0, -1, 0], [0, 0, 1, -1], [-1, 1, 0, 0]], dtype=np.int8)
    return GridMap(occupancy=occ, origin=(-1.25, 2.5), resolution=0.05)


def at_times(poses: Poses, times: np.ndarray) -> np.ndarray:
    """The rows of `poses` stamped `times` (to the nanosecond), all required."""
    ns, want = np.round(poses.t * 1e9).astype(np.int64), np.round(times * 1e9).astype(np.int64)
    idx = np.searchsorted(ns, want)
    assert np.array_equal(ns[np.minimum(idx, len(ns) - 1)], want), "an estimated time is missing"
    return poses.pose[idx]


def assert_poses(got: np.ndarray, want: np.ndarray, xy_tol: float = 1e-9, yaw_tol: float = 1e-9) -> None:
    np.testing.assert_allclose(got[:, :2], want[:, :2], rtol=0, atol=xy_tol)
    np.testing.assert_allclose(wrap(got[:, 2] - want[:, 2]), 0.0, rtol=0, atol=yaw_tol)


def assert_same_trajectory(got: Poses, want: Poses, **tol: float) -> None:
    assert len(got) == len(want)
    np.testing.assert_allclose(got.t, want.t, rtol=0, atol=1e-9)
    assert_poses(got.pose, want.pose, **tol)


# ---------------------------------------------------------------- rosbags directly


class Bag:
    """A rosbag2 (MCAP) directory written message by message, for the
    shapes and the damage the writer module does not make."""

    def __init__(self, folder: Path):
        self.folder, self.store = folder, typestore()
        self.T = self.store.types
        self.items: list[tuple[str, str, object]] = []

    def header(self, t: float, frame: str):
        sec, nsec = split_stamp(t)
        return self.T["std_msgs/msg/Header"](
            stamp=self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame
        )

    def pose(self, x: float, y: float, q: tuple[float, float, float, float]):
        T = self.T
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        )

    def pose_stamped(self, topic: str, t: float, x: float, y: float, theta: float, frame: str = "map", q=None):
        msg = self.T["geometry_msgs/msg/PoseStamped"](
            header=self.header(t, frame), pose=self.pose(x, y, q or yaw_to_quat(theta))
        )
        self.items.append((topic, "geometry_msgs/msg/PoseStamped", msg))

    def tf(self, topic: str, t: float, parent: str, child: str, x: float, y: float, theta: float):
        T = self.T
        qx, qy, qz, qw = yaw_to_quat(theta)
        tr = T["geometry_msgs/msg/TransformStamped"](
            header=self.header(t, parent),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
                rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
            ),
        )
        self.items.append((topic, "tf2_msgs/msg/TFMessage", T["tf2_msgs/msg/TFMessage"](transforms=[tr])))

    def grid(self, topic: str, g: GridMap, t: float, frame: str = "map", yaw: float = 0.0, data=None):
        T = self.T
        rows, cols = g.occupancy.shape
        info = T["nav_msgs/msg/MapMetaData"](
            map_load_time=self.header(t, "").stamp,
            resolution=g.resolution,
            width=cols,
            height=rows,
            origin=self.pose(g.origin[0], g.origin[1], yaw_to_quat(yaw)),
        )
        cells = np.where(g.occupancy > 0, 100, g.occupancy).astype(np.int8).ravel() if data is None else data
        msg = T["nav_msgs/msg/OccupancyGrid"](header=self.header(t, frame), info=info, data=cells)
        self.items.append((topic, "nav_msgs/msg/OccupancyGrid", msg))

    def write(self) -> Path:
        with Writer(self.folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {}
            # recorded in the order added (the record time is not the stamp)
            for k, (topic, msgtype, msg) in enumerate(self.items):
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, msgtype, typestore=self.store)
                w.write(conns[topic], 1_000_000 * (k + 1), self.store.serialize_cdr(msg, msgtype))
        return self.folder


def pose_bag(folder: Path, trajectories: dict[str, Poses]) -> Bag:
    bag = Bag(folder)
    for r, est in trajectories.items():
        for t, (x, y, th) in zip(est.t, est.pose, strict=True):
            bag.pose_stamped(f"/{r}/pose", float(t), float(x), float(y), float(th))
    return bag


# ---------------------------------------------------------------- round trips


def test_tum_folder_round_trip_with_a_lost_robot(tmp_path):
    est = {"robot1": estimate(1), "robot2": estimate(2)}
    files = write_tum_folder(tmp_path / "run", est)
    res = read_external(tmp_path / "run", frame="per_robot", robots=["robot1", "robot2", "robot3"])
    assert res.source == "tum" and res.frame == "per_robot" and res.grid_map is None
    assert res.files == files and sorted(res.trajectories) == ROBOTS
    for r in ROBOTS:
        assert_same_trajectory(res.trajectories[r], est[r], xy_tol=1e-7)
    assert any(n.startswith("robot3:") and "left out" in n for n in res.notes)


def test_tum_txt_names_and_other_files(tmp_path):
    est = estimate(1)
    write_tum_folder(tmp_path, {"robot1": est})
    (tmp_path / "robot1.tum").rename(tmp_path / "robot1.txt")
    (tmp_path / "README.txt").write_text("how the run was made\n")
    res = read_external(tmp_path, frame="common", robots=["robot1"])
    assert res.files == [tmp_path / "robot1.txt"]
    assert_same_trajectory(res.trajectories["robot1"], est, xy_tol=1e-7)


def test_slam_toolbox_bag_through_the_tf_chain(tmp_path):
    est = {r: estimate(k) for k, r in enumerate(ROBOTS, 1)}
    odom = {r: odometry(k) for k, r in enumerate(ROBOTS, 1)}
    bag = write_slam_toolbox_bag(tmp_path / "run", trajectories=est, odometry=odom, maps=grid(), frame="common")
    res = read_external(bag, frame="common", robots=ROBOTS)
    assert res.source == "ros2 bag (mcap)" and res.frame == "common"
    assert sorted(p.name for p in res.files) == ["metadata.yaml", "run.mcap"]
    for r in ROBOTS:
        got = res.trajectories[r]
        assert_poses(at_times(got, T_EST), est[r].pose)
        # poses before the first map -> odom are dropped, as are those after the last
        assert got.t[0] == pytest.approx(T_EST[0], abs=1e-9) and got.t[-1] == pytest.approx(T_EST[-1], abs=1e-9)
        assert any(n.startswith(f"{r}: trajectory from TF map -> {r}/odom") for n in res.notes)
    assert np.array_equal(res.grid_map.occupancy, grid().occupancy)
    assert res.grid_map.origin == (-1.25, 2.5) and res.grid_map.resolution == 0.05


def test_tf_chain_is_read_at_each_map_to_odom_stamp_with_the_odometry_as_tf2_gives_it(tmp_path):
    """The estimate is where the system published map -> odom; odom ->
    base_link there is linear between its stamps (yaw along the shorter arc)."""
    est, odom = estimate(1), odometry(1)
    bag = write_slam_toolbox_bag(
        tmp_path / "b", trajectories={"robot1": est}, odometry={"robot1": odom}, maps=None, frame="per_robot"
    )
    got = read_external(bag, frame="per_robot", robots=["robot1"]).trajectories["robot1"]
    assert_same_trajectory(got, est)  # at its own times, not the odometry's
    A, o1, o2 = (1.0, 2.0, 0.5), (1.0, 0.0, 3.0), (1.5, 0.2, -3.0)
    manual = Bag(tmp_path / "manual")
    manual.tf("/tf", 1.0, "map", "robot1/odom", *A)
    manual.tf("/tf", 1.2, "map", "robot1/odom", *A)
    manual.tf("/tf", 0.5, "robot1/odom", "robot1/base_link", *o1)
    manual.tf("/tf", 1.5, "robot1/odom", "robot1/base_link", *o2)
    got = read_external(manual.write(), frame="common", robots=["robot1"]).trajectories["robot1"]
    np.testing.assert_allclose(got.t, [1.0, 1.2], rtol=0, atol=1e-9)
    for t, pose in zip((1.0, 1.2), got.pose, strict=True):
        a = (t - 0.5) / 1.0
        mid = (o1[0] + a * (o2[0] - o1[0]), o1[1] + a * (o2[1] - o1[1]), o1[2] + a * wrap(o2[2] - o1[2]))
        assert_poses(pose[None, :], compose(A, mid)[None, :])


def test_path_bag_takes_the_last_path(tmp_path):
    est = estimate(1)
    bag = write_path_bag(
        tmp_path / "run", trajectories={"robot1": est}, frame="per_robot", maps={"robot1": grid()}, earlier=3
    )
    res = read_external(bag, frame="per_robot", robots=["robot1"])
    assert_same_trajectory(res.trajectories["robot1"], est)
    assert "/robot1/path (nav_msgs/msg/Path, the last of 4 messages" in res.notes[0]
    assert np.array_equal(res.grid_map.occupancy, grid().occupancy)


def test_pose_stamped_bag_with_a_repeat(tmp_path):
    est = {r: estimate(k) for k, r in enumerate(ROBOTS, 1)}
    bag = pose_bag(tmp_path / "run", est)
    bag.pose_stamped("/robot1/pose", *(float(v) for v in (est["robot1"].t[-1], *est["robot1"].pose[-1])))
    res = read_external(bag.write(), frame="common", robots=ROBOTS)
    for r in ROBOTS:
        assert_same_trajectory(res.trajectories[r], est[r])
    assert "1 repeated dropped" in res.notes[0] and res.grid_map is None


def test_path_wins_over_tf_and_per_robot_maps_of_several_robots_are_not_read(tmp_path):
    est = {r: estimate(k) for k, r in enumerate(ROBOTS, 1)}
    odom = {r: odometry(k) for k, r in enumerate(ROBOTS, 1)}
    shifted = {r: Poses(t=p.t, pose=p.pose + [1.0, 0.0, 0.0]) for r, p in est.items()}
    tf_bag = write_slam_toolbox_bag(tmp_path / "tf", trajectories=shifted, odometry=odom, maps=None, frame="per_robot")
    path_bag = write_path_bag(tmp_path / "run", trajectories=est, frame="per_robot", maps={r: grid() for r in ROBOTS})
    # one bag holding both, as recorded from a system that publishes both
    merged = Bag(tmp_path / "merged")
    for src in (tf_bag, path_bag):
        with AnyReader([src]) as reader:
            for conn, _, raw in reader.messages():
                merged.items.append((conn.topic, conn.msgtype, reader.deserialize(raw, conn.msgtype)))
    res = read_external(merged.write(), frame="per_robot", robots=ROBOTS)
    for r in ROBOTS:
        assert_same_trajectory(res.trajectories[r], est[r])
    assert res.grid_map is None and any("not read" in n for n in res.notes)


def test_tf_repeats_extrapolation_and_static_map_to_odom(tmp_path):
    """slam_toolbox republishes map -> odom under one stamp: the repeats go;
    a map -> odom stamp outside the odometry's span has no estimate, as in tf2."""
    A, B = (1.0, 2.0, 0.5), (1.5, 2.0, 0.7)
    bag = Bag(tmp_path / "run")
    for t in (0.5, 1.0, 1.5, 2.0, 2.5):
        bag.tf("/tf", t, "robot1/odom", "robot1/base_link", t, 0.0, 0.0)
    for t, p in [(0.25, A), (1.0, A), (2.0, B), (2.0, B), (2.0, B), (2.75, B)]:
        bag.tf("/tf", t, "map", "robot1/odom", *p)
    res = read_external(bag.write(), frame="common", robots=["robot1"])
    got = res.trajectories["robot1"]
    np.testing.assert_allclose(got.t, [1.0, 2.0], rtol=0, atol=1e-9)
    assert_poses(got.pose, np.array([compose(A, (1.0, 0, 0)), compose(B, (2.0, 0, 0))]))
    assert "span 1 before and 1 after dropped; 2 repeated transforms dropped" in res.notes[0]

    bag.tf("/tf", 2.0, "map", "robot1/odom", 9.0, 9.0, 0.0)
    bag.folder = tmp_path / "conflict"
    with pytest.raises(
        FormatError, match=r"topic /tf: map -> robot1/odom: two transforms stamped 2\.000000000 s differ"
    ):
        read_external(bag.write(), frame="common", robots=["robot1"])

    static = Bag(tmp_path / "static")
    static.items = [i for i in bag.items if "base_link" in i[2].transforms[0].child_frame_id]
    static.tf("/tf_static", 0.0, "map", "robot1/odom", *A)
    got = read_external(static.write(), frame="common", robots=["robot1"]).trajectories["robot1"]
    assert_poses(got.pose, np.array([compose(A, (t, 0, 0)) for t in (0.5, 1.0, 1.5, 2.0, 2.5)]))

    lonely = Bag(tmp_path / "lonely")
    lonely.tf("/tf", 1.0, "map", "robot1/odom", *A)
    with pytest.raises(
        FormatError, match=r"topic /tf: robot1: map -> robot1/odom but no robot1/odom -> robot1/base_link"
    ):
        read_external(lonely.write(), frame="common", robots=["robot1"])


def test_map_cells_follow_map_saver_and_the_map_frame(tmp_path):
    values = np.array([-1, 0, 25, 26, 64, 65, 100, 101, -5], dtype=np.int8)
    g = GridMap(occupancy=np.zeros((3, 3), dtype=np.int8), origin=(0.5, -0.5), resolution=0.1)
    bag = pose_bag(tmp_path / "run", {"robot1": estimate(1)})
    bag.grid("/map", g, 1.0, data=values)
    res = read_external(bag.write(), frame="common", robots=["robot1"])
    assert res.grid_map.occupancy.ravel().tolist() == [-1, 0, 0, -1, -1, 1, 1, -1, -1]
    assert res.grid_map.resolution == 0.1 and res.grid_map.origin == (0.5, -0.5)
    bag.grid("/map", g, 2.0, frame="robot1/odom")
    bag.folder = tmp_path / "odom"
    with pytest.raises(
        FormatError, match=r"topic /map: message 2: frame_id 'robot1/odom', expected the map frame 'map'"
    ):
        read_external(bag.write(), frame="common", robots=["robot1"])


def test_topic_and_frame_names_can_be_set(tmp_path):
    est = estimate(1)
    bag = Bag(tmp_path / "run")
    for t, (x, y, th) in zip(est.t, est.pose, strict=True):
        bag.pose_stamped("/robot1/slam/pose", float(t), float(x), float(y), float(th), frame="/world")
    names = {"pose": "/{robot}/slam/pose", "map_frame": "world"}
    res = read_external(bag.write(), frame="common", robots=["robot1"], topics=names)
    assert_same_trajectory(res.trajectories["robot1"], est)
    with pytest.raises(ConfigError, match=r"topics: unknown keys \['odom'\]"):
        read_external(bag.folder, frame="common", robots=["robot1"], topics={"odom": "/odom"})


@pytest.mark.parametrize("shape", ["tum", "bag", "sqlite3", "subfolder", "mcap"])
def test_auto_finds_each_shape(tmp_path, shape):
    est = {"robot1": estimate(1)}
    run = tmp_path / "run"
    if shape == "tum":
        write_tum_folder(run, est)
    else:
        write_path_bag(
            tmp_path / "bag", trajectories=est, frame="common", storage="sqlite3" if shape == "sqlite3" else "mcap"
        )
        if shape in ("bag", "sqlite3"):
            (tmp_path / "bag").rename(run)
        elif shape == "subfolder":
            run.mkdir()
            (tmp_path / "bag").rename(run / "rosbag2_2024_01_01")
        else:
            run.mkdir()
            shutil.copy(tmp_path / "bag" / "bag.mcap", run / "results.mcap")
    res = read_external(run, frame="common", robots=["robot1"])
    want = {"tum": "tum", "bag": "ros2 bag (mcap)", "sqlite3": "ros2 bag (sqlite3)", "subfolder": "ros2 bag (mcap)"}
    assert res.source == want.get(shape, "mcap")
    assert_same_trajectory(res.trajectories["robot1"], est["robot1"], xy_tol=1e-7)


# ---------------------------------------------------------------- errors


def test_missing_and_empty_folders(tmp_path):
    with pytest.raises(MissingFileError, match=r"nowhere: no such results folder"):
        read_external(tmp_path / "nowhere", frame="common", robots=ROBOTS)
    with pytest.raises(MissingFileError, match=r"no results: looked for robot1\.tum, robot1\.txt, robot2\.tum") as exc:
        read_external(tmp_path, frame="common", robots=ROBOTS)
    assert str(tmp_path) in str(exc.value)
    with pytest.raises(MissingFileError, match=r"no TUM trajectory files: looked for robot1\.tum"):
        read_external(tmp_path, fmt="tum", frame="common", robots=ROBOTS)


def test_tum_errors_name_the_file(tmp_path):
    write_tum_folder(tmp_path, {"robot1": estimate(1)})
    lines = (tmp_path / "robot1.tum").read_text().splitlines()
    lines[2] = "1.0 2.0 three"
    (tmp_path / "robot1.tum").write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match=r"robot1\.tum:3: "):
        read_external(tmp_path, frame="common", robots=ROBOTS)
    shutil.copy(tmp_path / "robot1.tum", tmp_path / "robot9.tum")
    with pytest.raises(
        FormatError, match=r"robot9\.tum: a trajectory file for 'robot9', which is not one of the robots"
    ):
        read_external(tmp_path, frame="common", robots=ROBOTS)


def test_bag_topic_of_the_wrong_type(tmp_path):
    bag = Bag(tmp_path / "run")
    bag.pose_stamped("/robot1/path", 1.0, 0.0, 0.0, 0.0)
    with pytest.raises(
        FormatError, match=r"run: topic /robot1/path: type geometry_msgs/msg/PoseStamped, expected nav_msgs/msg/Path"
    ):
        read_external(bag.write(), frame="common", robots=ROBOTS)


def test_rotated_map_origin(tmp_path):
    bag = pose_bag(tmp_path / "run", {"robot1": estimate(1)})
    bag.grid("/map", grid(), 1.0, yaw=0.3)
    with pytest.raises(FormatError, match=r"topic /map: message 1: the origin is rotated by 17\.18"):
        read_external(bag.write(), frame="common", robots=ROBOTS)


@pytest.mark.parametrize(
    "change, problem",
    [
        (dict(x=math.nan), r"message 2: pose \[nan, .* is not finite"),
        (dict(q=(0.0, 0.0, 0.0, 0.0)), r"message 2: quaternion \[0\.0, 0\.0, 0\.0, 0\.0\] has norm 0, not a rotation"),
        (dict(t=0.1), r"message 2 \(0\.100000000 s\) is before message 1: times must increase"),
        (dict(frame="robot1/odom"), r"message 2: frame_id 'robot1/odom', expected the map frame 'map'"),
    ],
)
def test_bad_poses(tmp_path, change, problem):
    bag = Bag(tmp_path / "run")
    bag.pose_stamped("/robot1/pose", 1.0, 0.0, 0.0, 0.0)
    args = dict(t=2.0, x=1.0, y=0.0, theta=0.0) | {k: v for k, v in change.items() if k in ("t", "x")}
    bag.pose_stamped("/robot1/pose", **args, **{k: v for k, v in change.items() if k in ("q", "frame")})
    with pytest.raises(FormatError, match=r"run: topic /robot1/pose: " + problem):
        read_external(bag.write(), frame="common", robots=["robot1"])


def test_bad_bags(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "run.mcap").write_bytes(b"\x89MCAP0\r\nnot really")
    with pytest.raises(FormatError, match=r"run\.mcap: not a readable ROS 2 bag"):
        read_external(tmp_path / "a", frame="common", robots=ROBOTS)
    bag = Bag(tmp_path / "b")
    bag.pose_stamped("/elsewhere", 1.0, 0.0, 0.0, 0.0)
    with pytest.raises(FormatError, match=r"no trajectory for any of robot1, robot2: looked for /robot1/path"):
        read_external(bag.write(), frame="common", robots=ROBOTS)
    write_tum_folder(tmp_path / "c", {"robot1": estimate(1)})
    shutil.copytree(tmp_path / "b", tmp_path / "c" / "bag")
    with pytest.raises(FormatError, match=r"both TUM files \(robot1\) and a bag \(bag\)"):
        read_external(tmp_path / "c", frame="common", robots=ROBOTS)
