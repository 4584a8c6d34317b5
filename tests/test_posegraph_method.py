"""Method `posegraph` end to end on the simulated data sets (landmarks:
landmark_field; laser: vicon_lab cut to 40 s, in which robot 2 glimpses
robot 1 once), in both solvers; its parameters and their sensor defaults."""

from __future__ import annotations

import math
import shutil
from dataclasses import fields, replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from mrslam.algorithms.interface import without_ground_truth
from mrslam.algorithms.params import ParamError
from mrslam.algorithms.posegraph import method as posegraph_method
from mrslam.algorithms.posegraph.params import SENSOR_DEFAULTS, PosegraphParams
from mrslam.algorithms.posegraph.registration import fit_se2, residuals
from mrslam.core.se2 import between
from mrslam.core.streams import Dataset
from mrslam.datasets import registry
from mrslam.datasets.convert import build
from mrslam.datasets.detections import interpolate_poses
from mrslam.datasets.simulator import generate


def _simulated(name: str, root: Path, duration: float | None = None) -> Dataset:
    """A shipped simulated data set, generated; `duration` cuts the
    scenario short (the same robots, routes and sensors)."""
    entry = registry.load_entry(name)
    folder = entry.folder
    if duration is not None:
        folder = root / "short" / name
        shutil.copytree(entry.folder, folder)
        spec = yaml.safe_load((folder / "scenario.yaml").read_text())
        (folder / "scenario.yaml").write_text(yaml.safe_dump(spec | {"duration": duration}))
        entry = registry.parse_entry(folder / "dataset.yaml")
    generate(folder, root / "raw" / name)
    return build(entry, None, raw_dir=root / "raw" / name)


def _crop(ds: Dataset, t_end: float) -> Dataset:
    def cut(stream):
        if stream is None:
            return None
        keep = stream.t <= t_end
        fields = {f: getattr(stream, f) for f in stream.__dataclass_fields__}
        return replace(
            stream,
            **{f: (v[keep] if isinstance(v, np.ndarray) and len(v) == len(keep) else v) for f, v in fields.items()},
        )

    robots = {
        r: replace(
            rs,
            odom=cut(rs.odom),
            scans=cut(rs.scans),
            ground_truth=cut(rs.ground_truth),
            landmarks=cut(rs.landmarks),
            detections=cut(rs.detections),
        )
        for r, rs in ds.robots.items()
    }
    return Dataset(name=ds.name, robots=robots, landmark_map=ds.landmark_map, metadata=ds.metadata)


@pytest.fixture(scope="module")
def sims(tmp_path_factory):
    root = tmp_path_factory.mktemp("posegraph_sims")
    return {
        "landmark_field": _simulated("landmark_field", root),
        "vicon_lab": _simulated("vicon_lab", root, duration=40.0),
    }


def _start(ds: Dataset, robot: str) -> np.ndarray:
    rs = ds.robots[robot]
    return interpolate_poses(rs.ground_truth, rs.odom.t[:1])[0][0]


def _team_ate(ds: Dataset, result) -> tuple[float, np.ndarray]:
    est, ref = [], []
    for r, traj in result.trajectories.items():
        gt, inside = interpolate_poses(ds.robots[r].ground_truth, traj.t)
        est.append(traj.pose[inside])
        ref.append(gt[inside])
    est, ref = np.vstack(est), np.vstack(ref)
    T = fit_se2(est, ref)
    return float(np.sqrt(np.mean(residuals(T, est, ref) ** 2))), T


def _check_merge(ds: Dataset, result, tol_xy: float, tol_th: float) -> None:
    assert [m.robot for m in result.merges] == ["robot2"] and result.merges[0].via == "graph"
    m = result.merges[0]
    e = between(between(_start(ds, "robot1"), _start(ds, "robot2")), m.start_in_common)
    assert np.hypot(e[0], e[1]) < tol_xy and abs(e[2]) < tol_th


@pytest.mark.parametrize("solver", ["batch", "isam2"])
def test_landmark_data_set(sims, solver):
    ds = sims["landmark_field"]
    result = posegraph_method.run(without_ground_truth(ds), {"solver": solver}, seed=1)
    assert result.frame == "common" and set(result.trajectories) == {"robot1", "robot2"}
    for r, traj in result.trajectories.items():
        np.testing.assert_array_equal(traj.t, ds.robots[r].odom.t)
    # robot 1's trajectory starts at the origin of the common frame
    np.testing.assert_allclose(result.trajectories["robot1"].pose[0], 0.0, atol=1e-3)
    _check_merge(ds, result, 0.1, 0.03)  # measured 0.03 m, 0.007 rad
    ate, T = _team_ate(ds, result)
    assert ate < 0.05  # measured 0.020 m
    lm, truth = result.landmarks, ds.landmark_map
    idx = [list(truth.landmark_id).index(i) for i in lm.landmark_id]
    assert len(idx) >= 20
    assert np.sqrt(np.mean(residuals(T, lm.xy, truth.xy[idx]) ** 2)) < 0.05  # measured 0.024 m
    assert set(result.landmark_origin.values()) <= {"robot1", "robot2"}
    assert len(result.landmark_history) == 2  # at the merge and at the end
    assert {"build", "optimize", "merge"} <= set(result.phases)


def test_a_robot_that_never_meets_robot1_is_left_out(sims):
    ds = _crop(sims["landmark_field"], 90.0)  # they meet at ~102 s
    result = posegraph_method.run(without_ground_truth(ds), {}, seed=1)
    assert set(result.trajectories) == {"robot1"} and result.merges == []
    assert any("robot2 never joined robot1's frame" in n for n in result.notes)


@pytest.mark.parametrize("solver", ["batch", "isam2"])
def test_laser_data_set(sims, solver):
    ds = sims["vicon_lab"]
    result = posegraph_method.run(without_ground_truth(ds), {"solver": solver}, seed=1)
    assert set(result.trajectories) == {"robot1", "robot2"}
    _check_merge(ds, result, 0.2, 0.05)  # measured 0.08 m, 0.02 rad
    ate, _ = _team_ate(ds, result)
    assert ate < 0.05  # measured ~0.01 m
    assert {"build", "optimize", "scan_matching", "mapping"} <= set(result.phases)
    assert any(n.startswith("scan matching: sequential") for n in result.notes)
    grid = result.grid_map
    assert grid is not None and grid.resolution == 0.05 and (grid.occupancy == 1).sum() > 300


def test_parameters_are_checked():
    ds = Dataset(name="x", robots={})
    with pytest.raises(ValueError, match="solvr: unknown parameter"):
        posegraph_method.run(ds, {"solvr": "batch"}, seed=1)
    with pytest.raises(ValueError, match="solver: must be one of .* got 'lm'"):
        posegraph_method.run(ds, {"solver": "lm"}, seed=1)


@pytest.mark.parametrize(
    "params, key, problem",
    [
        ({"loop_evry": 2}, "loop_evry", "unknown parameter"),
        ({"relinearize_skip": 2.5}, "relinearize_skip", "must be an integer"),
        ({"grid": "yes"}, "grid", "must be true or false"),
        ({"detection_sigma": [0.1, 0.02]}, "detection_sigma", "must be a list of 3 values"),
        ({"loop_radius": -1}, "loop_radius", "must be >= 0, got -1.0"),
        ({"detection_sigma": [0.1, -0.2, 0.1]}, "detection_sigma", "must be >= 0, got [0.1, -0.2, 0.1]"),
        ({"max_iterations": 0}, "max_iterations", "must be >= 1, got 0"),
        ({"loop_kernel": "tukey"}, "loop_kernel", "must be one of 'none', 'huber', 'cauchy', got 'tukey'"),
    ],
)
def test_bad_params_name_the_key(params, key, problem):
    with pytest.raises(ParamError) as err:
        posegraph_method.parse_params(params)
    assert err.value.key == key and problem in err.value.problem


def _data(scans: bool) -> SimpleNamespace:
    return SimpleNamespace(robots={"robot1": SimpleNamespace(scans=object() if scans else None)})


def test_fields_left_unset_take_the_sensors_defaults():
    p = posegraph_method.parse_params({"merge_dt": 0.2})
    laser, landmarks = p.resolved(_data(scans=True)), p.resolved(_data(scans=False))
    assert (laser.sensor, landmarks.sensor) == ("laser", "landmarks")
    assert laser.keyframe_period == math.inf and landmarks.keyframe_period == 5.0
    assert (laser.relinearize_skip, landmarks.relinearize_skip) == (5, 10)
    assert laser.merge_dt == landmarks.merge_dt == 0.2  # given: the same on either sensor
    forced = posegraph_method.parse_params({"sensor": "landmarks"}).resolved(_data(scans=True))
    assert forced.sensor == "landmarks" and forced.merge_dt == 0.5


def test_the_sensor_defaults_are_the_fields_left_none():
    unset = {f.name for f in fields(PosegraphParams) if f.default is None}
    assert all({f.name for f in fields(d)} == unset for d in SENSOR_DEFAULTS.values())
