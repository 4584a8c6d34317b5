"""Howard's multi-robot particle filter (method `howard`): encounters, the
causal and acausal queues, the merge records and the frames of the result,
on a synthetic room where every quantity is known."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.howard import (
    ENGINE_DEFAULTS,
    AcausalQueue,
    CausalQueue,
    Detection,
    HowardFilter,
    HowardFilterParams,
    RobotLog,
    collect_detections,
    mutual_heading,
    relative_pose,
    sample_relative_poses,
)
from mrslam.algorithms.howard import method as howard_method
from mrslam.algorithms.howard.encounter import measurement_of
from mrslam.algorithms.interface import without_ground_truth
from mrslam.algorithms.rbpf import ParticleFilter, RBPFParams
from mrslam.core.motion_model import OdometryNoise, simulate_odometry
from mrslam.core.se2 import between, compose, wrap
from mrslam.core.streams import Dataset, Odometry, Poses, RobotDetections, RobotStreams, Scans
from mrslam.evaluation.trajectory_metrics import ape_team, associate, merge_error

from helpers.rbpf_world import ANGLES, RANGE_MAX, cast, loop_path

FAST = {"particles": 6, "linear_update": 0.3, "angular_update": 0.3}


# ---------------------------------------------------------------- a room with robots that meet


def _robot(name: str, truth: np.ndarray, t: np.ndarray, seed: int, noise: float = 0.03) -> RobotStreams:
    rng = np.random.default_rng(seed)
    odom = simulate_odometry(truth, OdometryNoise(noise, noise, noise, noise), rng)
    r = cast(truth)
    r = np.where(np.isfinite(r), r + 0.01 * rng.standard_normal(r.shape), np.inf).astype(np.float32)
    scans = Scans(
        t=t,
        ranges=r,
        angle_min=float(ANGLES[0]),
        angle_increment=float(ANGLES[1] - ANGLES[0]),
        range_min=0.0,
        range_max=RANGE_MAX,
    )
    return RobotStreams(
        name=name,
        odom=Odometry(t=t, pose=odom, twist=np.full((len(t), 2), np.nan)),
        scans=scans,
        ground_truth=Poses(t=t, pose=truth),
    )


def _sighting(observer: Poses, target: Poses, k: int) -> tuple[float, float, float, float]:
    rel = between(observer.pose[k], target.pose[k])
    return (float(observer.t[k]), *measurement_of(rel))


def room_team(robots: int = 2, meet: dict | None = None, step: float = 0.1) -> Dataset:
    """Robots driving the loop around the central block, robot k starting
    (k - 1) / robots of the way round, each in its own odometry frame.
    `meet` maps (observer, target) -> scan indices where observer sees
    target (exact range, bearing and heading from the ground truth)."""
    path = loop_path(step)
    n = len(path)
    t = np.arange(n) * 0.1
    out = {}
    for k in range(1, robots + 1):
        truth = np.roll(path, -((k - 1) * n // robots), axis=0)
        out[f"robot{k}"] = _robot(f"robot{k}", truth, t, seed=10 + k)
    for (o, g), ks in (meet or {}).items():
        rows = [_sighting(out[f"robot{o}"].ground_truth, out[f"robot{g}"].ground_truth, k) for k in ks]
        cols = np.array(rows).reshape(-1, 4)
        prev = out[f"robot{o}"].detections
        det = RobotDetections(
            t=cols[:, 0], robot=np.full(len(rows), g), range=cols[:, 1], bearing=cols[:, 2], heading=cols[:, 3]
        )
        if prev is not None:
            det = RobotDetections(
                *(
                    np.concatenate([getattr(prev, f), getattr(det, f)])
                    for f in ("t", "robot", "range", "bearing", "heading")
                )
            )
        out[f"robot{o}"].detections = det
    return Dataset(name="room_team", robots=out)


ENCOUNTER = 60  # scan index of robot 2's first sighting of robot 1


@pytest.fixture(scope="module")
def team():
    return room_team(2, meet={(2, 1): [ENCOUNTER, ENCOUNTER + 5], (1, 2): [ENCOUNTER + 40]})


@pytest.fixture(scope="module")
def merged(team):
    return howard_method.run(without_ground_truth(team), {"init": "encounter"} | FAST, seed=1)


def _start(ds: Dataset, r: str) -> np.ndarray:
    return ds.robots[r].ground_truth.pose[0]


def _team_ape(ds: Dataset, res) -> float:
    return ape_team({r: associate(ds.robots[r].ground_truth, p) for r, p in res.trajectories.items()})[0]


# ---------------------------------------------------------------- encounter geometry


def test_relative_pose_places_the_target_where_it_is():
    observer, target = np.array([1.0, 2.0, 0.7]), np.array([3.0, 1.5, -2.5])
    r, b, h = measurement_of(between(observer, target))
    assert np.allclose(compose(observer, relative_pose(r, b, h)), target)
    d = Detection(0.0, "robot1", "robot2", r, b, h)
    assert np.allclose(compose(observer, d.delta("robot1")), target)
    assert np.allclose(compose(target, d.delta("robot2")), observer)  # seen the other way round


def test_mutual_sighting_gives_the_relative_heading():
    a, b = np.array([0.0, 0.0, 0.3]), np.array([2.0, 1.0, 2.9])
    _, bearing_ab, heading = measurement_of(between(a, b))
    _, bearing_ba, _ = measurement_of(between(b, a))
    assert abs(wrap(mutual_heading(bearing_ab, bearing_ba) - heading)) < 1e-12


def test_noisy_relative_poses_spread_as_the_detection_noise():
    rng = np.random.default_rng(0)
    draws = sample_relative_poses(2.0, 0.0, 0.5, (0.05, 0.02, 0.05), 4000, rng)
    assert np.allclose(draws.mean(axis=0), [2.0, 0.0, 0.5], atol=0.005)
    assert np.allclose(draws.std(axis=0), [0.05, 2.0 * 0.02, 0.05], rtol=0.1)


def test_detections_with_bad_ids_or_no_heading_are_dropped_and_counted():
    ds = room_team(2)
    t = ds.robots["robot1"].scans.t
    ds.robots["robot1"].detections = RobotDetections(
        t=t[[1, 2, 3, 4]],
        robot=np.array([7, 1, 2, 2]),
        range=np.ones(4),
        bearing=np.zeros(4),
        heading=np.array([0.0, 0.0, np.nan, 0.1]),
    )
    log = collect_detections(ds)
    assert [(d.observer, d.target, d.t) for d in log.detections] == [("robot1", "robot2", t[4])]
    assert log.rejected == {"unknown robot": 1, "self": 1, "no heading": 1}


# ---------------------------------------------------------------- the backward replay


def _straight_log(noise: float = 0.02, seed: int = 0) -> tuple[RobotLog, np.ndarray]:
    x = np.arange(0.0, 6.0, 0.05)
    truth = np.column_stack([x, np.full_like(x, 0.3), np.zeros_like(x)])
    rs = _robot("robot1", truth, np.arange(len(x)) * 0.1, seed, noise)
    return RobotLog.from_streams(rs), truth


def _drive(queue, pf, log):
    while queue.pending(np.inf):
        queue.advance()
    return pf.trajectory(queue.slot)


def test_replaying_a_straight_drive_backwards_retraces_the_forward_one():
    log, truth = _straight_log()
    params = RBPFParams(particles=8, linear_update=0.3, **ENGINE_DEFAULTS)  # the maps Howard's filter replays on
    fwd_pf = ParticleFilter(params, seed=1)
    t_f, p_f = _drive(CausalQueue(fwd_pf, log, truth[0], log.t[0], include_t0=True), fwd_pf, log)
    bwd_pf = ParticleFilter(params, seed=2)
    back = AcausalQueue(bwd_pf, log, truth[-1], log.t[-1])  # starts at the end, drives to the start
    t_b, p_b = _drive(back, bwd_pf, log)
    assert np.all(np.diff(t_b) < 0) and t_b[0] == log.t[-1] and len(t_b) >= 15
    k_f, k_b = np.searchsorted(log.t, t_f), np.searchsorted(log.t, t_b)
    assert np.max(np.hypot(*(p_f[:, :2] - truth[k_f, :2]).T)) < 0.05
    assert np.max(np.hypot(*(p_b[:, :2] - truth[k_b, :2]).T)) < 0.05
    assert np.max(np.abs(wrap(p_b[:, 2] - truth[k_b, 2]))) < 0.03
    # the forward path, read at the backward stamps
    on_fwd = np.interp(t_b, t_f, p_f[:, 0])
    assert np.max(np.abs(on_fwd - p_b[:, 0])) < 0.06


def test_backward_increments_are_the_forward_ones_inverted():
    # No motion noise and no scan matching: the virtual robot is pure
    # odometry run backwards, and must land exactly on the forward poses.
    log, truth = _straight_log(noise=0.05, seed=3)
    exact = RBPFParams(
        particles=2,
        trans_per_trans=0.0,
        trans_per_rot=0.0,
        rot_per_trans=0.0,
        rot_per_rot=0.0,
        min_score=1e9,
        linear_update=0.0,
    )
    pf = ParticleFilter(exact, seed=0)
    end = log.odom[-1]  # start in the odometry frame
    t_b, p_b = _drive(AcausalQueue(pf, log, end, log.t[-1]), pf, log)
    assert np.allclose(t_b, log.t[::-1])
    assert np.allclose(p_b, log.odom[::-1], atol=1e-9)


# ---------------------------------------------------------------- the method


def test_newcomer_joins_at_its_first_encounter_with_its_past_replayed(team, merged):
    res = merged
    assert res.frame == "common" and set(res.trajectories) == {"robot1", "robot2"}
    (m,) = res.merges
    t_enc = team.robots["robot2"].scans.t[ENCOUNTER]
    assert m.robot == "robot2" and m.via == "encounter" and m.t == pytest.approx(t_enc)
    trans, rot = merge_error(_start(team, "robot1"), _start(team, "robot2"), m.start_in_common, np.zeros(3))
    assert trans < 0.15 and rot < 0.05
    t2 = res.trajectories["robot2"].t
    assert t2[0] < 1.0 < t_enc < t2[-1] and np.all(np.diff(t2) > 0)  # the backward replay reached its start
    assert _team_ape(team, res) < 0.1
    assert res.phases["integration"] > 0 and {"scan_matching", "encounter", "map_export"} <= set(res.phases)
    assert res.grid_map is not None and res.labels == []
    assert any("robot2 joined at" in n for n in res.notes)


def test_same_seed_same_result(team, merged):
    again = howard_method.run(without_ground_truth(team), {"init": "encounter"} | FAST, seed=1)
    for r, p in merged.trajectories.items():
        assert np.array_equal(again.trajectories[r].pose, p.pose)


def test_known_initial_poses_put_every_robot_in_the_filter_from_the_start(team):
    starts = {r: rs.ground_truth.pose[0] for r, rs in team.robots.items()}
    res = howard_method.run(without_ground_truth(team), {"init": "oracle", "initial_poses": starts} | FAST, seed=1)
    assert res.frame == "common" and res.merges == [] and res.labels == ["oracle-initialised"]
    for p in res.trajectories.values():
        assert p.t[0] == 0.0
    # the first scan is matched against robot 1's first one: a few cm at most
    first = res.trajectories["robot2"].pose[0]
    assert np.hypot(*(first - between(starts["robot1"], starts["robot2"]))[:2]) < 0.15
    assert _team_ape(team, res) < 0.1


@pytest.mark.parametrize("variant", [{"interleave": "end"}, {"acausal_per_step": 1}, {"encounter_noise": True}])
def test_interleavings_and_noisy_encounters_merge_too(team, variant):
    res = howard_method.run(without_ground_truth(team), {"init": "encounter"} | FAST | variant, seed=2)
    (m,) = res.merges
    trans, rot = merge_error(_start(team, "robot1"), _start(team, "robot2"), m.start_in_common, np.zeros(3))
    assert trans < 0.3 and rot < 0.1 and _team_ape(team, res) < 0.15


def test_wrong_ids_do_not_crash_and_without_an_encounter_each_robot_stays_in_its_frame():
    ds = room_team(2)
    t = ds.robots["robot1"].scans.t
    ds.robots["robot1"].detections = RobotDetections(
        t=t[[5, 6]], robot=np.array([9, 1]), range=np.ones(2), bearing=np.zeros(2), heading=np.zeros(2)
    )
    res = howard_method.run(without_ground_truth(ds), {"init": "encounter"} | FAST, seed=0)
    assert res.frame == "per_robot" and res.merges == [] and set(res.trajectories) == {"robot1", "robot2"}
    assert any("no encounter" in n for n in res.notes)
    assert any("1 unknown robot" in n and "1 self" in n for n in res.notes)
    for p in res.trajectories.values():
        assert np.allclose(p.pose[0], 0.0)  # each in its own odometry frame


def test_a_robot_that_never_meets_anyone_is_left_out_and_named():
    ds = room_team(3, meet={(1, 2): [ENCOUNTER]})
    res = howard_method.run(without_ground_truth(ds), {"init": "encounter"} | FAST, seed=0)
    assert res.frame == "common" and set(res.trajectories) == {"robot1", "robot2"}
    assert [m.robot for m in res.merges] == ["robot2"]
    assert any("robot3" in n and "left out" in n for n in res.notes)


def test_a_robot_seen_during_a_backward_replay_joins_through_it():
    # robot 3 is seen only by robot 2, before robot 2 meets robot 1: only
    # the virtual robot replaying robot 2's past can bring it in.
    ds = room_team(3, meet={(2, 3): [20], (2, 1): [ENCOUNTER]})
    res = howard_method.run(without_ground_truth(ds), {"init": "encounter"} | FAST, seed=0)
    assert {m.robot: m.t for m in res.merges} == pytest.approx(
        {"robot2": ds.robots["robot2"].scans.t[ENCOUNTER], "robot3": ds.robots["robot2"].scans.t[20]}
    )
    for m in res.merges:
        trans, _ = merge_error(_start(ds, "robot1"), _start(ds, m.robot), m.start_in_common, np.zeros(3))
        assert trans < 0.3
    assert any("robot3 joined" in n and "backward replay" in n for n in res.notes)
    assert _team_ape(ds, res) < 0.15


def test_parameters_are_checked():
    ds = room_team(2)
    with pytest.raises(ValueError, match="particels"):
        howard_method.run(ds, {"init": "encounter", "particels": 3}, seed=0)
    with pytest.raises(ValueError, match="init"):
        howard_method.run(ds, {"init": "guess"}, seed=0)
    with pytest.raises(ValueError, match="interleave"):
        HowardFilterParams(interleave="sideways")
    with pytest.raises(ValueError, match="initial_poses"):
        howard_method.run(ds, {"init": "oracle"}, seed=0)


def test_howards_filter_keeps_full_maps_unless_told_otherwise():
    # The engine's default is endpoint maps; Howard's joint filter keeps full
    # ones (docs/methods.md, "The RBPF engine's particle maps"), visibly overridable.
    assert RBPFParams().particle_maps == "endpoints"
    assert howard_method.parse_params({"particles": 5}).rbpf.particle_maps == "full"
    assert howard_method.parse_params(None).rbpf.free_check is True
    assert howard_method.parse_params({"particle_maps": "endpoints"}).rbpf.particle_maps == "endpoints"
    assert howard_method.HowardParams().rbpf.particle_maps == "full"
    assert HowardFilter({}).params.particle_maps == "full"
