"""Scenario files, the simulation run, seeding and the raw exporters on a
tiny scenario."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
import yaml

from mrslam.datasets import formats
from mrslam.datasets.carmen import read_carmen
from mrslam.datasets.mrclam import read_mrclam
from mrslam.datasets.rosbag_vicon import read_rosbag_vicon
from mrslam.datasets.simulator import build_scenario, build_world, generate, simulate
from mrslam.records.errors import ConfigError

from helpers.tiny_scenario import SCENARIO, WORLD

FILES = {
    "rosbag_vicon": ["robot1.bag", "robot2.bag", "vicon.csv"],
    "carmen": ["robot1.log", "robot2.log"],
    "mrclam": ["Barcodes.dat", "Landmark_Groundtruth.dat"]
    + [f"Robot{k}_{kind}.dat" for k in (1, 2) for kind in ("Groundtruth", "Measurement", "Odometry")],
}


def tiny(spec=None):
    return build_scenario(spec or SCENARIO, build_world(WORLD))


def dataset_folder(tmp_path, fmt, scenario=None, seed=3):
    folder = tmp_path / f"tiny_{fmt}"
    folder.mkdir()
    (folder / "world.yaml").write_text(yaml.safe_dump(WORLD))
    (folder / "scenario.yaml").write_text(yaml.safe_dump(scenario or SCENARIO))
    desc = {
        "name": "tiny",
        "format": fmt,
        "description": "tiny",
        "citation": "tiny test scenario",
        "robots": 2,
        "simulate": "scenario.yaml",
        "seed": seed,
        "files": [{"path": p} for p in FILES[fmt]],
    }
    (folder / "dataset.yaml").write_text(yaml.safe_dump(desc))
    return folder


def read_bytes(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


# ---------------------------------------------------------------------------
# scenario files


def test_defaults_merge_under_robot_settings_and_null_removes_a_sensor():
    spec = copy.deepcopy(SCENARIO)
    spec["robots"]["robot2"]["sensors"] = {"laser": None, "odometry": {"a1": 0.2}}
    sc = tiny(spec)
    r1, r2 = sc.robots
    assert r1.laser is not None and r2.laser is None
    assert r2.odometry.a1 == 0.2 and r2.odometry.rate == 20
    assert r1.laser.fov == pytest.approx(math.pi)
    assert r1.limits.w_max == pytest.approx(math.pi / 2)
    assert r1.route.start[2] == 0.0 and r2.route.start[2] == pytest.approx(math.pi)
    assert r1.route.waypoints[1].wait == 1.0


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda s: s["defaults"]["sensors"]["laser"].update(fov_dg=10), "sensors.laser.fov_dg"),
        (lambda s: s["defaults"]["sensors"].update(sonar={}), "sensors.sonar"),
        (lambda s: s["defaults"]["sensors"]["laser"].update(beams=1.5), "sensors.laser.beams"),
        (lambda s: s["defaults"]["sensors"]["landmarks"].update(p_miss=1.5), "p_miss"),
        (lambda s: s["robots"]["robot1"].pop("start"), "robots.robot1.start"),
        (lambda s: s["robots"]["robot1"].update(route=[[1, 2, 3]]), r"robots.robot1.route\[0\]"),
        (lambda s: s["robots"].update(robot4=s["robots"]["robot1"]), "robots"),
        (lambda s: s.update(duration=-1), "duration"),
        (lambda s: s.update(speed=2), "speed"),
    ],
)
def test_bad_scenario_settings_raise_config_errors_naming_the_key(edit, key):
    spec = copy.deepcopy(SCENARIO)
    edit(spec)
    with pytest.raises(ConfigError, match=key):
        build_scenario(spec, build_world(WORLD), source="scenario.yaml")


# ---------------------------------------------------------------------------
# the run


def streams_of(result):
    out = {}
    for r, run in result.robots.items():
        out[f"{r}.odom"] = run.odom.pose
        out[f"{r}.scans"] = run.scans.ranges
        out[f"{r}.landmarks"] = np.column_stack([run.landmarks.range, run.landmarks.bearing])
        out[f"{r}.detections"] = np.column_stack([run.detections.range, run.detections.bearing])
        out[f"{r}.gt"] = run.ground_truth.pose
    return out


def test_same_seed_gives_identical_streams_and_another_seed_different_noise():
    a, b, c = (streams_of(simulate(tiny(), s)) for s in (5, 5, 6))
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    differ = [k for k in a if a[k].shape != c[k].shape or not np.array_equal(a[k], c[k])]
    assert set(differ) == set(a)


def test_true_motion_does_not_depend_on_the_seed():
    a, b = simulate(tiny(), 1), simulate(tiny(), 2)
    np.testing.assert_array_equal(a.robots["robot1"].trajectory.pose, b.robots["robot1"].trajectory.pose)


def test_removing_a_sensor_leaves_the_other_streams_noise_unchanged():
    spec = copy.deepcopy(SCENARIO)
    del spec["defaults"]["sensors"]["landmarks"]
    spec["defaults"]["sensors"]["detector"]["range_sd"] = 0.2
    full, fewer = streams_of(simulate(tiny(), 4)), simulate(tiny(spec), 4)
    for r, run in fewer.robots.items():
        assert run.landmarks is None
        np.testing.assert_array_equal(run.odom.pose, full[f"{r}.odom"])
        np.testing.assert_array_equal(run.scans.ranges, full[f"{r}.scans"])
        np.testing.assert_array_equal(run.ground_truth.pose, full[f"{r}.gt"])


def test_adding_a_robot_leaves_the_first_robots_odometry_noise_unchanged():
    spec = copy.deepcopy(SCENARIO)
    spec["robots"]["robot3"] = {"start": [1.0, 2.0, 90], "route": [[1.0, 2.5]]}
    two, three = simulate(tiny(), 4), simulate(tiny(spec), 4)
    np.testing.assert_array_equal(two.robots["robot1"].odom.pose, three.robots["robot1"].odom.pose)


def test_result_holds_exact_truth_world_grid_and_landmarks():
    res = simulate(tiny(), 1)
    assert res.landmark_map.landmark_id.tolist() == [7, 8]
    assert res.grid.occupancy.shape == (100, 140) and res.grid.resolution == 0.05
    run = res.robots["robot1"]
    assert len(run.trajectory.t) == 1201 and run.true_poses().pose.shape == (1201, 3)
    ds = res.to_dataset()
    assert ds.robot_names() == ["robot1", "robot2"] and ds.grid_map is res.grid
    assert res.encounters() == sorted(res.encounters())


# ---------------------------------------------------------------------------
# raw output


@pytest.mark.parametrize("fmt", sorted(FILES))
def test_generate_writes_identical_bytes_for_the_same_seed(tmp_path, fmt):
    folder = dataset_folder(tmp_path, fmt)
    first = generate(folder, tmp_path / "a")
    generate(folder, tmp_path / "b")
    assert sorted(p.name for p in first) == sorted(FILES[fmt])
    assert read_bytes(tmp_path / "a") == read_bytes(tmp_path / "b")
    generate(folder, tmp_path / "c", seed=4)
    a, c = read_bytes(tmp_path / "a"), read_bytes(tmp_path / "c")
    assert any(a[n] != c[n] for n in a)


def test_tiny_raw_files_read_back_with_the_simulated_counts(tmp_path):
    res = simulate(tiny(), 3)
    out = {fmt: tmp_path / fmt for fmt in FILES}
    for fmt, folder in out.items():
        generate(dataset_folder(tmp_path, fmt), folder)
    bag = read_rosbag_vicon(
        {r: out["rosbag_vicon"] / f"{r}.bag" for r in ("robot1", "robot2")},
        out["rosbag_vicon"] / "vicon.csv",
        name="tiny",
    )
    mr = read_mrclam(out["mrclam"])
    for r, run in res.robots.items():
        log = read_carmen(out["carmen"] / f"{r}.log")
        assert len(log.odom) == len(bag.robots[r].odom) == len(mr.robots[r].odom) == len(run.odom)
        assert len(log.flaser) == len(bag.robots[r].scans) == len(run.scans)
        assert (
            len(log.truepos)
            == len(bag.robots[r].ground_truth)
            == len(mr.robots[r].ground_truth)
            == len(run.ground_truth)
        )
        assert len(bag.robots[r].landmarks) == len(mr.robots[r].landmarks) == len(run.landmarks)
        assert len(bag.robots[r].detections) == len(mr.robots[r].detections) == len(run.detections)


def test_failed_generation_leaves_no_partial_output(tmp_path, monkeypatch):
    folder = dataset_folder(tmp_path, "carmen")
    out = tmp_path / "raw"
    generate(folder, out)
    before = read_bytes(out)

    def half_then_fail(result, dest):
        (dest / "robot1.log").write_text("partial")
        raise RuntimeError("disk full")

    carmen = dataclasses.replace(formats.find("carmen"), write_simulation=half_then_fail)
    monkeypatch.setattr(formats, "FORMATS", tuple(carmen if f.name == "carmen" else f for f in formats.FORMATS))
    with pytest.raises(RuntimeError, match="disk full"):
        generate(folder, out, seed=9)
    assert read_bytes(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["raw", "tiny_carmen"]
    with pytest.raises(RuntimeError):
        generate(folder, tmp_path / "fresh")
    assert not (tmp_path / "fresh").exists()


def test_generate_refuses_a_dataset_yaml_whose_file_list_is_out_of_date(tmp_path):
    folder = dataset_folder(tmp_path, "carmen")
    desc = yaml.safe_load((folder / "dataset.yaml").read_text())
    desc["files"] = [{"path": "robot1.log"}]
    (folder / "dataset.yaml").write_text(yaml.safe_dump(desc))
    with pytest.raises(ConfigError, match="files"):
        generate(folder, tmp_path / "raw")
    assert not (tmp_path / "raw").exists()
