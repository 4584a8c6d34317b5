"""Export to CARMEN logs and TUM ground truth (datasets/carmen_export.py):
read back with the repository's CARMEN and TUM readers and its CARMEN
conversion, equal to the canonical realisation as far as the text keeps."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mrslam.core.se2 import between, wrap
from mrslam.core.streams import Dataset, Odometry, Scans
from mrslam.datasets import formats, mcap_io, registry
from mrslam.datasets.carmen import read_carmen
from mrslam.datasets.carmen_export import (
    read_carmen_logs,
    read_tum_ground_truth,
    write_carmen_logs,
    write_tum_ground_truth,
)
from mrslam.datasets.convert import build
from mrslam.records.errors import DataError

from helpers import toy_dataset

# write_carmen prints ranges with 4 decimals: within 5e-5 m of the float32
# value, and reading the text back rounds to the nearest float32 again
# (half an ulp: 4.8e-7 m at 10 m, the toy's range_max)
RANGE_TOL = 5e-5 + 4.8e-7


def canonical(tmp_path: Path) -> Dataset:
    """The toy realisation through the canonical MCAP, with beams without
    return and unknown velocities."""
    ds = toy_dataset()
    rs = ds.robots["robot1"]
    ranges = rs.scans.ranges.copy()
    ranges[::2, ::5] = np.inf
    rs.scans = replace(rs.scans, ranges=ranges)
    rs.odom.twist[::4] = np.nan
    ds.robots["robot2"].ground_truth = None
    return mcap_io.read_dataset(mcap_io.write_dataset(tmp_path / "toy.mcap", ds))


def assert_carmen_equal(back, ds: Dataset, ranges_exact: bool = False) -> None:
    """`back` (read from the logs) against the realisation, to what CARMEN text keeps."""
    assert sorted(back) == ds.robot_names()
    for r in ds.robot_names():
        a, b = ds.robots[r], back[r]
        # times, poses and velocities: shortest round-trip repr, bit-exact
        np.testing.assert_array_equal(b.odom.t, a.odom.t)
        np.testing.assert_array_equal(b.odom.pose, a.odom.pose)
        known = np.isfinite(a.odom.twist)
        np.testing.assert_array_equal(b.odom.twist[known], a.odom.twist[known])
        assert np.all(b.odom.twist[~known] == 0.0)  # CARMEN has no "unknown": 0
        np.testing.assert_array_equal(b.scans.t, a.scans.t)
        for name in ("angle_min", "angle_increment", "range_max"):
            assert getattr(b.scans, name) == getattr(a.scans, name), name
        lost = np.isposinf(a.scans.ranges)
        assert np.all(b.scans.ranges[lost] == np.float32(a.scans.range_max))  # no return: the maximum range
        if ranges_exact:
            np.testing.assert_array_equal(b.scans.ranges, a.scans.ranges)
        else:
            np.testing.assert_allclose(b.scans.ranges[~lost], a.scans.ranges[~lost], rtol=0, atol=RANGE_TOL)


def test_carmen_logs_read_back_to_the_precision_of_the_text(tmp_path):
    ds = canonical(tmp_path)
    paths = write_carmen_logs(tmp_path / "carmen", ds)
    assert [p.name for p in paths] == ["robot1.log", "robot2.log"]
    assert sorted(p.name for p in (tmp_path / "carmen").iterdir()) == ["robot1.log", "robot2.log"]
    back = read_carmen_logs(tmp_path / "carmen")
    assert_carmen_equal(back, ds)
    assert np.isposinf(ds.robots["robot1"].scans.ranges).any() and np.isnan(ds.robots["robot1"].odom.twist).any()


def test_the_lines_are_those_carmen_tools_read(tmp_path):
    ds = canonical(tmp_path)
    write_carmen_logs(tmp_path, ds)
    for r in ds.robot_names():
        rs = ds.robots[r]
        log = read_carmen(tmp_path / f"{r}.log")  # strict: every line parses, times increase
        assert (len(log.odom), len(log.flaser)) == (len(rs.odom), len(rs.scans))
        assert not log.skipped and not len(log.truepos) and not len(log.robotlaser)  # no ground truth
        assert log.params == {
            "robot_front_laser_max": "10.0",
            "laser_front_laser_resolution": "5.0",  # 37 beams over 180 degrees
            "robot_frontlaser_offset": "0.0",
        }
        # FLASER poses: the odometry at the scan (the toy scans at its odometry times)
        np.testing.assert_array_equal(log.flaser.odom_pose, rs.odom.pose)
        np.testing.assert_array_equal(log.flaser.laser_pose, rs.odom.pose)
        text = (tmp_path / f"{r}.log").read_text()
        assert "TRUEPOS" not in text and f"dataset toy realisation 1, {r}" in text


def test_the_repositorys_carmen_conversion_reads_the_export(tmp_path):
    """The conversion of per-robot CARMEN logs (the simulated ap_hill path):
    times from the earliest record, odometry relative to its first pose."""
    ds = canonical(tmp_path)
    paths = write_carmen_logs(tmp_path / "carmen", ds)
    entry = registry.DatasetEntry(
        name="toy", folder=tmp_path, format="carmen", description="", citation="", robots=2, files=()
    )
    robots, meta, _ = formats.find("carmen").read(entry, paths, "strict")
    t0 = min(min(rs.odom.t[0], rs.scans.t[0]) for rs in ds.robots.values())
    for r in ds.robot_names():
        a, b = ds.robots[r], robots[r]
        np.testing.assert_array_equal(b.odom.t, a.odom.t - t0)
        np.testing.assert_array_equal(b.odom.pose, between(a.odom.pose[0], a.odom.pose))
        np.testing.assert_array_equal(b.scans.t, a.scans.t - t0)
        assert (b.scans.angle_min, b.scans.angle_increment) == (a.scans.angle_min, a.scans.angle_increment)
        assert b.scans.range_max == a.scans.range_max
        np.testing.assert_allclose(b.scans.ranges, np.minimum(a.scans.ranges, a.scans.range_max), atol=RANGE_TOL)
    assert meta["laser.range_max"] == "10 m (PARAM robot_front_laser_max)"


def test_a_geometry_flaser_cannot_carry_is_refused_and_nothing_changes(tmp_path):
    ds = canonical(tmp_path)
    write_carmen_logs(tmp_path, ds)
    before = {p.name: p.read_bytes() for p in tmp_path.glob("*.log")}
    sc = ds.robots["robot2"].scans
    ds.robots["robot2"].scans = replace(sc, angle_min=-np.pi / 2 + 0.01)
    with pytest.raises(DataError, match="toy realisation 1 robot2: scans of 37 beams from -89.43 deg over 180 deg"):
        write_carmen_logs(tmp_path, ds)
    assert {p.name: p.read_bytes() for p in tmp_path.glob("*.log")} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot1.log", "robot2.log", "toy.mcap"]


def test_robots_without_scans_get_odometry_only(tmp_path):
    ds = canonical(tmp_path)
    ds.robots["robot2"].scans = None
    write_carmen_logs(tmp_path / "c", ds)
    log = read_carmen(tmp_path / "c" / "robot2.log")
    assert len(log.odom) == len(ds.robots["robot2"].odom) and not len(log.flaser) and log.params == {}


def test_tum_ground_truth_round_trip(tmp_path):
    ds = canonical(tmp_path)
    paths = write_tum_ground_truth(tmp_path / "tum", ds)
    assert [p.name for p in paths] == ["robot1.tum"]  # robot2 has no ground truth
    back = read_tum_ground_truth(tmp_path / "tum")
    gt = ds.robots["robot1"].ground_truth
    # write_tum: t with 9 decimals, x y with 7, the quaternion with 12
    np.testing.assert_allclose(back["robot1"].t, gt.t, rtol=0, atol=6e-10)
    np.testing.assert_allclose(back["robot1"].pose[:, :2], gt.pose[:, :2], rtol=0, atol=5.1e-8)
    np.testing.assert_allclose(wrap(back["robot1"].pose[:, 2] - gt.pose[:, 2]), 0.0, atol=5e-12)
    assert "# mrslam export: ground truth of robot1, dataset toy realisation 1" in paths[0].read_text()


# ---------------------------------------------------------------------------
# real data: a RADISH split's export against its streams and the original log


@pytest.mark.parametrize(
    "name, log_file",
    [
        ("intel", "intel-corrected.log.gz"),
        ("csail", "csail-corrected.log.gz"),
        ("fr079", "freiburg-079-corrected.log.gz"),
    ],
)
def test_a_radish_split_exports_to_carmen_as_it_is(data_root, tmp_path, name, log_file):
    path = mcap_io.write_dataset(tmp_path / f"{name}.mcap", build(registry.load_entry(name), data_root))
    ds = mcap_io.read_dataset(path)
    write_carmen_logs(tmp_path / "carmen", ds)
    # ranges that came from a CARMEN log (3 decimals) come back bit-exact
    assert_carmen_equal(read_carmen_logs(tmp_path / "carmen"), ds, ranges_exact=True)
    # every scan of the original log, each in exactly one robot's export
    original = read_carmen(data_root / "radish" / log_file, time_order="keep").flaser.ranges
    exported = np.concatenate([read_carmen(tmp_path / "carmen" / f"{r}.log").flaser.ranges for r in ds.robot_names()])
    assert sorted(map(bytes, exported)) == sorted(map(bytes, original))
    write_tum_ground_truth(tmp_path / "tum", ds)
    truth = read_tum_ground_truth(tmp_path / "tum")
    assert sorted(truth) == ds.robot_names()
    for r, poses in truth.items():
        np.testing.assert_allclose(poses.pose[:, :2], ds.robots[r].ground_truth.pose[:, :2], atol=5.1e-8)


def test_odometry_interpolation_at_scan_times_between_records(tmp_path):
    """Scans between odometry records get the odometry interpolated, the
    heading across the +-pi seam the short way round."""
    t = np.array([0.0, 1.0, 2.0])
    pose = np.array([[0.0, 0.0, 3.0], [1.0, 2.0, -3.0], [2.0, 2.0, -3.0]])
    sc = Scans(
        t=np.array([0.5, 1.5, 3.0]),
        ranges=np.ones((3, 181), np.float32),
        angle_min=-np.pi / 2,
        angle_increment=np.pi / 180,
        range_min=0.0,
        range_max=8.0,
    )
    rs = replace(toy_dataset().robots["robot1"], odom=Odometry(t=t, pose=pose, twist=np.zeros((3, 2))), scans=sc)
    write_carmen_logs(tmp_path, Dataset(name="seam", robots={"robot1": rs}))
    log = read_carmen(tmp_path / "robot1.log")
    np.testing.assert_allclose(log.flaser.odom_pose[:, :2], [[0.5, 1.0], [1.5, 2.0], [2.0, 2.0]])
    np.testing.assert_allclose(wrap(log.flaser.odom_pose[:, 2] - np.array([np.pi, -3.0, -3.0])), 0.0, atol=1e-12)
