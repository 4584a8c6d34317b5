"""Where a robot truly was when its run began.

A robot's start frame is its pose at its first odometry stamp, the moment
its filter starts. Merge errors, oracle initial poses and the benchmarks all
compare against that pose, so they take it from here: ground truth
interpolated at that stamp (motion capture and simulators sample faster than
odometry, and seldom at the same instants), or the first ground-truth
sample when the odometry begins before the ground truth does."""

from __future__ import annotations

import numpy as np

from mrslam.core.streams import RobotStreams

from .detections import interpolate_poses


def true_start_pose(rs: RobotStreams) -> np.ndarray:
    """(x, y, theta) of `rs` at its first odometry stamp; `rs` must have
    ground truth."""
    if rs.ground_truth is None:
        raise ValueError(f"{rs.name} has no ground truth")
    pose, inside = interpolate_poses(rs.ground_truth, rs.odom.t[:1])
    return pose[0] if inside[0] else rs.ground_truth.pose[0].copy()
