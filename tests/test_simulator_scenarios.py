"""The shipped scenarios: they generate, their raw files read back, and
they have the properties the paper comparisons need."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from mrslam.datasets.carmen import read_carmen
from mrslam.datasets.mrclam import read_mrclam
from mrslam.datasets.rosbag_vicon import read_rosbag_vicon
from mrslam.datasets.simulator import dataset_scenario, generate, scenario_grid, simulate, write_raw
from mrslam.datasets.simulator.world import occupied

DATASETS = Path(__file__).resolve().parents[1] / "datasets" / "entries"
SCENARIOS = ["vicon_lab", "ap_hill", "landmark_field"]


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """name -> (name, dataset.yaml, result, raw folder), each simulated once."""
    cache = {}

    def get(name):
        if name not in cache:
            desc, scenario = dataset_scenario(DATASETS / name)
            result = simulate(scenario, desc["seed"])
            raw = tmp_path_factory.mktemp(name) / "raw"
            write_raw(result, desc["format"], raw)
            cache[name] = name, desc, result, raw
        return cache[name]

    return get


@pytest.fixture(params=SCENARIOS)
def sim(request, simulated):
    return simulated(request.param)


def test_dataset_yaml_lists_exactly_the_generated_files(sim):
    _, desc, _, raw = sim
    assert sorted(p.name for p in raw.iterdir()) == sorted(f["path"] for f in desc["files"])
    assert desc["robots"] == len(sim[2].robots) and desc["simulate"] == "scenario.yaml"


def test_generate_reproduces_the_same_bytes_from_the_dataset_seed(sim, tmp_path):
    name, _, _, raw = sim
    paths = generate(DATASETS / name, tmp_path / "again")
    for p in paths:
        assert p.read_bytes() == (raw / p.name).read_bytes(), p.name


def test_raw_files_read_back_with_the_simulated_counts(sim):
    name, desc, result, raw = sim
    robots = result.robot_names()
    if desc["format"] == "rosbag_vicon":
        ds = read_rosbag_vicon({r: raw / f"{r}.bag" for r in robots}, raw / "vicon.csv", name=name)
        got = {r: ds.robots[r] for r in robots}
        assert ds.landmark_map.landmark_id.tolist() == result.landmark_map.landmark_id.tolist()
        np.testing.assert_array_equal(ds.grid_map.occupancy, result.grid.occupancy)
    elif desc["format"] == "mrclam":
        ds = read_mrclam(raw)
        got = {r: ds.robots[r] for r in robots}
        np.testing.assert_allclose(ds.landmark_map.xy, result.landmark_map.xy, atol=1e-8)
    else:
        logs = {r: read_carmen(raw / f"{r}.log") for r in robots}
        for r in robots:
            run, log = result.robots[r], logs[r]
            assert len(log.odom) == len(run.odom) and len(log.truepos) == len(run.ground_truth)
            assert len(log.flaser) == len(run.scans) and log.flaser.n_beams == run.scans.n_beams
            np.testing.assert_allclose(log.odom.pose, run.odom.pose, atol=1e-12)
            np.testing.assert_allclose(log.truepos.true_pose, run.ground_truth.pose, atol=1e-12)
            finite = np.isfinite(run.scans.ranges)
            np.testing.assert_allclose(log.flaser.ranges[finite], run.scans.ranges[finite], atol=6e-5)
            assert (log.flaser.ranges[~finite] >= run.scans.range_max).all()
        return
    for r in robots:
        run, rs = result.robots[r], got[r]
        assert len(rs.odom) == len(run.odom)
        assert len(rs.ground_truth) == len(run.ground_truth)
        np.testing.assert_allclose(rs.ground_truth.t, run.ground_truth.t, atol=1e-6)
        np.testing.assert_allclose(rs.ground_truth.pose, run.ground_truth.pose, atol=1e-6)
        assert len(rs.landmarks) == len(run.landmarks)
        assert len(rs.detections) == len(run.detections)
        if run.scans is not None:
            np.testing.assert_array_equal(rs.scans.ranges, run.scans.ranges)


def test_no_robot_drives_into_an_obstacle_or_another_robot(sim):
    _, _, result, _ = sim
    sc = result.scenario
    for spec in sc.robots:
        pose = result.robots[spec.name].trajectory.pose
        assert not occupied(sc.world, pose[:, :2], inflate=spec.radius).any(), spec.name
    for a, b in itertools.combinations(sc.robots, 2):
        pa, pb = (result.robots[s.name].trajectory.pose for s in (a, b))
        assert np.hypot(*(pa[:, :2] - pb[:, :2]).T).min() > a.radius + b.radius


def test_ground_truth_grid_of_a_dataset_folder_matches_the_simulation(sim):
    name, _, result, _ = sim
    g = scenario_grid(DATASETS / name)
    np.testing.assert_array_equal(g.occupancy, result.grid.occupancy)
    assert g.origin == result.grid.origin and g.resolution == result.grid.resolution


# ---------------------------------------------------------------------------
# what each scenario is for


def observed_cells(run, grid, cell=0.1) -> set:
    """Cells (at `cell` metres) in which the robot's laser had returns."""
    sc = run.scans
    pose = run.trajectory.at(sc.t)
    a = pose[:, 2:3] + sc.angles[None, :]
    ok = np.isfinite(sc.ranges)
    x = (pose[:, 0:1] + sc.ranges * np.cos(a))[ok]
    y = (pose[:, 1:2] + sc.ranges * np.sin(a))[ok]
    return set(
        zip(
            ((y - grid.origin[1]) // cell).astype(int).tolist(),
            ((x - grid.origin[0]) // cell).astype(int).tolist(),
            strict=True,
        )
    )


def first_encounters(result) -> dict[tuple[str, str], float]:
    first = {}
    for t, a, b in result.encounters():
        first.setdefault(tuple(sorted((a, b))), t)
    return first


def test_vicon_lab_is_a_two_robot_lab_run_with_a_hokuyo_like_laser(simulated):
    _, _, result, _ = simulated("vicon_lab")
    sc = result.scenario
    x0, y0, x1, y1 = sc.world.bounds
    assert len(sc.robots) == 2 and 7 <= x1 - x0 <= 10 and 5 <= y1 - y0 <= 8
    assert 120 <= sc.duration <= 180
    for spec in sc.robots:
        assert spec.laser.fov == pytest.approx(math.pi) and spec.laser.range_max == pytest.approx(5.6)
        assert spec.ground_truth.rate == 100 and spec.ground_truth.xy_sd <= 0.002
    assert len(result.landmark_map) == 6
    a, b = (spec.route.start for spec in sc.robots)
    assert math.dist(a[:2], b[:2]) > 4.0


def test_vicon_lab_robots_meet_and_see_each_other(simulated):
    _, _, result, _ = simulated("vicon_lab")
    seen = {(a, b) for _, a, b in result.encounters()}
    assert {("robot1", "robot2"), ("robot2", "robot1")} <= seen


def test_vicon_lab_robots_explore_overlapping_good_parts_of_the_lab(simulated):
    _, _, result, _ = simulated("vicon_lab")
    a, b = (observed_cells(result.robots[r], result.grid) for r in ("robot1", "robot2"))
    both = a | b
    assert len(a & b) / min(len(a), len(b)) > 0.5
    assert len(a) / len(both) > 0.5 and len(b) / len(both) > 0.5


def test_ap_hill_has_three_robots_on_a_large_site_meeting_late_or_never(simulated):
    _, _, result, _ = simulated("ap_hill")
    sc = result.scenario
    x0, y0, x1, y1 = sc.world.bounds
    assert len(sc.robots) >= 3 and x1 - x0 >= 50 and y1 - y0 >= 35
    assert all(spec.laser.rate <= 5 for spec in sc.robots)
    first = first_encounters(result)
    for pair in itertools.combinations(result.robot_names(), 2):
        assert first.get(pair, math.inf) > 0.75 * sc.duration, pair
    assert len(first) < 3  # some pair never meets


def test_landmark_field_has_no_laser_and_a_short_mutual_encounter_part_way(simulated):
    _, _, result, _ = simulated("landmark_field")
    sc = result.scenario
    assert all(spec.laser is None for spec in sc.robots) and len(sc.robots) == 2
    assert 20 <= len(result.landmark_map) <= 30
    times = {(a, b): [] for a in ("robot1", "robot2") for b in ("robot1", "robot2") if a != b}
    for t, a, b in result.encounters():
        times[a, b].append(t)
    assert all(times.values()), "both robots see each other"
    every = np.concatenate(list(times.values()))
    assert every.max() - every.min() < 15.0
    assert 0.25 * sc.duration < every.min() and every.max() < 0.75 * sc.duration


def test_landmark_field_robots_share_some_landmarks(simulated):
    _, _, result, _ = simulated("landmark_field")
    a, b = (set(result.robots[r].landmarks.landmark_id.tolist()) for r in ("robot1", "robot2"))
    assert 2 <= len(a & b) < min(len(a), len(b))


def test_scenario_files_are_plain_yaml_with_the_documented_keys():
    for name in SCENARIOS:
        spec = yaml.safe_load((DATASETS / name / "scenario.yaml").read_text())
        assert spec["name"] == name and (DATASETS / name / spec["world"]).is_file()
