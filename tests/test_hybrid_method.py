"""The `hybrid` method end to end: on a shortened vicon_lab it merges the
two robots by map merging and tracks both in one frame; robots whose maps
never overlap stay in their own frames."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.hybrid import method as hybrid_method
from mrslam.algorithms.interface import MethodResult, without_ground_truth
from mrslam.algorithms.params import ParamError
from mrslam.core.se2 import between
from mrslam.core.streams import Dataset, Odometry, RobotStreams, Scans
from mrslam.datasets import registry
from mrslam.datasets.convert import build
from mrslam.datasets.simulator import generate
from mrslam.evaluation import trajectory_metrics as tm

from helpers.rbpf_world import CORRIDOR, corridor_run, room_dataset

PARAMS = {"particles": 10}
SECONDS = 70.0
# Stated bound: one shared alignment for both robots, first 70 s (robot2
# joins at ~30 s), 10 particles. Measured 0.02-0.03 m (the robots' own
# APE is about the same); dead reckoning is off by ~0.1 m there.
TEAM_APE_BOUND = 0.08


def _head(ds: Dataset, seconds: float) -> Dataset:
    robots = {}
    for name, rs in ds.robots.items():
        s, o = rs.scans, rs.odom
        m, mo = s.t <= seconds, o.t <= seconds + 1.0
        robots[name] = RobotStreams(
            name=name,
            ground_truth=rs.ground_truth,
            odom=Odometry(t=o.t[mo], pose=o.pose[mo], twist=o.twist[mo]),
            scans=Scans(
                t=s.t[m],
                ranges=s.ranges[m],
                angle_min=s.angle_min,
                angle_increment=s.angle_increment,
                range_min=s.range_min,
                range_max=s.range_max,
            ),
        )
    return Dataset(name=ds.name, robots=robots, grid_map=ds.grid_map, metadata=ds.metadata)


@pytest.fixture(scope="module")
def vicon(tmp_path_factory):
    entry = registry.load_entry("vicon_lab")
    raw = tmp_path_factory.mktemp("vicon_lab") / "raw"
    generate(entry.folder, raw)
    return _head(build(entry, None, raw_dir=raw), SECONDS)


@pytest.fixture(scope="module")
def result(vicon) -> MethodResult:
    return hybrid_method.run(without_ground_truth(vicon), PARAMS, seed=1)


def test_robots_merge_into_one_frame_by_map_merging(vicon, result):
    assert result.frame == "common"
    assert [(m.robot, m.via) for m in result.merges] == [("robot2", "map_merging")]
    merge = result.merges[0]
    assert 0 < merge.t < SECONDS
    gt = {r: vicon.robots[r].ground_truth for r in ("robot1", "robot2")}
    starts = {r: g.pose[np.searchsorted(g.t, 0.0)] for r, g in gt.items()}
    trans, rot = tm.merge_error(starts["robot1"], starts["robot2"], merge.start_in_common, np.zeros(3))
    assert trans < 0.25 and rot < np.radians(3.0)


def test_team_ape_after_merging_is_within_the_stated_bound(vicon, result):
    pairs = {r: tm.associate(vicon.robots[r].ground_truth, result.trajectories[r]) for r in result.trajectories}
    team, _, _ = tm.ape_team(pairs)
    assert team < TEAM_APE_BOUND


def test_trajectories_are_at_processed_scan_times_including_before_the_merge(vicon, result):
    for name, traj in result.trajectories.items():
        scans = vicon.robots[name].scans
        assert np.all(np.diff(traj.t) > 0) and set(traj.t) <= set(scans.t)
        assert traj.t[0] == scans.t[0] and traj.t[0] < result.merges[0].t < traj.t[-1]
    # robot1's start frame is the common one; robot2 starts where the merge put it.
    assert np.allclose(result.trajectories["robot1"].pose[0], 0.0)
    start2 = result.trajectories["robot2"].pose[0]
    assert np.hypot(*between(result.merges[0].start_in_common, start2)[:2]) < 0.1


def test_map_and_phases(result):
    assert set(np.unique(result.grid_map.occupancy)) == {-1, 0, 1}
    assert result.phases["integration"] > 0 and "map_merging" in result.phases
    assert {"scan_matching", "map_update"} <= set(result.phases)


def test_robots_that_never_overlap_stay_in_their_own_frames():
    room = room_dataset(robots=1, step=0.3).robots["robot1"]
    run = corridor_run(length=12.0, step=0.3, seed=4)
    t = np.arange(len(run.truth)) * 0.1
    corridor = RobotStreams(
        name="robot2",
        odom=Odometry(t=t, pose=run.odom, twist=np.full((len(t), 2), np.nan)),
        scans=Scans(
            t=t,
            ranges=run.ranges,
            angle_min=float(run.laser.angles[0]),
            angle_increment=float(run.laser.angles[1] - run.laser.angles[0]),
            range_min=0.0,
            range_max=float(run.laser.range_max),
        ),
    )
    assert CORRIDOR.size
    ds = Dataset(name="apart", robots={"robot1": room, "robot2": corridor})
    res = hybrid_method.run(without_ground_truth(ds), {"particles": 4, "merge_interval_s": 1.0}, seed=0)
    assert res.frame == "per_robot" and res.merges == [] and res.grid_map is None
    assert set(res.trajectories) == {"robot1", "robot2"}
    assert np.allclose(res.trajectories["robot2"].pose[0], 0.0)


def test_unknown_parameters_are_rejected(vicon):
    with pytest.raises(ValueError, match="partciles"):
        hybrid_method.run(vicon, {"partciles": 3}, seed=0)
    with pytest.raises(ValueError, match="lup"):
        hybrid_method.run(vicon, {"lup": "exact"}, seed=0)


def test_acceptance_threshold_is_a_shortcut_for_the_map_merging_one():
    hp = hybrid_method.parse_params({"acceptance_threshold": 0.8, "merge": {"rival_ratio": 3}})
    assert (hp.merge.acceptance_threshold, hp.merge.rival_ratio) == (0.8, 3.0)
    for bad in ({"acceptance_threshold": 1.5}, {"acceptance_threshold": 0.8, "merge": {"acceptance_threshold": 0.7}}):
        with pytest.raises(ParamError) as err:
            hybrid_method.parse_params(bad)
        assert err.value.key == "acceptance_threshold"


def test_the_confirmed_rule_waits_for_a_confirming_attempt_and_the_literal_one_does_not(vicon):
    literal = hybrid_method.run(without_ground_truth(vicon), PARAMS | {"merge_rule": "literal"}, seed=1)
    confirmed = hybrid_method.run(without_ground_truth(vicon), PARAMS | {"merge_rule": "confirmed"}, seed=1)
    assert literal.labels == [] and confirmed.labels == ["merges confirmed x1 (not in Algorithm 3)"]
    assert [m.robot for m in literal.merges] == ["robot2"]
    # the confirmed rule commits at a later attempt than the first success, the literal one at it
    assert confirmed.merges[0].t > literal.merges[0].t
    assert any("merge safeguard" in n for n in confirmed.notes)


def test_the_default_rule_is_labelled_and_says_what_it_refused(result):
    assert result.labels == ["merges checked for aliasing by wall evidence and robot sightings (not in Algorithm 3)"]
    assert any(n.startswith("merge rule: a success merges unless") for n in result.notes)


def test_a_wrong_first_success_is_never_committed_by_the_confirmed_rule(monkeypatch):
    """relativePose scripted: a success far off, then two that agree with
    each other. Paper-literal merges the wrong one; the confirmed rule the right."""
    from mrslam.algorithms.hybrid import joint_filter
    from mrslam.algorithms.map_merging import Hypothesis, MergeResult
    from mrslam.algorithms.map_merging.alignment import Agreement

    cov = np.diag([0.02**2, 0.02**2, np.radians(0.5) ** 2])
    script = [np.array([25.0, 3.0, 0.0]), np.array([0.5, 0.2, 0.0]), np.array([0.51, 0.2, 0.0])]

    def scripted(_a, _b, _p, _carried=()):
        transform = script[min(scripted.calls, len(script) - 1)]
        scripted.calls += 1
        walls = Agreement(0.95, 950, 50, 200 + 50 * scripted.calls, walls_confirmed=180, walls_contradicted=20)
        return MergeResult(
            transform=transform,
            covariance=cov,
            success=True,
            acceptance=0.95,
            reason="scripted",
            hypotheses=[Hypothesis(transform=transform, score=walls)],
        )

    ds = room_dataset(robots=2, step=0.3)
    committed = {}
    for conf, rule in ((0, "literal"), (1, "confirmed")):
        scripted.calls = 0
        monkeypatch.setattr(joint_filter, "relative_pose", scripted)
        res = hybrid_method.run(
            without_ground_truth(ds), {"particles": 4, "merge_interval_s": 1.0, "merge_rule": rule}, seed=0
        )
        committed[conf] = res.merges[0].start_in_common
    np.testing.assert_allclose(committed[0], script[0])
    np.testing.assert_allclose(committed[1], script[2])


def test_merge_carry_feeds_each_pair_its_last_attempts_best_hypotheses(monkeypatch):
    """relativePose scripted: robot1+robot2 merge at their first attempt,
    robot3 never. With `merge_carry: 2` every attempt gets the two best
    hypotheses of the last attempt on the same two frames; the joint
    filter's first attempt with robot3 gets robot1's (the anchor's) with
    robot3; with the default 0, nothing is carried."""
    from mrslam.algorithms.hybrid import joint_filter
    from mrslam.algorithms.map_merging import Hypothesis, MergeResult
    from mrslam.algorithms.map_merging.alignment import Agreement

    cov = np.diag([0.02**2, 0.02**2, np.radians(0.5) ** 2])

    def scripted(map_a, map_b, _p, carried=()):
        k = len(calls)
        calls.append([np.array(c) for c in carried])
        walls = Agreement(0.95, 950, 50, 300, walls_confirmed=180, walls_contradicted=20)
        hyps = [Hypothesis(transform=np.array([float(k), j, 0.0]), score=walls) for j in (0.0, 1.0, 2.0)]
        return MergeResult(
            transform=hyps[0].transform,
            covariance=cov,
            success=k == 0,
            acceptance=0.95,
            reason="scripted",
            hypotheses=hyps,
        )

    ds = room_dataset(robots=3, step=0.3)
    params = {"particles": 4, "merge_interval_s": 1.0, "merge_rule": "literal"}
    for carry in (0, 2):
        calls: list = []
        monkeypatch.setattr(joint_filter, "relative_pose", scripted)
        res = hybrid_method.run(without_ground_truth(ds), params | {"merge_carry": carry}, seed=0)
        assert [m.robot for m in res.merges] == ["robot2"] and len(calls) > 3
        if carry == 0:
            assert all(c == [] for c in calls) and res.labels == []
            continue
        assert res.labels == ["the 2 best hypotheses of each attempt carried into the next (not in Algorithm 3)"]
        # call 0: robot1+robot2 (merged); call 1: the joint with robot3, which robot1 never tried
        # alone (the first success ended that round), so nothing to start from; then each attempt
        # carries the last one's two best
        assert calls[0] == [] and calls[1] == []
        for k in range(2, len(calls)):
            np.testing.assert_array_equal(np.array(calls[k]), [[k - 1.0, 0.0, 0.0], [k - 1.0, 1.0, 0.0]])


def test_merge_carry_must_not_be_negative():
    with pytest.raises(ParamError, match="merge_carry"):
        hybrid_method.parse_params({"merge_carry": -1})


def test_the_joint_filter_starts_from_its_anchors_attempts_with_a_robot():
    """The joint filter's frame is its anchor's: its first attempt with a
    robot carries the anchor's own hypotheses for that robot (inverted when
    the robot's frame was map a's)."""
    from mrslam.algorithms.hybrid import HybridSLAM
    from mrslam.algorithms.hybrid.joint_filter import JOINT
    from mrslam.algorithms.rbpf import LaserGeometry
    from mrslam.core.se2 import compose

    ds = room_dataset(robots=3, step=0.3)
    lasers = {n: LaserGeometry.from_scans(ds.robots[n].scans) for n in ds.robot_names()}
    slam = HybridSLAM(lasers, hybrid_method.parse_params({"particles": 2, "merge_carry": 2}), seed=0)
    slam.anchor = "robot2"
    t = np.array([1.0, 2.0, 0.3])
    slam.carried[("robot2", "robot3")] = [t]
    slam.carried[("robot1", "robot2")] = [t]
    np.testing.assert_array_equal(slam._carried((JOINT, "robot3"))[0], t)
    (back,) = slam._carried((JOINT, "robot1"))  # robot1's frame was map a's: b's frame in a's, inverted
    np.testing.assert_allclose(compose(t, back), [0.0, 0.0, 0.0], atol=1e-12)
    slam.carried[(JOINT, "robot3")] = [2 * t]  # once the joint filter tried, its own
    np.testing.assert_array_equal(slam._carried((JOINT, "robot3"))[0], 2 * t)
