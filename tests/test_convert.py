"""Real data sets -> canonical MCAP, checked with our reader and with evo."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrslam.core.se2 import between
from mrslam.datasets import formats, mcap_io, registry
from mrslam.datasets.convert import build, convert
from mrslam.records.errors import ChecksumError, ConfigError, FormatError, MissingFileError

BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def converted(tmp_path_factory, data_root):
    """Each real dataset converted once for the module."""
    out = tmp_path_factory.mktemp("mcap")
    paths = {}
    for name in ("intel", "csail", "fr079", "mrclam6", "loop5"):
        paths[name] = convert(registry.load_entry(name), data_root, out / f"{name}.mcap")
    return paths


@pytest.mark.parametrize(
    "name, robots, scans, beams", [("intel", 2, 910, 180), ("csail", 2, 406, 361), ("fr079", 2, 4791, 360)]
)
def test_radish_split_has_two_robots_sharing_all_scans(converted, name, robots, scans, beams):
    ds = mcap_io.read_dataset(converted[name])
    assert ds.robot_names() == [f"robot{k}" for k in range(1, robots + 1)]
    assert sum(len(ds.robots[r].scans) for r in ds.robots) == scans
    for rs in ds.robots.values():
        assert rs.scans.n_beams == beams
        assert rs.scans.angle_min == pytest.approx(-np.pi / 2)
        assert rs.odom.t[0] == 0.0 and np.all(np.diff(rs.odom.t) > 0)
        np.testing.assert_array_equal(rs.odom.pose[0], 0.0)
        # simulated odometry drifts from the reference, but not wildly over a segment
        ref = between(rs.ground_truth.pose[0], rs.ground_truth.pose)
        drift = np.hypot(*(rs.odom.pose[:, :2] - ref[:, :2]).T)
        assert 0 < np.median(drift) < 20.0
    meta = ds.metadata
    assert "simulated" in meta["protocol.odometry"]
    assert json.loads(meta["inputs.sha256"]) == {f.path: f.sha256 for f in registry.load_entry(name).files}
    assert json.loads(meta["skipped"])[f"{Path(registry.load_entry(name).files[0].path).name}"]["NEFF"] == scans


def test_mrclam6_has_five_robots_landmarks_and_detections(converted):
    ds = mcap_io.read_dataset(converted["mrclam6"])
    assert ds.robot_names() == [f"robot{k}" for k in range(1, 6)]
    assert len(ds.landmark_map) == 15
    for rs in ds.robots.values():
        assert rs.scans is None
        assert len(rs.landmarks) > 500 and len(rs.ground_truth) > 10000
        assert np.all(np.isfinite(rs.odom.twist))
        assert set(np.unique(rs.detections.robot)) <= set(range(1, 6)) - {rs.index}
    assert ds.metadata["ground_truth"] == "Vicon motion capture"


def test_loop5_has_one_robot_with_recorded_odometry(converted):
    ds = mcap_io.read_dataset(converted["loop5"])
    rs = ds.robots["robot1"]
    assert len(rs.scans) == 551 and rs.scans.n_beams == 181 and rs.ground_truth is None
    assert ds.metadata["ground_truth"] == "none"
    assert np.allclose(np.diff(rs.scans.t), 0.2)


@pytest.mark.parametrize(
    "name, topic",
    [
        ("intel", "/robot1/ground_truth"),
        ("mrclam6", "/robot3/ground_truth"),
        ("fr079", "/robot2/odom"),
        ("loop5", "/robot1/odom"),
    ],
)
def test_evo_traj_reads_converted_files(converted, name, topic, tmp_path):
    out = subprocess.run(
        [str(BIN / "evo_traj"), "mcap", str(converted[name]), topic],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=os.environ | {"HOME": str(tmp_path)},
    )
    assert out.returncode == 0, out.stderr
    assert "poses" in out.stdout


def test_conversion_is_byte_identical_run_after_run(converted, data_root, tmp_path):
    again = convert(registry.load_entry("csail"), data_root, tmp_path / "csail.mcap")
    assert again.read_bytes() == converted["csail"].read_bytes()


def test_corrupted_input_fails_the_checksum_before_parsing(data_root, tmp_path):
    entry = registry.load_entry("csail")
    root = tmp_path / "root"
    (root / "radish").mkdir(parents=True)
    data = (data_root / entry.files[0].path).read_bytes()
    (root / entry.files[0].path).write_bytes(data[:-100])
    with pytest.raises(ChecksumError, match="csail-corrected.log.gz"):
        build(entry, root)


def test_missing_input_names_the_file(tmp_path):
    with pytest.raises(MissingFileError, match="intel-corrected.log.gz"):
        build(registry.load_entry("intel"), tmp_path)


def test_every_shipped_entry_passes_its_format_check():
    for name in registry.list_datasets():
        entry = registry.load_entry(name)
        formats.find(entry.format).check_entry(entry)


def test_robot_count_that_the_split_cannot_produce_names_dataset_yaml(tmp_path):
    entry = dataclasses.replace(registry.load_entry("intel"), robots=3)
    # checked before any input is opened: tmp_path holds none
    with pytest.raises(ConfigError) as err:
        build(entry, tmp_path)
    assert err.value.path.endswith("intel/dataset.yaml")
    assert "'robots': 3" in err.value.problem and "segments is 2" in err.value.problem


@pytest.fixture(scope="module")
def landmark_field_raw(tmp_path_factory):
    from mrslam.datasets.simulator import generate

    raw = tmp_path_factory.mktemp("landmark_field") / "raw"
    generate(registry.load_entry("landmark_field").folder, raw)
    return raw


def test_simulated_dataset_with_an_empty_odometry_file_names_it(landmark_field_raw, tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(landmark_field_raw, raw)
    (raw / "Robot1_Odometry.dat").write_text("")
    with pytest.raises(FormatError, match="Robot1_Odometry.dat: no odometry records"):
        convert(registry.load_entry("landmark_field"), None, tmp_path / "out.mcap", raw_dir=raw)
    assert not (tmp_path / "out.mcap").exists()


def test_the_maximum_range_comes_from_the_protocol_the_param_a_marker_or_the_default():
    from mrslam.datasets.formats.carmen import _carmen_range_max

    rng = np.random.default_rng(0)
    walls = rng.uniform(0.5, 20.0, size=(200, 181)).round(2)
    marked = walls.copy()
    marked[:, ::10] = 50.0  # a no-return marker in ~10 % of the readings, no PARAM line
    value, note = _carmen_range_max({}, {}, marked, 81.83)
    assert value == 50.0 and "no-return marker" in note and "protocol.laser.range_max" in note
    assert _carmen_range_max({"range_max": 40.0}, {}, marked, 81.83)[0] == 40.0
    value, note = _carmen_range_max({}, {"robot_front_laser_max": "50"}, walls, 50.0)
    assert value == 50.0 and "PARAM robot_front_laser_max" in note
    # no marker: the largest reading is a wall seen once
    value, note = _carmen_range_max({}, {}, walls, 81.83)
    assert value == 81.83 and "CARMEN's default" in note
    # the log's own no-return code at the default (Intel: 81.83) is no marker below it
    coded = walls.copy()
    coded[:, ::5] = 81.83
    value, note = _carmen_range_max({}, {}, coded, 81.83)
    assert value == 81.83 and "no-return code" in note
