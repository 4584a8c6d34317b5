"""The true start pose every merge error and oracle input is measured from."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.core.streams import Odometry, Poses, RobotStreams
from mrslam.datasets.ground_truth import true_start_pose


def robot(odom_t0: float, gt: Poses | None) -> RobotStreams:
    t = odom_t0 + np.arange(5) * 0.05
    return RobotStreams(
        name="robot2", odom=Odometry(t=t, pose=np.zeros((5, 3)), twist=np.full((5, 2), np.nan)), ground_truth=gt
    )


# motion capture at 100 Hz, the robot driving along x at 1 m/s and turning
# through +-pi (the unwrapped heading must be interpolated, not the wrapped one)
GT = Poses(
    t=np.arange(0.0, 1.0, 0.01),
    pose=np.column_stack(
        [np.arange(0.0, 1.0, 0.01), np.zeros(100), np.angle(np.exp(1j * (np.pi - 0.02 + np.arange(100) * 0.01)))]
    ),
)


def test_interpolates_the_ground_truth_at_the_first_odometry_stamp():
    pose = true_start_pose(robot(0.0253, GT))
    assert pose[0] == pytest.approx(0.0253)
    # between the samples at pi and pi + 0.01 (stored as -pi + 0.01): pi + 0.0053, wrapped
    assert pose[2] == pytest.approx(-np.pi + 0.0053, abs=1e-9)


def test_odometry_before_the_ground_truth_takes_its_first_sample():
    late = Poses(t=GT.t + 0.5, pose=GT.pose)
    np.testing.assert_array_equal(true_start_pose(robot(0.0, late)), GT.pose[0])


def test_a_robot_without_ground_truth_is_an_error_naming_it():
    with pytest.raises(ValueError, match="robot2 has no ground truth"):
        true_start_pose(robot(0.0, None))
