"""The MCAP files open in Foxglove as they are (docs/mcap.md, "Canonical MCAP"):
every frame a message names is placed by /tf and /tf_static, every type is
a ROS 2 standard one (or the project's own) that rosbags and mcap_ros2
decode, and the viewer topics agree with the streams they show."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from mrslam.core.se2 import compose, wrap
from mrslam.core.streams import Poses
from mrslam.datasets import mcap_io, registry
from mrslam.datasets.convert import convert
from mrslam.datasets.detections import interpolate_poses
from mrslam.pipelines import evaluate_stage, run_stage
from mrslam.records import alignment, estimates, mcap_types, viewer_topics
from mrslam.records.run_record import read_evaluation, read_maps

from helpers import toy_dataset
from helpers.tiny_scenario import tiny_mcap

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")

POSEGRAPH = {"module": "posegraph", "params": {"solver": "batch"}}
ODOMETRY_LOCAL = {"module": "odometry", "params": {"init": "none"}}
PLAIN_ROS2 = get_typestore(Stores.LATEST)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny scenario simulated as ROS bags + Vicon CSV and converted."""
    return tiny_mcap(tmp_path_factory.mktemp("tiny"))


@pytest.fixture(scope="module")
def posegraph_run(tiny, tmp_path_factory):
    """The pose graph (map and landmarks) on the tiny scenario, run and
    evaluated as the workflow does."""
    tmp = tmp_path_factory.mktemp("posegraph")
    run_stage.run(tiny, "posegraph", POSEGRAPH, 1, tmp / "run")
    evaluate_stage.write(evaluate_stage.evaluate(tiny, tmp / "run"), tmp / "eval" / "seed1.json")
    return tiny, tmp / "run", tmp / "eval" / "seed1.json"


def _laser_dataset(kind: str, tmp_path: Path, root) -> Path:
    if kind == "toy":
        return mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset(robots=3))
    return convert(registry.load_entry("csail"), root, tmp_path / "csail.mcap")


@pytest.fixture(params=["toy", "csail"])
def laser_mcap(request, tmp_path):
    """A laser dataset: the synthetic toy one, and the real csail split
    (skipped without the data root)."""
    root = request.getfixturevalue("data_root") if request.param == "csail" else None
    return _laser_dataset(request.param, tmp_path, root)


# ---------------------------------------------------------------------------
# reading the files as a viewer does


def decoded(*paths: Path) -> list[tuple[str, str, object]]:
    """(topic, type, message) of every message of the files, decoded by
    mcap_ros2 from the schema text each file embeds."""
    out = []
    for path in paths:
        with open(path, "rb") as f:
            for schema, channel, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                out.append((channel.topic, schema.name, msg))
    return out


def tf_parents(messages) -> dict[str, str]:
    """Child frame -> parent frame over /tf and /tf_static; a frame with two
    parents fails (a viewer's TF tree allows one)."""
    parents: dict[str, str] = {}
    for topic, _, msg in messages:
        if topic in ("/tf", "/tf_static"):
            for tr in msg.transforms:
                assert parents.setdefault(tr.child_frame_id, tr.header.frame_id) == tr.header.frame_id, (
                    f"{tr.child_frame_id} has two parents"
                )
    return parents


def named_frames(messages) -> set[str]:
    """Every frame id any message names: headers, children, nested poses,
    markers and transforms."""
    frames = set()
    for _, _, msg in messages:
        if hasattr(msg, "header"):
            frames.add(msg.header.frame_id)
        frames.add(getattr(msg, "child_frame_id", ""))
        for inner in (*getattr(msg, "poses", ()), *getattr(msg, "markers", ()), *getattr(msg, "transforms", ())):
            frames.add(inner.header.frame_id)
            frames.add(getattr(inner, "child_frame_id", inner.header.frame_id))
    frames.discard("")
    return frames


def root_of(frame: str, parents: dict[str, str]) -> str:
    seen = {frame}
    while frame in parents:
        frame = parents[frame]
        assert frame not in seen, f"a cycle through {frame}"
        seen.add(frame)
    return frame


def roots(*paths: Path) -> dict[str, str]:
    messages = decoded(*paths)
    parents = tf_parents(messages)
    return {f: root_of(f, parents) for f in named_frames(messages)}


def by_topic(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    for topic, _, msg in decoded(path):
        out.setdefault(topic, []).append(msg)
    return out


def planar(pose) -> np.ndarray:
    """(x, y, yaw) of a geometry_msgs Pose or Transform."""
    p = getattr(pose, "position", None) or pose.translation
    q = getattr(pose, "orientation", None) or pose.rotation
    return np.array([p.x, p.y, float(mcap_types.quat_to_yaw(q.x, q.y, q.z, q.w))])


def stamp(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def assert_poses(actual: np.ndarray, expected: np.ndarray, atol: float = 1e-9) -> None:
    np.testing.assert_allclose(actual[:, :2], expected[:, :2], atol=atol)
    np.testing.assert_allclose(wrap(actual[:, 2] - expected[:, 2]), 0.0, atol=atol)


def transforms(msgs, parent: str, child: str) -> tuple[np.ndarray, np.ndarray]:
    """(times, planar poses) of `child` in `parent` over /tf messages."""
    found = [
        (stamp(tr.header), planar(tr.transform))
        for m in msgs
        for tr in m.transforms
        if (tr.header.frame_id, tr.child_frame_id) == (parent, child)
    ]
    return np.array([t for t, _ in found]), np.array([p for _, p in found]).reshape(-1, 3)


# ---------------------------------------------------------------------------
# the TF tree


def _robot_odom(frame: str) -> str:
    return frame.split("/")[0] + "/odom"


def test_every_frame_of_the_simulated_dataset_reaches_world_or_its_odom_frame(tiny):
    found = roots(tiny)
    assert {"robot1/laser", "robot1/base_link", "robot1/odom", "robot2/laser", "world"} <= set(found)
    assert all(root in ("world", _robot_odom(f)) for f, root in found.items()), found
    assert found["robot2/laser"] == "robot2/odom"


def test_every_frame_of_a_laser_dataset_reaches_world_or_its_odom_frame(laser_mcap):
    found = roots(laser_mcap)
    ds = mcap_io.read_dataset(laser_mcap)
    for r in ds.robot_names():
        assert found[f"{r}/laser"] == f"{r}/odom"
    assert all(root in ("world", _robot_odom(f)) for f, root in found.items()), found


def test_the_dataset_estimate_and_alignment_together_place_every_frame_in_world(posegraph_run):
    mcap, run_dir, evaluation = posegraph_run
    found = roots(mcap, run_dir / "estimate.mcap", evaluate_stage.tf_path(evaluation))
    assert {"map", "robot1/laser", "robot2/laser", "robot2/odom"} <= set(found)
    assert set(found.values()) == {"world"}, found


def test_each_robots_own_frame_is_aligned_where_the_robots_were_never_merged(tmp_path):
    mcap = mcap_io.write_dataset(tmp_path / "toy.mcap", toy_dataset(robots=2))
    run_stage.run(mcap, "odometry_local", ODOMETRY_LOCAL, 1, tmp_path / "run")
    evaluate_stage.write(evaluate_stage.evaluate(mcap, tmp_path / "run"), tmp_path / "seed1.json")
    frames, _ = alignment.read_alignment(tmp_path / "seed1.tf.mcap")
    assert sorted(frames) == ["robot1/map", "robot2/map"]
    found = roots(mcap, tmp_path / "run" / "estimate.mcap", tmp_path / "seed1.tf.mcap")
    assert set(found.values()) == {"world"}, found


def test_a_run_that_could_not_run_gets_an_alignment_file_saying_why(tmp_path):
    ds = toy_dataset()
    ds.robots["robot2"].ground_truth = None  # no true start pose for the oracle initialisation
    mcap = mcap_io.write_dataset(tmp_path / "toy.mcap", ds)
    run_stage.run(mcap, "odometry", {"module": "odometry", "params": {"init": "oracle"}}, 1, tmp_path / "r")
    evaluate_stage.write(evaluate_stage.evaluate(mcap, tmp_path / "r"), tmp_path / "seed1.json")
    frames, meta = alignment.read_alignment(tmp_path / "seed1.tf.mcap")
    assert frames == {} and meta["reason"] == "run not_applicable" and meta["method"] == "odometry"
    assert read_evaluation(tmp_path / "seed1.json")["status"] == "not_applicable"


# ---------------------------------------------------------------------------
# types and decoding


def _check_types_and_decoding(path: Path) -> set[str]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    custom = mcap_types.register_custom_types(get_typestore(Stores.LATEST))
    names = {s.name for s in summary.schemas.values()}
    for schema in summary.schemas.values():
        if schema.name in mcap_types.CUSTOM_TYPES:
            continue
        # a standard type, embedded with the definition ROS 2 gives it
        assert schema.name in PLAIN_ROS2.types, schema.name
        assert schema.data.decode() == PLAIN_ROS2.generate_msgdef(schema.name, ros_version=2)[0], schema.name
    n = 0
    with AnyReader([path]) as reader:  # rosbags, from the file's own schema texts
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            custom.deserialize_cdr(raw, conn.msgtype)  # and with the ROS 2 store
            n += 1
    assert n == len(decoded(path)) == sum(mcap_io.topic_counts(path).values())
    return names


def test_every_type_is_standard_and_decodes_with_rosbags_and_mcap_ros2(posegraph_run, tmp_path):
    mcap, run_dir, evaluation = posegraph_run
    laser = _laser_dataset("toy", tmp_path, None)
    names = set()
    for path in (mcap, laser, run_dir / "estimate.mcap", evaluate_stage.tf_path(evaluation)):
        names |= _check_types_and_decoding(path)
    assert {mcap_types.TF_MESSAGE, mcap_types.PATH, mcap_types.MARKER_ARRAY, mcap_types.OCCUPANCY_GRID} <= names


def test_a_real_laser_dataset_decodes_with_rosbags_and_mcap_ros2(data_root, tmp_path):
    names = _check_types_and_decoding(_laser_dataset("csail", tmp_path, data_root))
    assert {mcap_types.TF_MESSAGE, mcap_types.PATH} <= names


# ---------------------------------------------------------------------------
# contents against the streams


def test_the_dataset_transforms_and_paths_are_the_streams(tiny):
    ds = mcap_io.read_dataset(tiny)
    topics = by_topic(tiny)
    for r in ds.robot_names():
        rs = ds.robots[r]
        keep = viewer_topics.thinned(rs.odom.t)
        assert 0.5 * len(rs.odom) <= len(keep) < len(rs.odom)  # 20 Hz odometry, /tf at 10 Hz
        t, poses = transforms(topics["/tf"], f"{r}/odom", f"{r}/base_link")
        np.testing.assert_allclose(t, rs.odom.t[keep], atol=1e-9)
        assert_poses(poses, rs.odom.pose[keep])
        (path,) = topics[f"/{r}/ground_truth_path"]
        keep = viewer_topics.thinned(rs.ground_truth.t)
        assert path.header.frame_id == "world" and stamp(path.header) == pytest.approx(rs.ground_truth.t[0])
        np.testing.assert_allclose([stamp(p.header) for p in path.poses], rs.ground_truth.t[keep], atol=1e-9)
        assert_poses(np.array([planar(p.pose) for p in path.poses]), rs.ground_truth.pose[keep])
    (static,) = topics["/tf_static"]
    assert {(tr.header.frame_id, tr.child_frame_id) for tr in static.transforms} == {
        ("robot1/base_link", "robot1/laser"),
        ("robot2/base_link", "robot2/laser"),
    }
    assert all(np.allclose(planar(tr.transform), 0.0) for tr in static.transforms)


def test_the_estimate_paths_map_and_landmarks_are_the_runs(posegraph_run):
    _, run_dir, _ = posegraph_run
    est, meta = estimates.read_trajectories(run_dir / "estimate.mcap")
    grid, landmarks, _ = read_maps(run_dir / "maps.npz")
    topics = by_topic(run_dir / "estimate.mcap")
    for r, traj in est.items():
        (path,) = topics[f"/{r}/estimate_path"]
        keep = viewer_topics.thinned(traj.t)
        assert path.header.frame_id == "map"
        assert_poses(np.array([planar(p.pose) for p in path.poses]), traj.pose[keep])
    (occ,) = topics["/estimate/map"]
    rows, cols = grid.occupancy.shape
    assert (occ.header.frame_id, occ.info.width, occ.info.height) == ("map", cols, rows)
    assert occ.info.resolution == pytest.approx(grid.resolution)
    assert (occ.info.origin.position.x, occ.info.origin.position.y) == pytest.approx(grid.origin)
    data = np.frombuffer(bytes(np.asarray(occ.data, dtype=np.int8)), dtype=np.int8).reshape(rows, cols)
    np.testing.assert_array_equal(data == 100, grid.occupancy > 0)
    np.testing.assert_array_equal(data == -1, grid.occupancy < 0)
    (markers,) = topics["/estimate/landmarks"]
    assert [m.id for m in markers.markers] == list(landmarks.landmark_id)
    np.testing.assert_allclose([[m.pose.position.x, m.pose.position.y] for m in markers.markers], landmarks.xy)


def test_the_estimated_odom_frames_put_each_robot_where_the_method_does(posegraph_run):
    mcap, run_dir, _ = posegraph_run
    ds = mcap_io.read_dataset(mcap)
    est, _ = estimates.read_trajectories(run_dir / "estimate.mcap")
    tf = by_topic(run_dir / "estimate.mcap")["/tf"]
    for r, traj in est.items():
        t, odom_in_map = transforms(tf, "map", f"{r}/odom")
        keep = viewer_topics.thinned(traj.t)
        np.testing.assert_allclose(t, traj.t[keep], atol=1e-9)
        odom = ds.robots[r].odom
        base_in_odom, _ = interpolate_poses(Poses(t=odom.t, pose=odom.pose), t)
        assert_poses(compose(odom_in_map, base_in_odom), traj.pose[keep], atol=1e-6)


def test_the_alignment_puts_the_estimate_on_the_ground_truth(posegraph_run):
    mcap, run_dir, evaluation = posegraph_run
    ds = mcap_io.read_dataset(mcap)
    est, _ = estimates.read_trajectories(run_dir / "estimate.mcap")
    frames, meta = alignment.read_alignment(evaluate_stage.tf_path(evaluation))
    assert list(frames) == ["map"] and meta == {"dataset": "tiny", "method": "posegraph", "seed": "1"}
    ev = read_evaluation(evaluation)
    assert evaluate_stage.WORLD_FRAMES not in ev  # the JSON is what it was
    sq = []
    for r, traj in est.items():
        gt, inside = interpolate_poses(ds.robots[r].ground_truth, traj.t)
        d = compose(frames["map"], traj.pose)[inside, :2] - gt[inside, :2]
        sq.append((d**2).sum(axis=1))
    rmse = float(np.sqrt(np.concatenate(sq).mean()))
    assert rmse == pytest.approx(ev["metrics"]["team_ape_rmse"], abs=0.01)
    # without the alignment the common frame (robot1's start) is far from the world's
    assert np.linalg.norm(frames["map"][:2]) > 1.0


def test_read_dataset_returns_what_it_did_before_the_viewer_topics(tiny, tmp_path, monkeypatch):
    source = mcap_io.read_dataset(tiny)
    ds = mcap_io.read_dataset(mcap_io.write_dataset(tmp_path / "after.mcap", source))
    monkeypatch.setattr(mcap_io, "_write_dataset_frames", lambda *a: None)
    before = mcap_io.read_dataset(mcap_io.write_dataset(tmp_path / "before.mcap", source))
    assert "/tf" not in mcap_io.topic_counts(tmp_path / "before.mcap") and "/tf" in mcap_io.topic_counts(tiny)
    for r in ds.robot_names():
        for kind in ("odom", "scans", "ground_truth", "landmarks", "detections"):
            a, b = getattr(ds.robots[r], kind), getattr(before.robots[r], kind)
            for name, value in vars(a).items():
                np.testing.assert_array_equal(getattr(b, name), value, err_msg=f"{r} {kind} {name}")
    np.testing.assert_array_equal(ds.grid_map.occupancy, before.grid_map.occupancy)
    np.testing.assert_array_equal(ds.landmark_map.xy, before.landmark_map.xy)
    assert ds.metadata == before.metadata


# ---------------------------------------------------------------------------
# the workflow and the layout


def test_the_evaluate_rule_declares_the_alignment_files(tmp_path):
    cfg = tmp_path / "config.yaml"
    cfg.write_text(
        yaml.safe_dump(
            {
                "data_root": None,
                "datasets": ["landmark_field"],
                "seeds": [1, 2],
                "methods": {"odometry": {"module": "odometry", "params": {"init": "oracle"}}},
                "comparisons": [],
                "results": str(tmp_path / "r"),
            }
        )
    )
    out = subprocess.run(
        [SNAKEMAKE, "-n", "-p", "--configfile", str(cfg), "--replace-workflow-config"],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=os.environ | {"HOME": str(tmp_path)},
    )
    assert out.returncode == 0, out.stderr[-3000:]
    jobs = out.stdout + out.stderr
    assert "eval/landmark_field/odometry/seed1.tf.mcap" in jobs and "seed2.tf.mcap" in jobs
    command = next(ln for ln in jobs.splitlines() if " evaluate --mcap " in ln)
    out_args = command.split("--out ", 1)[1].split(" --log", 1)[0].split()
    assert [Path(a).name for a in out_args] == ["seed1.json", "seed2.json"]


def test_the_layout_follows_world_and_shows_the_viewer_topics(posegraph_run):
    mcap, run_dir, _ = posegraph_run
    layout = json.loads((REPO / "reports" / "foxglove_layout.json").read_text())
    panel = layout["layout"]
    config = layout["configById"][panel]
    assert panel.startswith("3D!") and config["followTf"] == "world"
    assert set(layout) >= {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    carried = set(mcap_io.topic_counts(mcap)) | set(mcap_io.topic_counts(run_dir / "estimate.mcap"))
    wanted = {"/world/map", "/estimate/map", "/estimate/landmarks"} | {
        f"/{r}/{kind}" for r in ("robot1", "robot2") for kind in ("scan", "ground_truth_path", "estimate_path")
    }
    assert wanted <= carried
    assert all(config["topics"][t]["visible"] for t in wanted)
