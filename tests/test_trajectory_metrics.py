"""Trajectory metrics: per-robot against shared (team) alignment."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.core.se2 import compose
from mrslam.core.streams import Poses
from mrslam.evaluation import trajectory_metrics as tm


def loop(n=300, radius=5.0, centre=(0.0, 0.0), phase=0.0):
    s = np.linspace(0, 2 * np.pi, n)
    t = np.arange(n) * 0.1
    x = centre[0] + radius * np.cos(s + phase)
    y = centre[1] + radius * np.sin(s + phase)
    return Poses(t=t, pose=np.column_stack([x, y, s + phase + np.pi / 2]))


def test_team_with_robot2_rotated_by_90_degrees_scores_badly_on_team_ape_only():
    gt = {"robot1": loop(), "robot2": loop(centre=(12.0, 0.0), radius=3.0)}
    rot = np.array([0.0, 0.0, np.pi / 2])
    est = {
        "robot1": gt["robot1"],
        "robot2": Poses(
            t=gt["robot2"].t, pose=compose(np.broadcast_to(rot, gt["robot2"].pose.shape), gt["robot2"].pose)
        ),
    }
    pairs = {r: tm.associate(gt[r], est[r]) for r in gt}
    per_robot = [tm.ape_per_robot(pairs[r]) for r in gt]
    team, team_per, _ = tm.ape_team(pairs)
    assert max(per_robot) < 1e-9
    assert team > 3.0
    assert min(team_per.values()) > 1.0


def test_team_ape_is_zero_for_a_common_rigid_offset():
    gt = {"robot1": loop(), "robot2": loop(centre=(12.0, 0.0), radius=3.0)}
    offset = np.array([4.0, -2.0, 0.7])
    est = {r: Poses(t=p.t, pose=compose(np.broadcast_to(offset, p.pose.shape), p.pose)) for r, p in gt.items()}
    team, _, al = tm.ape_team({r: tm.associate(gt[r], est[r]) for r in gt})
    assert team < 1e-9
    np.testing.assert_allclose(al.apply(est["robot1"].pose)[:, :2], gt["robot1"].pose[:, :2], atol=1e-9)


def test_rpe_per_metre_sees_drift_that_ape_alignment_hides():
    gt = loop()
    drift = gt.pose.copy()
    drift[:, 0] *= 1.05
    est = Poses(t=gt.t, pose=drift)
    assert tm.rpe(tm.associate(gt, est), 1.0, "m") > 0.01
    assert tm.rpe(tm.associate(gt, gt), 10, "frames") < 1e-12


def test_a_trajectory_shorter_than_the_rpe_step_is_unavailable_not_a_crash():
    short = Poses(t=loop().t[:6], pose=loop().pose[:6])
    with pytest.raises(tm.EvaluationError, match="RPE over 10 frames"):
        tm.rpe(tm.associate(short, short), 10, "frames")


def test_no_common_timestamps_is_a_clear_error():
    gt = loop()
    late = Poses(t=gt.t + 1000.0, pose=gt.pose)
    with pytest.raises(tm.EvaluationError, match="no estimate timestamps within"):
        tm.associate(gt, late)


def test_long_trajectories_are_thinned_evenly():
    gt = loop(n=20000)
    r, e = tm.associate(gt, gt)
    assert r.num_poses == tm.MAX_POSES == e.num_poses
    assert r.timestamps[0] == gt.t[0] and r.timestamps[-1] == gt.t[-1]


def test_merge_error_compares_relative_start_poses():
    s1, s2 = np.array([1.0, 2.0, 0.3]), np.array([4.0, -1.0, 2.0])
    from mrslam.core.se2 import between

    true_rel = between(s1, s2)
    trans, rot = tm.merge_error(s1, s2, true_rel, np.zeros(3))
    assert trans < 1e-12 and rot < 1e-12
    trans, rot = tm.merge_error(s1, s2, true_rel + [0.3, 0.4, 0.1], np.zeros(3))
    assert trans == pytest.approx(0.5) and rot == pytest.approx(0.1)


def test_merge_errors_are_relative_to_the_robot_whose_frame_is_the_common_one():
    from mrslam.core.se2 import between

    s = {
        "robot1": np.array([0.0, 0.0, 0.0]),
        "robot2": np.array([5.0, 1.0, 1.0]),
        "robot3": np.array([-2.0, 3.0, -0.5]),
    }
    # a method whose common frame is robot2's start, exactly right about robot3
    merges = [
        {"robot": "robot3", "start_in_common": between(s["robot2"], s["robot3"]), "via": "map_merging"},
        {
            "robot": "robot1",
            "start_in_common": between(s["robot2"], s["robot1"]) + [0.3, 0.4, 0.0],
            "via": "map_merging",
        },
        {"robot": "robot4", "start_in_common": np.zeros(3), "via": "oracle"},
    ]
    errors = tm.merge_errors(merges, s, "robot2")
    assert set(errors) == {"robot1", "robot3"}
    assert errors["robot3"][0] < 1e-12 and errors["robot3"][1] < 1e-12
    assert errors["robot1"][0] == pytest.approx(0.5)
    # measured against robot1 instead, robot3's right answer would look wrong
    assert tm.merge_errors(merges[:1], s, "robot1")["robot3"][0] > 1.0
    assert tm.merge_errors(merges, s, None) == {}


def test_team_rmse_from_positions_equals_evos_team_ape():
    """`ape_team_rmse` (one matrix product) gives `ape_team`'s number (a 4x4
    matrix per pose through evo) for robots with noise, a shared rotation
    and offset, and one robot off on its own."""
    rng = np.random.default_rng(5)
    gt = {f"robot{k}": loop(centre=(6.0 * k, 1.0 * k), radius=2.0 + k) for k in (1, 2, 3)}
    shift = np.array([1.5, -2.0, 0.7])
    est = {}
    for k, (r, g) in enumerate(gt.items()):
        pose = compose(np.broadcast_to(shift, g.pose.shape), g.pose) + rng.normal(0, 0.05, g.pose.shape)
        pose[:, 0] += 0.8 * (k == 2)
        est[r] = Poses(t=g.t, pose=pose)
    pairs = {r: tm.associate(gt[r], est[r]) for r in gt}
    for robots in (("robot1", "robot2"), ("robot2", "robot3"), ("robot1", "robot2", "robot3")):
        sub = {r: pairs[r] for r in robots}
        assert tm.ape_team_rmse(sub) == pytest.approx(tm.ape_team(sub)[0], rel=1e-12)
