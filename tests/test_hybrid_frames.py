"""How the hybrid method reports frames and merges when the joint filter
did not start with robot1: the result is re-expressed in robot1's start
frame (`frame_origin`), which the evaluator measures merges against."""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.hybrid import HybridParams, HybridSLAM
from mrslam.algorithms.hybrid import method as hybrid_method
from mrslam.algorithms.interface import PhaseTimer
from mrslam.algorithms.rbpf import RBPFParams
from mrslam.core.se2 import compose, inverse

from helpers.rbpf_world import room_run

COV = np.diag([1e-6, 1e-6, 1e-8])


def _team(n_robots: int = 3):
    runs = [room_run(step=0.3, seed=k) for k in range(n_robots)]
    params = HybridParams(rbpf=RBPFParams(particles=4))
    slam = HybridSLAM({f"robot{k + 1}": r.laser for k, r in enumerate(runs)}, params, seed=0, timer=PhaseTimer())
    for k in range(12):
        for j, r in enumerate(runs):
            slam.step(f"robot{j + 1}", 0.1 * k, r.odom[k], r.ranges[k])
    return slam, runs


def test_a_joint_filter_started_by_robot2_is_reported_in_robot1s_frame():
    slam, _ = _team()
    t23 = np.array([1.0, 2.0, 0.5])  # robot3's start in robot2's frame
    t21 = np.array([-3.0, 0.5, -1.0])  # robot1's start in robot2's frame
    slam.merge("robot3", t23, COV, 5.0, into="robot2")
    slam.merge("robot1", t21, COV, 9.0)
    res = hybrid_method._result(slam, PhaseTimer(), slam.params)
    assert res.frame == "common" and set(res.trajectories) == {"robot1", "robot2", "robot3"}
    assert res.frame_origin == "robot1"
    by = {m.robot: m for m in res.merges}
    assert set(by) == {"robot2", "robot3"}
    assert np.allclose(by["robot2"].start_in_common, inverse(t21)) and by["robot2"].t == 9.0
    assert np.allclose(by["robot3"].start_in_common, compose(inverse(t21), t23)) and by["robot3"].t == 9.0
    assert np.allclose(res.trajectories["robot1"].pose[0], 0.0, atol=1e-2)


def test_without_robot1_the_common_frame_is_the_anchors_and_the_result_says_so():
    slam, _ = _team()
    t23 = np.array([1.0, 2.0, 0.5])
    slam.merge("robot3", t23, COV, 5.0, into="robot2")
    res = hybrid_method._result(slam, PhaseTimer(), slam.params)
    assert res.frame_origin == "robot2" and set(res.trajectories) == {"robot2", "robot3"}
    assert [m.robot for m in res.merges] == ["robot3"] and np.allclose(res.merges[0].start_in_common, t23)
    assert any("robot1 never merged" in n for n in res.notes)


def test_robots_that_never_merged_are_left_out_and_named():
    slam, _ = _team()
    slam.merge("robot2", np.array([0.5, 0.0, 0.1]), COV, 5.0, into="robot1")
    res = hybrid_method._result(slam, PhaseTimer(), slam.params)
    assert set(res.trajectories) == {"robot1", "robot2"}
    assert any("robot3" in n and "never merged" in n for n in res.notes)
    assert [m.robot for m in res.merges] == ["robot2"]


def test_the_pre_merge_path_is_carried_by_the_regeneration_transform():
    slam, _ = _team(2)
    t_pre, own = slam.robots["robot2"].filter.trajectory(0)
    mu = np.array([2.0, -1.0, 0.7])
    slam.merge("robot2", mu, COV, 1.2, into="robot1")
    t, pose = slam.trajectory("robot2")
    assert np.array_equal(t[: len(t_pre)], t_pre)
    # With a tight covariance each joint particle's path is its parent's, moved by mu.
    best_parent = int(slam.joint.carried["robot2.parent"][slam.best()])
    parent_path = slam.robots["robot2"].lineage.path(best_parent, 0)[1]
    assert np.allclose(pose[: len(t_pre)], compose(mu, parent_path))
