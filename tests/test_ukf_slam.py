"""Multi-robot UKF / EKF SLAM end to end: noise-free recovery, merges at
encounters (synthetic and the simulated landmark_field), the method
contract, and the inputs it refuses."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mrslam.algorithms.interface import without_ground_truth
from mrslam.algorithms.params import for_dataset, load
from mrslam.algorithms.ukf import method as ukf_method
from mrslam.algorithms.ukf.events import InputError
from mrslam.algorithms.ukf.multi_robot import run_slam
from mrslam.algorithms.ukf.params import SlamParams
from mrslam.core.se2 import between
from mrslam.core.streams import Dataset, LandmarkObservations, Odometry

from helpers.landmark_world import LANDMARKS, QUIET, synthetic, two_robots


def oracle_params(ds: Dataset, **extra) -> dict:
    starts = {r: rs.ground_truth.pose[0] for r, rs in ds.robots.items()}
    return {"init": "oracle", "initial_poses": starts} | extra


def landmark_errors(result, ds: Dataset) -> np.ndarray:
    """Errors of the estimated landmarks in robot 1's true start frame."""
    s1 = ds.robots["robot1"].ground_truth.pose[0]
    truth = dict(zip(ds.landmark_map.landmark_id.tolist(), ds.landmark_map.xy, strict=True))
    errs = []
    for i, xy in zip(result.landmarks.landmark_id, result.landmarks.xy, strict=True):
        local = between(s1, np.array([*truth[int(i)], 0.0]))[:2]
        errs.append(np.hypot(*(xy - local)))
    return np.array(errs)


@pytest.mark.parametrize("kind", ["ukf", "ekf"])
def test_noise_free_known_initial_poses_recover_the_true_landmarks(kind):
    ds = two_robots()
    res = ukf_method.run(without_ground_truth(ds), oracle_params(ds, filter=kind, **QUIET), seed=0)
    assert len(res.landmarks) == len(LANDMARKS)
    # bound 10 um (measured: UKF 1e-7 m, EKF 1e-14 m); the UKF's mean
    # carries the models' curvature over its small assumed noise, the EKF's not
    assert landmark_errors(res, ds).max() < 1e-5
    assert res.frame == "common" and res.labels == ["oracle-initialised"]
    assert {m.robot for m in res.merges} == {"robot2"} and res.merges[0].via == "oracle"


@pytest.mark.parametrize("kind,heading", [("ukf", "bearings"), ("ekf", "bearings"), ("ukf", "measured")])
def test_noise_free_encounter_merges_the_robots_at_their_true_relative_pose(kind, heading):
    ds = two_robots(with_heading=True)
    params = {"init": "encounter", "encounter_heading": heading, "detection_heading_sd": 0.0005, **QUIET}
    res = ukf_method.run(without_ground_truth(ds), params | {"filter": kind}, seed=0)
    (m,) = res.merges
    assert m.robot == "robot2" and m.via == "encounter" and 5.0 < m.t < 30.0
    s = {r: rs.ground_truth.pose[0] for r, rs in ds.robots.items()}
    err = between(between(s["robot1"], s["robot2"]), m.start_in_common)
    assert np.hypot(err[0], err[1]) < 1e-4 and abs(err[2]) < 1e-5  # measured: UKF 1e-6 m, EKF 1e-14 m
    assert landmark_errors(res, ds).max() < 1e-5
    # robot 2's landmarks were transformed; its duplicates were ignored
    origin = res.landmark_origin
    assert set(origin.values()) == {"robot1", "robot2"}
    assert len(res.landmark_history) == 2 and res.landmark_history[0][0] == pytest.approx(m.t)


def test_trajectories_are_in_the_common_frame_at_odometry_stamps():
    ds = two_robots()
    res = ukf_method.run(without_ground_truth(ds), {"init": "encounter", **QUIET}, seed=0)
    for r, traj in res.trajectories.items():
        odom_t = ds.robots[r].odom.t
        assert np.all(np.isin(traj.t, odom_t))
        assert 9.0 < len(traj.t) / (odom_t[-1] - odom_t[0]) < 11.0  # 10 Hz output
        truth = ds.robots[r].ground_truth
        s1 = ds.robots["robot1"].ground_truth.pose[0]
        ref = between(np.broadcast_to(s1, (len(traj.t), 3)), truth.pose[np.searchsorted(truth.t, traj.t)])
        assert np.abs(traj.pose[:, :2] - ref[:, :2]).max() < 1e-4


def test_robots_join_one_by_one_through_any_merged_robot():
    # robot 3 never comes near robot 1, only near robot 2
    ds = synthetic(
        [(0.0, -2.0, 0.0), (6.0, 2.0, np.pi), (12.0, -2.0, 0.0)], [(0.3, 0.15), (0.3, 0.15), (0.3, 0.15)], duration=60.0
    )
    res = ukf_method.run(without_ground_truth(ds), {"init": "encounter", **QUIET}, seed=0)
    assert [m.robot for m in res.merges][:1] == ["robot2"]
    assert {m.robot for m in res.merges} == {"robot2", "robot3"}
    assert set(res.trajectories) == {"robot1", "robot2", "robot3"}


def test_a_robot_that_never_meets_stays_out_of_the_common_frame():
    ds = synthetic([(0.0, -2.0, 0.0), (30.0, 2.0, np.pi)], [(0.3, 0.15), (0.3, 0.15)], duration=30.0)
    res = ukf_method.run(without_ground_truth(ds), {"init": "encounter", **QUIET}, seed=0)
    assert res.frame == "common" and res.merges == []
    assert set(res.trajectories) == {"robot1"}
    assert any("robot2" in n and "left out" in n for n in res.notes)
    assert set(res.landmark_origin.values()) == {"robot1"}


def test_duplicates_can_be_fused_instead_of_ignored():
    ds = two_robots(noise=(0.02, 0.005, 0.01))
    base = {"init": "encounter", "range_sd": 0.02, "bearing_sd": 0.005}
    ignored = run_slam(without_ground_truth(ds), load(SlamParams, base), "ukf")
    fused = run_slam(without_ground_truth(ds), load(SlamParams, base | {"duplicates": "fuse"}), "ukf")
    assert ignored.merges[0].duplicates and fused.merges[0].duplicates == ignored.merges[0].duplicates
    # fusing adds what the newcomer knew: the common copies become more certain
    dup = ignored.merges[0].duplicates[0]
    i = list(ignored.snapshots[0].ids).index(dup)
    j = list(fused.snapshots[0].ids).index(dup)
    assert np.all(fused.snapshots[0].sd[j] < ignored.snapshots[0].sd[i])


def test_nearest_neighbour_association_finds_the_landmarks_without_ids():
    ds = two_robots()
    res = ukf_method.run(without_ground_truth(ds), oracle_params(ds, association="nearest", **QUIET), seed=0)
    # reported under the id most of each landmark's observations carried
    assert sorted(res.landmarks.landmark_id) == list(range(6, 6 + len(LANDMARKS)))
    assert landmark_errors(res, ds).max() < 1e-5


def _nan_range_at_row_3() -> Dataset:
    """Two robots, robot2's fourth landmark range NaN."""
    ds = two_robots()
    lm = ds.robots["robot2"].landmarks
    bad = lm.range.copy()
    bad[3] = np.nan
    ds.robots["robot2"].landmarks = LandmarkObservations(
        t=lm.t, landmark_id=lm.landmark_id, range=bad, bearing=lm.bearing
    )
    return ds


def test_nan_in_the_input_is_a_clear_error():
    ds = _nan_range_at_row_3()
    with pytest.raises(InputError, match=r"robot2: landmarks.range is not finite at row 3"):
        ukf_method.run(without_ground_truth(ds), oracle_params(ds), seed=0)


def test_odometry_without_twist_is_driven_by_its_poses():
    ds = two_robots()
    ref = ukf_method.run(without_ground_truth(ds), oracle_params(ds, **QUIET), seed=0)
    for rs in ds.robots.values():
        rs.odom = Odometry(t=rs.odom.t, pose=rs.odom.pose, twist=np.full_like(rs.odom.twist, np.nan))
    res = ukf_method.run(without_ground_truth(ds), oracle_params(ds, **QUIET), seed=0)
    for r in ref.trajectories:
        assert np.allclose(res.trajectories[r].pose, ref.trajectories[r].pose, atol=1e-6)


def test_unknown_parameters_are_refused_with_their_names():
    with pytest.raises(ValueError, match="range_sdd"):
        load(SlamParams, {"range_sdd": 0.1})
    with pytest.raises(ValueError, match="duplicates"):
        load(SlamParams, {"duplicates": "merge"})


def test_numbers_written_the_yaml_1_1_way_are_numbers():
    import yaml

    p = load(SlamParams, yaml.safe_load("{trans_var_rate: 1e-4, psd_check_every: 50}"))
    assert p.trans_var_rate == 1e-4 and p.psd_check_every == 50


def test_per_dataset_parameters_override_the_shared_ones():
    p = load(SlamParams, for_dataset({"range_sd": 0.1, "per_dataset": {"synthetic": {"range_sd": 0.3}}}, "synthetic"))
    assert p.range_sd == 0.3
    other = {"range_sd": 0.1, "per_dataset": {"other": {"range_sd": 0.3}}}
    assert load(SlamParams, for_dataset(other, "x")).range_sd == 0.1


@pytest.fixture(scope="module")
def landmark_field(tmp_path_factory):
    from mrslam.datasets import registry
    from mrslam.datasets.convert import build
    from mrslam.datasets.simulator import generate

    raw = tmp_path_factory.mktemp("landmark_field") / "raw"
    entry = registry.load_entry("landmark_field")
    generate(entry.folder, raw)
    return build(entry, None, raw_dir=raw)


LANDMARK_FIELD = {
    "trans_var_rate": 1e-6,
    "trans_var_dist": 1e-4,
    "rot_var_rate": 1e-6,
    "rot_var_dist": 1e-4,
    "rot_var_turn": 1e-4,
    "range_sd": 0.05,
    "bearing_sd": 0.035,
}


@pytest.mark.parametrize("kind", ["ukf", "ekf"])
def test_landmark_field_merge_recovers_the_relative_pose(landmark_field, kind):
    ds = landmark_field
    run = run_slam(without_ground_truth(ds), load(SlamParams, {"init": "encounter"} | LANDMARK_FIELD), kind)
    (m,) = run.merges
    assert 101.0 < m.t < 110.0  # the scenario's meeting
    s = {r: rs.ground_truth.pose[0] for r, rs in ds.robots.items()}
    err = between(between(s["robot1"], s["robot2"]), m.start_in_common)
    # Bound: 1 m, 6 deg. Robot 2's start is ~11 m from where it meets robot
    # 1, so the heading error of one range-and-two-bearings fix (bearing sd
    # 2 deg: heading sd ~3 deg) moves it by ~0.5 m; the estimate must also be
    # consistent with the covariance the merge reports (3-D chi2, 99.9 %).
    assert np.hypot(err[0], err[1]) < 1.0 and abs(err[2]) < np.radians(6.0)
    e = np.array([*(m.start_in_common[:2] - between(s["robot1"], s["robot2"])[:2]), err[2]])
    assert e @ np.linalg.solve(m.cov, e) < 16.27


def test_the_workflow_runs_and_evaluates_the_method(landmark_field, tmp_path):
    # the run and evaluate stages as the workflow calls them, through MCAP
    from mrslam.datasets.mcap_io import write_dataset
    from mrslam.pipelines import evaluate_stage, run_stage

    mcap = write_dataset(tmp_path / "landmark_field.mcap", landmark_field)
    cfg = {"module": "ukf", "params": {"init": "encounter", "per_dataset": {"landmark_field": LANDMARK_FIELD}}}
    info = run_stage.run(mcap, "ukf_unknown", cfg, 1, tmp_path / "run")
    assert info["status"] == "ok" and info["frame"] == "common"
    assert [m["robot"] for m in info["merges"]] == ["robot2"]
    assert {"predict_s", "update_s", "integration_s"} <= set(info["timing"])
    out = evaluate_stage.evaluate(mcap, tmp_path / "run")
    m = out["metrics"]
    assert m["team_ape_rmse"] < 0.3 and m["landmark_rmse"] < 0.3 and m["merge_rot_error.robot2"] < np.radians(6)
    # Merges are measured against the run's frame origin; a run that does not
    # name it gets no merge errors, with the reason, rather than wrong ones.
    assert info["frame_origin"] == "robot1"
    run_json = tmp_path / "run" / "run.json"
    stripped = {k: v for k, v in json.loads(run_json.read_text()).items() if k != "frame_origin"}
    run_json.write_text(json.dumps(stripped))
    out = evaluate_stage.evaluate(mcap, tmp_path / "run")
    assert "merge_rot_error.robot2" not in out["metrics"]
    assert "common frame" in out["unavailable"]["merge_trans_error"]


def test_the_run_stage_makes_unusable_input_one_error_naming_the_dataset_file(tmp_path):
    from mrslam.pipelines.run_stage import run
    from mrslam.records.errors import FormatError

    ds = _nan_range_at_row_3()
    cfg = {"module": "ukf", "params": {"init": "encounter"}}
    with pytest.raises(FormatError, match=r"r1\.mcap: ukf_unknown cannot use this input: robot2: landmarks.range"):
        run(tmp_path / "r1.mcap", "ukf_unknown", cfg, 1, tmp_path / "out", dataset=ds)
    assert not (tmp_path / "out" / "run.json").exists()
