"""Pieces of the graph builders: node timelines, the odometry covariance,
detection factors and the relative pose of two clusters."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from mrslam.algorithms.posegraph.backend import pose2
from mrslam.algorithms.posegraph.encounters import EncounterNoise, MergeRule, encounter, relative_pose
from mrslam.algorithms.posegraph.keys import pose_key
from mrslam.algorithms.posegraph.timeline import node_times, odometry_covariance
from mrslam.core.motion_model import OdometryNoise, corrupt_steps, decompose, recompose
from mrslam.core.se2 import between, compose, inverse, wrap


def test_events_become_nodes_unless_a_node_is_near():
    t, is_key = node_times(np.array([0.0, 1.0, 2.0]), np.array([0.05, 0.5, 0.55, 1.95, 3.0]), merge_dt=0.1)
    np.testing.assert_allclose(t, [0.0, 0.5, 1.0, 2.0, 3.0])
    np.testing.assert_array_equal(is_key, [True, False, True, True, False])


@pytest.mark.parametrize("delta", [[0.5, 0.05, 0.3], [0.2, -0.1, -1.0], [-0.3, 0.02, 0.1]])
def test_odometry_covariance_matches_the_motion_model_in_gtsam_tangent_space(delta):
    noise = OdometryNoise(0.1, 0.05, 0.08, 0.05)
    delta = np.array(delta)
    rot1, trans, rot2 = decompose(np.zeros((1, 3)), delta[None], noise.min_trans)
    n = 20000
    rng = np.random.default_rng(0)
    noisy = recompose(*corrupt_steps(np.repeat(rot1, n), np.repeat(trans, n), np.repeat(rot2, n), noise, rng))
    # BetweenFactorPose2's error: Logmap(measured^-1 (+) actual)
    d = pose2(delta).inverse()
    xi = np.array([gtsam.Pose2.Logmap(d.compose(pose2(p))) for p in noisy])
    cov = odometry_covariance(delta, noise, floor=(0.0, 0.0, 0.0))
    np.testing.assert_allclose(np.cov(xi.T), cov, atol=0.05 * np.abs(cov).max())


def _pose_values(poses: dict) -> gtsam.Values:
    v = gtsam.Values()
    for (r, i), p in poses.items():
        v.insert(pose_key(r, i), pose2(p))
    return v


def test_detection_factors_vanish_at_the_true_poses():
    xi, xj = np.array([1.0, 2.0, 0.3]), np.array([3.0, 1.0, -2.0])
    # the detection happened a little after both nodes
    di, dj = np.array([0.05, 0.01, 0.02]), np.array([0.04, -0.01, -0.03])
    ti, tj = compose(xi, di), compose(xj, dj)
    rel = between(ti, tj)
    r, b, h = np.hypot(rel[0], rel[1]), np.arctan2(rel[1], rel[0]), rel[2]
    values = _pose_values({(1, 4): xi, (2, 7): xj})
    full = encounter(10.0, 1, 4, 2, 7, di, dj, r, b, h, EncounterNoise())
    assert full.factor.error(values) < 1e-12
    # without heading, the target's own offset (4 cm) is left in the
    # measurement, well inside the range noise
    partial = encounter(10.0, 1, 4, 2, 7, di, dj, r, b, np.nan, EncounterNoise(range=0.05))
    assert isinstance(partial.factor, gtsam.BearingRangeFactorPose2)
    assert partial.factor.error(values) < 1.0


def test_relative_pose_of_two_frames_from_range_bearing_detections():
    rng = np.random.default_rng(3)
    b_in_a = np.array([4.0, -2.0, 1.2])
    # robot 1 (frame A) and robot 2 (frame B) drive; each pose in its own frame
    path1 = np.array([[0.2 * k, 0.1 * k, 0.05 * k] for k in range(30)])
    path2 = np.array([[1.0 - 0.15 * k, 0.5, np.pi / 2] for k in range(30)])
    world2 = compose(np.broadcast_to(b_in_a, path2.shape), path2)
    pending = []
    for k in range(0, 30, 3):
        for obs, tgt, po, pt in ((1, 2, path1[k], world2[k]), (2, 1, world2[k], path1[k])):
            rel = between(po, pt)
            r = np.hypot(rel[0], rel[1]) + rng.normal(scale=0.02)
            b = np.arctan2(rel[1], rel[0]) + rng.normal(scale=0.01)
            pending.append(
                encounter(float(k), obs, k, tgt, k, np.zeros(3), np.zeros(3), r, b, np.nan, EncounterNoise())
            )
    pending.append(encounter(29.0, 1, 29, 2, 29, np.zeros(3), np.zeros(3), 1.0, 0.0, np.nan, EncounterNoise()))
    own = {1: path1, 2: path2}
    T = relative_pose(pending, {1}, lambda r, i: own[r][i], MergeRule(), np.random.default_rng(0))
    assert np.hypot(*(T[:2] - b_in_a[:2])) < 0.05 and abs(wrap(T[2] - b_in_a[2])) < 0.02
    # two detections from one spot do not fix the rotation
    assert relative_pose(pending[:2], {1}, lambda r, i: own[r][i], MergeRule(), np.random.default_rng(0)) is None


def test_one_detection_with_heading_fixes_the_relative_pose():
    b_in_a = np.array([-1.0, 3.0, 2.0])
    po, pt_b = np.array([0.5, 0.5, 0.4]), np.array([2.0, -1.0, -0.3])
    rel = between(po, compose(b_in_a, pt_b))
    e = encounter(
        5.0,
        1,
        0,
        2,
        0,
        np.zeros(3),
        np.zeros(3),
        np.hypot(rel[0], rel[1]),
        np.arctan2(rel[1], rel[0]),
        rel[2],
        EncounterNoise(),
    )
    own = {1: po, 2: pt_b}
    T = relative_pose([e], {1}, lambda r, i: own[r], MergeRule(), np.random.default_rng(0))
    np.testing.assert_allclose(T, b_in_a, atol=1e-9)
    T = relative_pose([e], {2}, lambda r, i: own[r], MergeRule(), np.random.default_rng(0))
    np.testing.assert_allclose(T, inverse(b_in_a), atol=1e-9)
