"""The pose-graph back end against known answers: Olson's Manhattan world
(M3500) with its true node poses, and the Intel pose graph's error drop;
iSAM2 replaying a graph incrementally lands where batch LM does; a false
loop closure under a robust kernel leaves the solution intact."""

from __future__ import annotations

import dataclasses

import gtsam
import numpy as np
import pytest

from mrslam.algorithms.posegraph.backend import (
    Smoother,
    chi2,
    diagonal,
    gaussian,
    graph_from_g2o,
    optimize_batch,
    pose2,
    poses_of,
    replay_incrementally,
    robust,
)
from mrslam.algorithms.posegraph.keys import decode, landmark_key, pose_key
from mrslam.algorithms.posegraph.registration import ate_rmse, fit_se2
from mrslam.core.se2 import compose
from mrslam.datasets.g2o import read_g2o, read_node_poses

# Measured with gtsam 4.3 LM (defaults of SolverParams). M3500's optimum
# is chi2 146.08 (the figure g2o reports for this file); it is 0.794 m RMS
# from the true poses after SE(2) alignment (initial guess: 4.09 m). The
# true poses themselves score chi2 386: the optimum fits the noise.
M3500_CHI2 = 146.08
M3500_ATE = 0.80
# intel.g2o: chi2 1331.5 at the file's vertices, 546.46 at the optimum.
INTEL_CHI2 = (1331.5, 546.46)


@pytest.fixture(scope="module")
def m3500(data_root):
    pg = read_g2o(data_root / "posegraph" / "manhattanOlson3500.g2o")
    truth = read_node_poses(data_root / "posegraph" / "manhattanOlson3500_nodes_groundTruth.dat")
    return pg, truth


@pytest.fixture(scope="module")
def intel(data_root):
    return read_g2o(data_root / "posegraph" / "intel.g2o")


def test_keys_say_whose_variable_they_are():
    assert decode(pose_key(3, 12)) == ("pose", 3, 12)
    assert decode(landmark_key(7)) == ("landmark", 0, 7)
    assert gtsam.DefaultKeyFormatter(pose_key(1, 5)) == "a5"
    # 'l' is the landmarks' letter, so robot 12 is 'm'
    assert gtsam.DefaultKeyFormatter(pose_key(12, 0)) == "m0"
    assert len({pose_key(r, 0) for r in range(1, 26)} | {landmark_key(0)}) == 26
    with pytest.raises(ValueError):
        pose_key(26, 0)


def test_fit_se2_recovers_a_rigid_motion():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(20, 2)) * 5
    T = np.array([1.5, -2.0, 2.5])
    dst = compose(np.broadcast_to(T, (20, 3)), np.column_stack([src, np.zeros(20)]))[:, :2]
    np.testing.assert_allclose(fit_se2(src, dst), T, atol=1e-12)
    assert ate_rmse(src, dst) < 1e-12


def test_m3500_batch_reaches_the_known_optimum_and_truth(m3500):
    pg, truth = m3500
    graph, initial, keys = graph_from_g2o(pg)
    assert ate_rmse(poses_of(initial, keys), truth) > 4.0
    result, report = optimize_batch(graph, initial)
    assert chi2(graph, result) == pytest.approx(M3500_CHI2, abs=0.05)
    assert report.iterations < 20
    assert ate_rmse(poses_of(result, keys), truth) < M3500_ATE


def test_intel_error_falls_by_the_expected_amount_in_batch_and_isam2(intel):
    graph, initial, keys = graph_from_g2o(intel)
    assert chi2(graph, initial) == pytest.approx(INTEL_CHI2[0], abs=0.1)
    batch, _ = optimize_batch(graph, initial)
    assert chi2(graph, batch) == pytest.approx(INTEL_CHI2[1], abs=0.05)

    # iSAM2, a vertex at a time, lands on the same optimum
    sm = replay_incrementally(graph, initial, keys)
    assert chi2(graph, sm.estimate()) == pytest.approx(INTEL_CHI2[1], rel=1e-3)
    assert np.abs(poses_of(sm.estimate(), keys) - poses_of(batch, keys)).max() < 0.01


def _with_false_loops(pg, kernel, n):
    """M3500 with its information set to the noise actually in it, plus n
    false loop closures: pairs of vertices far apart "seen" 1 m apart."""
    # the file says sigma 0.15 (information 44.7), but the edges deviate
    # from the true poses by 0.0224 RMS per component, i.e. information
    # 2000 = 44.7^2; at the file's weak weights one false edge among 5598
    # costs little whatever the kernel
    pg = dataclasses.replace(pg, edge_information=pg.edge_information * np.sqrt(2000.0))
    graph, initial, keys = graph_from_g2o(pg)
    rng = np.random.default_rng(0)
    for a, b in [(100, 3000)] + [tuple(rng.choice(3500, 2, replace=False)) for _ in range(n - 1)]:
        graph.add(
            gtsam.BetweenFactorPose2(
                keys[a],
                keys[b],
                gtsam.Pose2(1.0, 0.0, 0.0),
                robust(gaussian(information=pg.edge_information[0]), kernel, 3.0),
            )
        )
    return graph, initial, keys


def test_false_loop_closures_are_harmless_under_a_cauchy_kernel(m3500):
    pg, truth = m3500
    graph, initial, keys = _with_false_loops(pg, None, 1)
    plain, _ = optimize_batch(graph, initial)
    assert ate_rmse(poses_of(plain, keys), truth) > 10.0  # measured 15.4 m (30.7 with ten)
    graph, initial, keys = _with_false_loops(pg, "cauchy", 10)
    kept, _ = optimize_batch(graph, initial)
    assert ate_rmse(poses_of(kept, keys), truth) < 1.1  # measured 1.02 m (0.79 without them)


def test_smoother_modes_agree_on_a_small_landmark_graph():
    rng = np.random.default_rng(2)
    truth = [np.array([k * 1.0, 0.0, 0.0]) for k in range(6)]
    lm = np.array([2.5, 2.0])
    out = {}
    for mode in ("batch", "isam2"):
        sm = Smoother(mode)
        sm.add_factor(gtsam.PriorFactorPose2(pose_key(1, 0), pose2(truth[0]), diagonal([1e-3] * 3)))
        sm.insert(pose_key(1, 0), pose2(truth[0]))
        sm.insert(landmark_key(4), lm + 0.5)
        for k in range(1, 6):
            sm.add_factor(
                gtsam.BetweenFactorPose2(
                    pose_key(1, k - 1), pose_key(1, k), gtsam.Pose2(1.0, 0.0, 0.0), diagonal([0.1, 0.1, 0.05])
                )
            )
            sm.insert(pose_key(1, k), pose2(truth[k] + rng.normal(scale=0.2, size=3)))
        for k in range(6):
            d = lm - truth[k][:2]
            sm.add_factor(
                gtsam.BearingRangeFactor2D(
                    pose_key(1, k),
                    landmark_key(4),
                    gtsam.Rot2(np.arctan2(d[1], d[0])),
                    float(np.hypot(*d)),
                    diagonal([0.01, 0.02]),
                )
            )
        sm.optimize(final=True)
        out[mode] = poses_of(sm.estimate(), [pose_key(1, k) for k in range(6)])
        np.testing.assert_allclose(sm.point(landmark_key(4)), lm, atol=1e-3)
    np.testing.assert_allclose(out["batch"], np.array(truth), atol=1e-3)
    # iSAM2 keeps linearisation points within relinearize_threshold, which
    # costs it a few 1e-4 here
    np.testing.assert_allclose(out["isam2"], out["batch"], atol=2e-3)
