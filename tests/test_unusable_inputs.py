"""Inputs that would give a dataset no method can run on are rejected at
conversion: through the CLI, with exit code 2, one `error: <file>: <problem>`
line naming the offending file, and no MCAP written."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from mrslam.core.streams import (
    Dataset,
    LandmarkMap,
    LandmarkObservations,
    Odometry,
    Poses,
    RobotDetections,
    RobotStreams,
    Scans,
)
from mrslam.datasets import registry
from mrslam.datasets.carmen import CarmenLaser, CarmenOdometry, CarmenTruePos
from mrslam.datasets.carmen_writer import write_carmen
from mrslam.datasets.convert import Sources, build, check_usable
from mrslam.datasets.mrclam_writer import write_mrclam
from mrslam.datasets.rosbag_vicon_writer import write_rosbag_vicon
from mrslam.pipelines import cli
from mrslam.records.errors import ConfigError, DataError, FormatError

from helpers import toy_dataset

MRCLAM_HEADER = "# UTIAS Multi-Robot Cooperative Localization and Mapping Dataset\n# empty\n# Odometry\n# columns\n"


# ---------------------------------------------------------------------------
# a registry and a data root in tmp_path


@pytest.fixture
def reg(tmp_path, monkeypatch) -> Path:
    """A registry folder in tmp_path that the CLI loads entries from."""
    folder = tmp_path / "registry"
    folder.mkdir()
    # the environment variable would override --data-root
    monkeypatch.delenv(registry.ENV_DATA_ROOT, raising=False)
    load = registry.load_entry
    monkeypatch.setattr(registry, "load_entry", lambda name, registry_dir=folder: load(name, registry_dir))
    return folder


@pytest.fixture
def root(tmp_path) -> Path:
    folder = tmp_path / "root"
    folder.mkdir()
    return folder


def add_entry(
    reg: Path, root: Path, name: str, fmt: str, robots: int, files: list[str], protocol: dict | None = None
) -> Path:
    """Write `reg/<name>/dataset.yaml` for `files` (relative to `root`, which
    must hold them: their checksums are recorded)."""
    data = {
        "name": name,
        "format": fmt,
        "description": f"test dataset {name}",
        "citation": "Nobody, a test dataset, 2026.",
        "robots": robots,
        "seed": 1,
        "files": [{"path": f, "sha256": hashlib.sha256((root / f).read_bytes()).hexdigest()} for f in files],
    }
    if protocol:
        data["protocol"] = protocol
    folder = reg / name
    folder.mkdir(exist_ok=True)
    (folder / "dataset.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return folder / "dataset.yaml"


def convert_cli(capsys, name: str, root: Path, out: Path) -> tuple[int, str]:
    """Run `mrslam convert`; the exit code and the one error line."""
    code = cli.main(["convert", "--dataset", name, "--data-root", str(root), "--out", str(out)])
    err = capsys.readouterr().err.splitlines()
    errors = [line for line in err if line.startswith("error: ")]
    # the progress notices start with "[mrslam": everything else is the error
    assert all(line.startswith("[mrslam ") for line in err if line not in errors), err
    assert len(errors) <= 1, err
    return code, errors[0] if errors else ""


def assert_rejected(capsys, name: str, root: Path, tmp_path: Path, *words: str) -> str:
    out = tmp_path / "out" / f"{name}.mcap"
    code, line = convert_cli(capsys, name, root, out)
    assert code == 2 and line, line
    for word in words:
        assert word in line, line
    assert not out.exists()
    assert not (out.parent.exists() and any(out.parent.iterdir()))
    return line


# ---------------------------------------------------------------------------
# MRCLAM


def mrclam_dataset(n_robots: int = 2) -> Dataset:
    robots = {}
    for k in range(1, n_robots + 1):
        t = np.round(np.arange(30) * 0.1 + 0.01 * k, 6)
        twist = np.column_stack([np.full(30, 0.2), np.full(30, 0.1)])
        robots[f"robot{k}"] = RobotStreams(
            name=f"robot{k}",
            odom=Odometry(t=t, pose=np.zeros((30, 3)), twist=twist),
            ground_truth=Poses(t=t, pose=np.column_stack([t, 0.5 * t, np.zeros(30)])),
            landmarks=LandmarkObservations(
                t=t[::5], landmark_id=np.full(6, 10 + k % 2), range=np.full(6, 2.0), bearing=np.full(6, 0.1)
            ),
            detections=RobotDetections(t=t[:1], robot=[k % n_robots + 1], range=[1.0], bearing=[0.0], heading=[np.nan]),
        )
    lmap = LandmarkMap(landmark_id=[10, 11], xy=[[1.0, 2.0], [3.0, -1.0]], sd=np.full((2, 2), 0.001))
    return Dataset(name="tiny", robots=robots, landmark_map=lmap)


def mrclam_files(folder: str, n_robots: int = 2) -> list[str]:
    files = [f"{folder}/Barcodes.dat", f"{folder}/Landmark_Groundtruth.dat"]
    return files + [
        f"{folder}/Robot{k}_{kind}.dat"
        for k in range(1, n_robots + 1)
        for kind in ("Odometry", "Measurement", "Groundtruth")
    ]


@pytest.fixture
def mrclam_root(root) -> Path:
    write_mrclam(root / "mrclam" / "tiny", mrclam_dataset(), time_origin_unix=1.2e9)
    return root


def test_a_good_mrclam_folder_converts(reg, mrclam_root, tmp_path, capsys):
    add_entry(reg, mrclam_root, "tiny", "mrclam", 2, mrclam_files("mrclam/tiny"))
    out = tmp_path / "tiny.mcap"
    assert convert_cli(capsys, "tiny", mrclam_root, out) == (0, "")
    assert out.is_file()


@pytest.mark.parametrize(
    "text",
    ["", MRCLAM_HEADER, MRCLAM_HEADER + "1200000000.5 \t 0.1 \t 0.0\n"],
    ids=["empty", "header only", "one record"],
)
def test_empty_odometry_file_is_named(reg, mrclam_root, tmp_path, capsys, text):
    (mrclam_root / "mrclam" / "tiny" / "Robot1_Odometry.dat").write_text(text)
    add_entry(reg, mrclam_root, "tiny", "mrclam", 2, mrclam_files("mrclam/tiny"))
    line = assert_rejected(capsys, "tiny", mrclam_root, tmp_path, "Robot1_Odometry.dat: ", "odometry record")
    assert "needs at least 2" in line


def test_empty_ground_truth_file_is_named(reg, mrclam_root, tmp_path, capsys):
    (mrclam_root / "mrclam" / "tiny" / "Robot2_Groundtruth.dat").write_text(MRCLAM_HEADER)
    add_entry(reg, mrclam_root, "tiny", "mrclam", 2, mrclam_files("mrclam/tiny"))
    assert_rejected(capsys, "tiny", mrclam_root, tmp_path, "Robot2_Groundtruth.dat: ", "no ground-truth records")


def test_mrclam_robot_count_must_match_the_files(reg, mrclam_root, tmp_path, capsys):
    yaml_path = add_entry(reg, mrclam_root, "tiny", "mrclam", 3, mrclam_files("mrclam/tiny"))
    assert_rejected(capsys, "tiny", mrclam_root, tmp_path, str(yaml_path), "'robots': 3", "Robot1, Robot2")


def test_mrclam_robot_without_its_three_files_listed(reg, mrclam_root, tmp_path, capsys):
    files = [f for f in mrclam_files("mrclam/tiny") if not f.endswith("Robot2_Measurement.dat")]
    yaml_path = add_entry(reg, mrclam_root, "tiny", "mrclam", 2, files)
    assert_rejected(capsys, "tiny", mrclam_root, tmp_path, str(yaml_path), "Robot2_Measurement.dat is not listed")


def test_mrclam_robot_count_must_match_the_barcodes(reg, root, tmp_path, capsys):
    # three robots in the data, two in dataset.yaml (Robot3's files exist but are not listed)
    write_mrclam(root / "mrclam" / "tiny", mrclam_dataset(3), time_origin_unix=1.2e9)
    yaml_path = add_entry(reg, root, "tiny", "mrclam", 2, mrclam_files("mrclam/tiny"))
    assert_rejected(capsys, "tiny", root, tmp_path, str(yaml_path), "'robots': 2", "3 robots")


def test_mrclam_data_without_landmark_observations_is_rejected(reg, root, tmp_path, capsys):
    ds = mrclam_dataset()
    for rs in ds.robots.values():
        rs.landmarks = None
    write_mrclam(root / "mrclam" / "tiny", ds, time_origin_unix=1.2e9)
    add_entry(reg, root, "tiny", "mrclam", 2, mrclam_files("mrclam/tiny"))
    assert_rejected(capsys, "tiny", root, tmp_path, "mrclam/tiny: ", "nothing to observe")


def test_a_robot_that_never_sees_a_landmark_or_a_robot_is_legal(reg, root, tmp_path, capsys):
    ds = mrclam_dataset()
    ds.robots["robot2"].landmarks = None
    ds.robots["robot2"].detections = None
    write_mrclam(root / "mrclam" / "tiny", ds, time_origin_unix=1.2e9)
    add_entry(reg, root, "tiny", "mrclam", 2, mrclam_files("mrclam/tiny"))
    assert convert_cli(capsys, "tiny", root, tmp_path / "tiny.mcap") == (0, "")


# ---------------------------------------------------------------------------
# CARMEN: one log split into segments, and one log per robot


def carmen_laser(n: int, t0: float = 100.0, beams: int = 181) -> CarmenLaser:
    t = t0 + 0.2 * np.arange(n)
    pose = np.column_stack([0.1 * np.arange(n), np.zeros(n), np.zeros(n)])
    return CarmenLaser(t=t, ranges=np.full((n, beams), 5.0, np.float32), laser_pose=pose, odom_pose=pose)


def carmen_odom(n: int, t0: float = 100.0) -> CarmenOdometry:
    t = t0 + 0.2 * np.arange(n) - 0.01
    return CarmenOdometry(t=t, pose=np.column_stack([0.1 * np.arange(n), np.zeros(n), np.zeros(n)]))


def carmen_truepos(n: int, t0: float = 100.0) -> CarmenTruePos:
    t = t0 + 0.2 * np.arange(n) - 0.005
    pose = np.column_stack([0.1 * np.arange(n), np.zeros(n), np.zeros(n)])
    return CarmenTruePos(t=t, true_pose=pose, odom_pose=pose)


SPLIT = {"split": {"segments": 2}, "odometry": {"source": "simulated"}}


def test_a_good_split_log_converts(reg, root, tmp_path, capsys):
    write_carmen(root / "radish" / "mini.log", flaser=carmen_laser(40))
    add_entry(reg, root, "mini", "carmen", 2, ["radish/mini.log"], SPLIT)
    assert convert_cli(capsys, "mini", root, tmp_path / "mini.mcap") == (0, "")


def test_robot_count_must_match_the_split(reg, root, tmp_path, capsys):
    write_carmen(root / "radish" / "mini.log", flaser=carmen_laser(40))
    yaml_path = add_entry(reg, root, "mini", "carmen", 3, ["radish/mini.log"], SPLIT)
    line = assert_rejected(capsys, "mini", root, tmp_path, str(yaml_path), "'robots': 3", "segments is 2")
    # the line of `robots:` in the file
    number = int(line.split(str(yaml_path) + ":")[1].split(":")[0])
    assert yaml_path.read_text().splitlines()[number - 1].startswith("robots:")


@pytest.mark.parametrize(
    "n, boundaries, segment, got",
    [
        (3, None, 2, 1),  # too short a log for two segments
        (40, [0.0, 0.01, 1.0], 1, 0),  # no FLASER lines in the first segment
        (40, [0.0, 0.5, 0.99, 1.0], 3, 0),  # nor in the last
    ],
)
def test_a_segment_without_enough_scans_names_the_log(reg, root, tmp_path, capsys, n, boundaries, segment, got):
    write_carmen(root / "radish" / "mini.log", flaser=carmen_laser(n))
    k = 2 if boundaries is None else len(boundaries) - 1
    split = {"segments": k} | ({"boundaries": boundaries} if boundaries else {})
    add_entry(reg, root, "mini", "carmen", k, ["radish/mini.log"], SPLIT | {"split": split})
    assert_rejected(
        capsys,
        "mini",
        root,
        tmp_path,
        "radish/mini.log: ",
        f"segment {segment} of {k} (robot{segment}) gets {got} of the log's {n} scans",
    )


def test_a_split_log_without_flaser_lines_is_named(reg, root, tmp_path, capsys):
    write_carmen(root / "radish" / "mini.log", odom=carmen_odom(40))
    add_entry(reg, root, "mini", "carmen", 2, ["radish/mini.log"], SPLIT)
    assert_rejected(capsys, "mini", root, tmp_path, "radish/mini.log: ", "no FLASER scans")


def per_robot_logs(root: Path, n_robots: int = 2, **override) -> list[str]:
    files = []
    for k in range(1, n_robots + 1):
        records = {"flaser": carmen_laser(30), "odom": carmen_odom(30), "truepos": carmen_truepos(30)}
        records |= override.get(f"robot{k}", {})
        write_carmen(root / "logs" / f"robot{k}.log", **{key: v for key, v in records.items() if v is not None})
        files.append(f"logs/robot{k}.log")
    return files


def test_good_per_robot_logs_convert(reg, root, tmp_path, capsys):
    add_entry(reg, root, "mini", "carmen", 2, per_robot_logs(root))
    assert convert_cli(capsys, "mini", root, tmp_path / "mini.mcap") == (0, "")


@pytest.mark.parametrize(
    "override, words",
    [
        ({"flaser": None}, ["no FLASER scans"]),
        ({"odom": carmen_odom(1)}, ["1 ODOM line", "at least 2"]),
        ({"truepos": None}, ["no TRUEPOS lines, but robot1.log has them"]),
        ({"flaser": carmen_laser(30, beams=1)}, ["FLASER scans have 1 beams"]),
    ],
    ids=["no FLASER", "one ODOM", "no TRUEPOS", "one beam"],
)
def test_a_per_robot_log_without_what_the_robot_needs_is_named(reg, root, tmp_path, capsys, override, words):
    add_entry(reg, root, "mini", "carmen", 2, per_robot_logs(root, robot2=override))
    assert_rejected(capsys, "mini", root, tmp_path, "logs/robot2.log:", *words)


def test_per_robot_logs_must_match_the_robot_count(reg, root, tmp_path, capsys):
    yaml_path = add_entry(reg, root, "mini", "carmen", 3, per_robot_logs(root))
    assert_rejected(capsys, "mini", root, tmp_path, str(yaml_path), "2 logs for 3 robots")


# ---------------------------------------------------------------------------
# DP-SLAM


def dpslam_log(path: Path, pairs: int) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    laser = "Laser 181 " + " ".join(["2.5"] * 181)
    path.write_text("".join(f"Odometry {0.1 * i} 0 0 \n{laser} \n" for i in range(pairs)))


def test_dpslam_is_one_robot(reg, root, tmp_path, capsys):
    dpslam_log(root / "dpslam" / "mini.log", 10)
    yaml_path = add_entry(reg, root, "mini", "dpslam", 2, ["dpslam/mini.log"])
    assert_rejected(capsys, "mini", root, tmp_path, str(yaml_path), "'robots': 2", "one robot")


@pytest.mark.parametrize("pairs", [0, 1])
def test_dpslam_log_with_too_few_pairs_is_named(reg, root, tmp_path, capsys, pairs):
    dpslam_log(root / "dpslam" / "mini.log", pairs)
    add_entry(reg, root, "mini", "dpslam", 1, ["dpslam/mini.log"])
    assert_rejected(capsys, "mini", root, tmp_path, "dpslam/mini.log: ", "Odometry/Laser pair", "at least 2")


# ---------------------------------------------------------------------------
# ROS bags + Vicon CSV


def vicon_dataset() -> Dataset:
    robots = {}
    for k in (1, 2):
        t = np.arange(20) * 0.1
        pose = np.column_stack([0.1 * t, np.zeros(20), np.zeros(20)])
        gt_t = np.arange(200) * 0.01
        robots[f"robot{k}"] = RobotStreams(
            name=f"robot{k}",
            odom=Odometry(t=t, pose=pose, twist=np.zeros((20, 2))),
            scans=Scans(
                t=t,
                ranges=np.full((20, 11), 2.0, np.float32),
                angle_min=-math.pi / 2,
                angle_increment=math.pi / 10,
                range_min=0.02,
                range_max=5.6,
            ),
            ground_truth=Poses(t=gt_t, pose=np.column_stack([gt_t, np.zeros(200), np.zeros(200)])),
        )
    return Dataset(name="lab", robots=robots)


def test_a_good_recording_converts(reg, root, tmp_path, capsys):
    write_rosbag_vicon(root / "lab", vicon_dataset())
    add_entry(reg, root, "lab", "rosbag_vicon", 2, ["lab/robot1.bag", "lab/robot2.bag", "lab/vicon.csv"])
    assert convert_cli(capsys, "lab", root, tmp_path / "lab.mcap") == (0, "")


def test_bags_must_match_the_robot_count(reg, root, tmp_path, capsys):
    write_rosbag_vicon(root / "lab", vicon_dataset())
    yaml_path = add_entry(reg, root, "lab", "rosbag_vicon", 3, ["lab/robot1.bag", "lab/robot2.bag", "lab/vicon.csv"])
    assert_rejected(capsys, "lab", root, tmp_path, str(yaml_path), "2 .bag", "robots: 3 needs 3 .bag files")


def test_a_bag_without_scans_is_named(reg, root, tmp_path, capsys):
    ds = vicon_dataset()
    ds.robots["robot2"].scans = Scans(
        t=np.zeros(0),
        ranges=np.zeros((0, 11), np.float32),
        angle_min=-1.0,
        angle_increment=0.2,
        range_min=0.0,
        range_max=5.0,
    )
    write_rosbag_vicon(root / "lab", ds)
    add_entry(reg, root, "lab", "rosbag_vicon", 2, ["lab/robot1.bag", "lab/robot2.bag", "lab/vicon.csv"])
    assert_rejected(capsys, "lab", root, tmp_path, "lab/robot2.bag: ", "robot2 has a laser but no scans")


def test_a_subject_never_seen_by_the_motion_capture_is_named(reg, root, tmp_path, capsys):
    write_rosbag_vicon(root / "lab", vicon_dataset())
    csv = root / "lab" / "vicon.csv"
    rows = csv.read_text().splitlines()
    # blank robot2's six cells in every frame: its markers were never visible
    blank = [",".join(row.split(",")[:8] + [""] * 6) for row in rows[5:]]
    csv.write_text("\n".join(rows[:5] + blank) + "\n")
    add_entry(reg, root, "lab", "rosbag_vicon", 2, ["lab/robot1.bag", "lab/robot2.bag", "lab/vicon.csv"])
    assert_rejected(capsys, "lab", root, tmp_path, "lab/vicon.csv: ", "subject robot2 has no frame")


# ---------------------------------------------------------------------------
# the check of the finished dataset, on its own


def entry_for(tmp_path: Path, robots: int) -> registry.DatasetEntry:
    return registry.DatasetEntry(
        name="toy",
        folder=tmp_path,
        format="carmen",
        description="toy",
        citation="Nobody, a toy, 2026.",
        robots=robots,
        files=(),
    )


def toy() -> Dataset:
    ds = toy_dataset(2)
    for rs in ds.robots.values():
        rs.detections = RobotDetections(
            t=rs.odom.t[:2], robot=[3 - rs.index] * 2, range=[1.0, 2.0], bearing=[0.0, 0.1], heading=[np.nan, 0.0]
        )
        order = np.argsort(rs.landmarks.t)
        rs.landmarks = LandmarkObservations(
            t=rs.landmarks.t[order],
            landmark_id=rs.landmarks.landmark_id,
            range=rs.landmarks.range,
            bearing=rs.landmarks.bearing,
        )
    return ds


def scans_like(scans: Scans, **change) -> Scans:
    fields = dict(
        t=scans.t,
        ranges=scans.ranges,
        angle_min=scans.angle_min,
        angle_increment=scans.angle_increment,
        range_min=scans.range_min,
        range_max=scans.range_max,
    )
    return Scans(**(fields | change))


def _robot2(ds: Dataset) -> RobotStreams:
    return ds.robots["robot2"]


def _nan_range(ds):
    r = _robot2(ds).scans.ranges.copy()
    r[3, 4] = np.nan
    _robot2(ds).scans = scans_like(_robot2(ds).scans, ranges=r)


def _odom_back_in_time(ds):
    o = _robot2(ds).odom
    t = o.t.copy()
    t[5] = t[3]
    _robot2(ds).odom = Odometry(t=t, pose=o.pose, twist=o.twist)


def _odom_before_the_origin(ds):
    o = _robot2(ds).odom
    _robot2(ds).odom = Odometry(t=o.t - o.t[0] - 0.5, pose=o.pose, twist=o.twist)


def _rename(ds):
    ds.robots["robot3"] = ds.robots.pop("robot2")
    ds.robots["robot3"].name = "robot3"


BROKEN = [
    ("robot names", _rename, "robot1, robot3; they must be robot1..robot2"),
    (
        "one odometry record",
        lambda ds: setattr(_robot2(ds), "odom", Odometry(t=[0.0], pose=[[0.0, 0.0, 0.0]], twist=[[0.0, 0.0]])),
        "robot2 has 1 odometry record",
    ),
    ("odometry back in time", _odom_back_in_time, "robot2: odometry record 6"),
    ("odometry before the time origin", _odom_before_the_origin, "before the dataset's time origin"),
    ("non-finite pose", lambda ds: _robot2(ds).odom.pose.__setitem__((4, 0), np.inf), "odometry poses of record 5"),
    (
        "no scans",
        lambda ds: setattr(
            _robot2(ds), "scans", scans_like(_robot2(ds).scans, t=np.zeros(0), ranges=np.zeros((0, 37), np.float32))
        ),
        "robot2 has a laser but no scans",
    ),
    ("scans on one robot only", lambda ds: setattr(_robot2(ds), "scans", None), "robot2 has no laser scans"),
    (
        "range_max below range_min",
        lambda ds: setattr(_robot2(ds), "scans", scans_like(_robot2(ds).scans, range_min=3.0, range_max=2.0)),
        "0 <= range_min < range_max",
    ),
    (
        "one beam",
        lambda ds: setattr(_robot2(ds), "scans", scans_like(_robot2(ds).scans, ranges=_robot2(ds).scans.ranges[:, :1])),
        "1 beams",
    ),
    ("NaN range", _nan_range, "scan 4, beam 4: range nan"),
    (
        "empty ground truth",
        lambda ds: setattr(_robot2(ds), "ground_truth", Poses(t=np.zeros(0), pose=np.zeros((0, 3)))),
        "ground-truth stream without records",
    ),
    ("detection of itself", lambda ds: _robot2(ds).detections.robot.__setitem__(0, 2), "detects robot 2"),
    ("detection of no robot", lambda ds: _robot2(ds).detections.robot.__setitem__(0, 7), "detects robot 7"),
    ("negative landmark range", lambda ds: _robot2(ds).landmarks.range.__setitem__(0, -1.0), "must be finite"),
]


def test_the_toy_dataset_passes(tmp_path):
    check_usable(toy(), entry_for(tmp_path, 2), Sources(tmp_path / "in.log"))


@pytest.mark.parametrize("what, breaks, words", BROKEN, ids=[b[0] for b in BROKEN])
def test_an_unusable_dataset_is_rejected_naming_the_source(tmp_path, what, breaks, words):
    ds = toy()
    breaks(ds)
    sources = Sources(
        tmp_path / "all",
        {("robot2", s): tmp_path / "robot2.log" for s in ("odom", "scans", "ground_truth", "landmarks", "detections")},
    )
    with pytest.raises(FormatError) as err:
        check_usable(ds, entry_for(tmp_path, 2), sources)
    assert words in str(err.value)
    assert "\n" not in str(err.value)
    assert err.value.path == str(tmp_path / ("all" if what == "robot names" else "robot2.log"))


def test_empty_landmark_and_detection_streams_are_legal(tmp_path):
    ds = toy()
    empty = dict(t=np.zeros(0), range=np.zeros(0), bearing=np.zeros(0))
    _robot2(ds).landmarks = LandmarkObservations(landmark_id=np.zeros(0, np.int64), **empty)
    _robot2(ds).detections = RobotDetections(robot=np.zeros(0, np.int64), heading=np.zeros(0), **empty)
    check_usable(ds, entry_for(tmp_path, 2), Sources(tmp_path))


def test_robot_count_differing_from_the_entry_names_dataset_yaml(tmp_path):
    (tmp_path / "dataset.yaml").write_text("name: toy\nrobots: 3\n")
    with pytest.raises(ConfigError) as err:
        check_usable(toy(), entry_for(tmp_path, 3), Sources(tmp_path))
    assert err.value.path == str(tmp_path / "dataset.yaml") and err.value.line == 2
    assert "'robots': 3, but the input gives 2 robot(s)" in err.value.problem


def test_simulated_entry_without_its_raw_folder_is_an_error(tmp_path):
    with pytest.raises(DataError, match="simulated"):
        build(registry.load_entry("vicon_lab"), tmp_path)
