"""From node estimates to what a method returns: full-rate trajectories.

Between two nodes the trajectory is the odometry, corrected by the
correction C = X (+) odom^-1 the graph found at each node, blended
linearly (in x, y and angle) from one node to the next, so the result
meets every node exactly and never jumps.
"""

from __future__ import annotations

import numpy as np

from mrslam.core.se2 import compose, inverse, wrap
from mrslam.core.streams import Odometry, Poses

from .timeline import Track


def trajectory(track: Track, node_poses: np.ndarray, odom: Odometry) -> Poses:
    """The robot's pose at every odometry time from its node estimates."""
    corr = compose(node_poses, inverse(track.odom))
    th = np.unwrap(corr[:, 2])
    t = odom.t
    c = np.column_stack(
        [np.interp(t, track.t, corr[:, 0]), np.interp(t, track.t, corr[:, 1]), wrap(np.interp(t, track.t, th))]
    )
    return Poses(t=t, pose=compose(c, odom.pose))
