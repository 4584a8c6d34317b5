"""The `rbpf` method: each robot alone, in its own frame."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.interface import MethodResult, without_ground_truth
from mrslam.algorithms.rbpf import RBPFParams, odometry_at
from mrslam.algorithms.rbpf import method as rbpf_method
from mrslam.core.streams import Odometry

from helpers.rbpf_world import aligned_ate, room_dataset

PARAMS = {"particles": 6, "linear_update": 0.3, "angular_update": 0.3}


@pytest.fixture(scope="module")
def dataset():
    return room_dataset(robots=2, step=0.15)


@pytest.fixture(scope="module")
def result(dataset):
    return rbpf_method.run(without_ground_truth(dataset), PARAMS, seed=3)


def test_result_has_a_trajectory_and_a_map_per_robot_in_its_own_frame(dataset, result):
    assert isinstance(result, MethodResult)
    assert result.frame == "per_robot" and result.merges == []
    assert set(result.trajectories) == set(result.robot_maps) == {"robot1", "robot2"}
    for name, traj in result.trajectories.items():
        gt = dataset.robots[name].ground_truth
        assert np.all(np.diff(traj.t) > 0) and set(traj.t) <= set(gt.t)
        truth = gt.pose[np.searchsorted(gt.t, traj.t)]
        assert aligned_ate(traj.pose, truth) < 0.1
        assert np.allclose(traj.pose[0], 0.0)  # starts in its own odom frame
        assert set(np.unique(result.robot_maps[name].occupancy)) == {-1, 0, 1}
    assert result.grid_map is None  # one slot, two robots: see robot_maps


def test_phases_are_timed(result):
    assert {"motion", "scan_matching", "resampling", "map_update", "map_export"} <= set(result.phases)
    assert all(v >= 0 for v in result.phases.values())


def test_same_seed_same_result(dataset, result):
    again = rbpf_method.run(without_ground_truth(dataset), PARAMS, seed=3)
    for name in result.trajectories:
        assert np.array_equal(again.trajectories[name].pose, result.trajectories[name].pose)


def test_a_single_robot_also_fills_grid_map():
    one = room_dataset(robots=1, step=0.3)
    res = rbpf_method.run(without_ground_truth(one), {"particles": 3}, seed=0)
    assert res.grid_map is not None and res.grid_map is res.robot_maps["robot1"]


def test_unknown_parameters_are_rejected(dataset):
    with pytest.raises(ValueError, match="particels"):
        rbpf_method.run(dataset, {"particels": 3}, seed=0)
    with pytest.raises(ValueError, match="tile_size"):
        RBPFParams(tile_size=48)


def test_odometry_is_interpolated_at_scan_times():
    odom = Odometry(
        t=np.array([0.0, 1.0, 2.0]), pose=np.array([[0, 0, 3.0], [1, 0, -3.0], [2, 2, -3.0]]), twist=np.zeros((3, 2))
    )
    at = odometry_at(odom, np.array([0.5, 1.5, 5.0]))
    assert np.allclose(at[0, :2], [0.5, 0.0])
    assert abs(abs(at[0, 2]) - np.pi) < 0.15  # through +-pi, not through 0
    assert np.allclose(at[1, :2], [1.5, 1.0])
    assert np.allclose(at[2], [2, 2, -3.0])  # held after the end
