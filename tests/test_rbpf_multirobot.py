"""Several robots in one filter (Howard's joint filter): each particle holds
one pose per robot and one map that all of them update."""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.rbpf import ParticleFilter, RBPFParams
from mrslam.core.motion_model import OdometryNoise, simulate_odometry

from helpers.rbpf_world import aligned_ate, cast, loop_path, room_run


def test_a_robot_added_at_a_known_pose_maps_into_the_same_particles():
    first = room_run(seed=1, noise=0.02)
    path = loop_path(0.1)
    half = len(path) // 2
    truth2 = path[half:]  # starts half-way round the loop
    rng = np.random.default_rng(9)
    odom2 = simulate_odometry(truth2, OdometryNoise(0.02, 0.02, 0.02, 0.02), rng)
    ranges2 = cast(truth2).astype(np.float32)
    pf = ParticleFilter(RBPFParams(particles=8, linear_update=0.3, angular_update=0.3), first.laser, seed=2)
    for k in range(half):
        pf.step(first.odom[k], first.ranges[k], t=float(k))
    robot2 = pf.add_robot(first.laser, poses=truth2[0])  # e.g. from a robot detection
    assert robot2 == 1 and pf.poses(1).shape == (8, 3)
    for k in range(len(truth2)):
        pf.step(odom2[k], ranges2[k], t=float(half + k), robot=robot2)
        if half + k < len(first.truth):
            pf.step(first.odom[half + k], first.ranges[half + k], t=float(half + k))
    t1, p1 = pf.trajectory(robot=0)
    t2, p2 = pf.trajectory(robot=1)
    assert aligned_ate(p1, first.truth[t1.astype(int)]) < 0.05
    # robot 2 is in the filter's frame from its first pose on: compare unaligned
    err2 = np.hypot(*(p2[:, :2] - truth2[(t2 - half).astype(int), :2]).T)
    assert np.max(err2) < 0.1
    assert pf.robots[1].processed == len(t2) > 20
