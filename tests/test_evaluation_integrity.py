"""What enters a statistic is finite or says why not, and the files it
comes from agree with each other (docs/bad-input.md, "Bad input": issue 30's silent
wrong numbers)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from mrslam.core.streams import Poses
from mrslam.datasets import mcap_io
from mrslam.evaluation import metric_registry as reg
from mrslam.evaluation.run_view import RunView
from mrslam.records import run_record as rr
from mrslam.records.errors import FormatError
from mrslam.reports import aggregate, render

from helpers import toy_dataset


def _view(estimate_of=lambda r, p: p) -> RunView:
    ds = toy_dataset(robots=2)
    est = {}
    for r, rs in ds.robots.items():
        xyt = rs.ground_truth.pose.copy()
        xyt[:, 0] += 0.1
        est[r] = estimate_of(r, Poses(t=rs.ground_truth.t.copy(), pose=xyt))
    info = {
        "frame": "common",
        "merges": [],
        "timing": {"total_s": 1.0, "jit_compile_s": 0.0},
        "cpu_timing": {"total_s": 1.0},
        "memory": {"peak_rss_mb": 10.0},
    }
    return RunView(info=info, dataset=ds, estimate=est)


def _far(robot: str):
    def damage(r, p):
        if r != robot:
            return p
        xyt = p.pose.copy()
        xyt[5, 0] = 1e300  # finite, but its square overflows
        return Poses(t=p.t, pose=xyt)

    return damage


@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_an_overflowing_pose_makes_its_metrics_unavailable_never_infinite():
    metrics, unavailable = reg.evaluate(_view(_far("robot2")))
    for key, x in metrics.items():
        assert x is None or np.isfinite(x), key
    assert metrics["team_ape_rmse"] is None and "not a finite number" in unavailable["team_ape_rmse"]
    # the mean over robots is not taken over robot1 alone
    assert metrics["rpe_1m"] is None and "robot2" in unavailable["rpe_1m"], unavailable.get("rpe_1m")
    assert metrics["ape_rmse.robot1"] is not None  # the other robot still counts
    rr.strict_json({"metrics": metrics})  # writable as strict JSON


def test_the_mean_over_robots_is_unavailable_when_no_robot_has_a_value():
    with pytest.raises(reg.Unavailable, match="none of robot1, robot2 has a value"):
        reg._mean_over_robots({"robot1": None, "robot2": None})


def _ev(method="odometry", seed=1, dataset="toy", **metrics) -> dict:
    return {
        "dataset": dataset,
        "method": method,
        "seed": seed,
        "status": "ok",
        "metrics": {"ape_rmse": 0.5} | metrics,
        "unavailable": {},
        "labels": [],
    }


def _write(root: Path, ev: dict, dataset=None, method=None, seed=None) -> Path:
    path = root / "eval" / (dataset or ev["dataset"]) / (method or ev["method"]) / f"seed{seed or ev['seed']}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    return rr.write_evaluation(path, ev)


def test_a_mean_over_fewer_seeds_than_ran_names_the_missing_ones_and_why(tmp_path):
    paths = [_write(tmp_path, _ev(seed=s)) for s in (1, 2)]
    third = _ev(seed=3) | {"metrics": {"ape_rmse": None}, "unavailable": {"ape_rmse": "robot2: not finite"}}
    paths.append(_write(tmp_path, third))
    flat = aggregate.flat_metrics(aggregate.load_evaluations(paths))
    assert flat["toy.odometry.ape_rmse.n_seeds"] == 2
    assert flat["toy.odometry.ape_rmse.missing"] == "seed 3: robot2: not finite"
    assert "missing: seed 3: robot2: not finite" in render.cell(flat, "toy.odometry", "ape_rmse")


def test_a_metric_that_does_not_apply_to_a_seed_is_named_as_such():
    runs = {1: _ev(seed=1, rpe_1m=0.2), 2: _ev(seed=2)}
    assert aggregate.missing_seeds(runs, "rpe_1m") == "seed 2: does not apply to the run"


@pytest.mark.parametrize(
    "where, match",
    [
        ({"method": "howard"}, "records odometry on toy, but it is in the folder of howard on toy"),
        ({"seed": 4}, "records seed 1, but the file is named for seed 4"),
    ],
)
def test_an_evaluation_out_of_its_place_is_refused(tmp_path, where, match):
    good = _write(tmp_path, _ev(seed=2))
    stray = _write(tmp_path, _ev(seed=1), **where)
    with pytest.raises(FormatError, match=match):
        aggregate.load_evaluations([good, stray])


def test_a_duplicated_evaluation_is_refused_not_overwritten(tmp_path):
    first = _write(tmp_path, _ev(seed=1))
    second = rr.write_evaluation(tmp_path / "copy.json", _ev(seed=1))
    with pytest.raises(FormatError, match=r"copy.json: a second evaluation of odometry seed 1 on toy \(the first: "):
        aggregate.load_evaluations([first, second])


def test_a_negative_metric_is_refused(tmp_path):
    path = _write(tmp_path, _ev(ape_rmse=-0.2))
    with pytest.raises(FormatError, match="metric 'ape_rmse' is -0.2: below 0"):
        aggregate.load_evaluations([path])


def test_json_records_are_strict_both_ways(tmp_path):
    with pytest.raises(ValueError, match="key 'metrics.ape_rmse' is not a finite number"):
        rr.write_evaluation(tmp_path / "seed1.json", _ev(ape_rmse=float("inf")))
    path = tmp_path / "seed1.json"
    path.write_text(json.dumps(_ev(ape_rmse=float("nan"))))  # Python's own writer allows it
    with pytest.raises(FormatError, match="seed1.json: not valid JSON: NaN is not JSON"):
        rr.read_evaluation(path)


def _reordered(ds, robot: str, stream: str, order) -> object:
    rs = ds.robots[robot]
    p = getattr(rs, stream)
    fixed = dataclasses.replace(
        p, t=p.t[order], pose=p.pose[order], **({"twist": p.twist[order]} if stream == "odom" else {})
    )
    return dataclasses.replace(ds, robots=ds.robots | {robot: dataclasses.replace(rs, **{stream: fixed})})


@pytest.mark.parametrize("stream", ["ground_truth", "odom"])
@pytest.mark.parametrize(
    "order, what",
    [
        (lambda n: np.r_[0, 2, 1, 3:n], "before message 1's"),
        (lambda n: np.r_[0, 1, 1, 2 : n - 1], "the same as message 1's"),
    ],
)
def test_the_canonical_reader_refuses_stamps_out_of_order(tmp_path, stream, order, what):
    ds = toy_dataset(robots=2)
    n = len(getattr(ds.robots["robot2"], stream).t)
    bad = _reordered(ds, "robot2", stream, order(n))
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", bad)
    topic = {"ground_truth": "ground_truth", "odom": "odom"}[stream]
    with pytest.raises(FormatError, match=rf"toy.mcap: /robot2/{topic}: message 2 has stamp \d+ ns, {what}"):
        mcap_io.read_dataset(path)


def test_observations_of_one_instant_share_a_stamp(tmp_path):
    ds = toy_dataset(robots=2)
    lm = ds.robots["robot1"].landmarks
    same = dataclasses.replace(lm, t=np.full(len(lm.t), lm.t[0]))
    ds = dataclasses.replace(
        ds, robots=ds.robots | {"robot1": dataclasses.replace(ds.robots["robot1"], landmarks=same)}
    )
    back = mcap_io.read_dataset(mcap_io.write_dataset(tmp_path / "toy.mcap", ds))
    t = back.robots["robot1"].landmarks.t
    assert len(t) == len(lm.t) and np.all(t == t[0])


def test_a_realisation_that_is_not_a_number_is_refused(tmp_path):
    ds = dataclasses.replace(toy_dataset(robots=2), metadata={"protocol": "{}", "realisation": "2x"})
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", ds)
    with pytest.raises(FormatError, match="toy.mcap: the 'dataset' metadata names realisation '2x'"):
        mcap_io.read_dataset(path)


def test_evaluate_refuses_a_run_of_another_realisation(tmp_path):
    from mrslam.pipelines import evaluate_stage, run_stage

    ds = toy_dataset(robots=2)
    one = mcap_io.write_dataset(tmp_path / "r1.mcap", ds)
    two = mcap_io.write_dataset(
        tmp_path / "r2.mcap", dataclasses.replace(ds, metadata=ds.metadata | {"realisation": "2"})
    )
    cfg = {"module": "odometry", "params": {"init": "oracle"}}
    run_stage.run(one, "odometry", cfg, 1, tmp_path / "run")
    assert evaluate_stage.evaluate(one, tmp_path / "run")["realisation"] == 1
    with pytest.raises(
        FormatError, match=r"run.json: a run on realisation 1 of toy, but .*r2.mcap holds realisation 2"
    ):
        evaluate_stage.evaluate(two, tmp_path / "run")


def test_a_comparison_with_an_exact_difference_is_strict_json():
    a = {s: _ev(seed=s, landmark_rmse=0.5 + s) for s in (1, 2, 3)}
    b = {s: _ev(method="howard", seed=s, landmark_rmse=0.25 + s) for s in (1, 2, 3)}
    out = aggregate.comparison_keys("toy.compare.odometry_vs_howard", a, b)
    assert out["toy.compare.odometry_vs_howard.landmark_rmse.mean_difference"] == pytest.approx(0.25)
    assert out["toy.compare.odometry_vs_howard.landmark_rmse.t_statistic"] is None  # no spread: t is infinite
    rr.strict_json(out)


def _damaged_stream(ds, robot: str, stream: str, field: str, value) -> object:
    rs = ds.robots[robot]
    p = getattr(rs, stream)
    arr = getattr(p, field).copy()
    arr.flat[3] = value
    return dataclasses.replace(
        ds, robots=ds.robots | {robot: dataclasses.replace(rs, **{stream: dataclasses.replace(p, **{field: arr})})}
    )


@pytest.mark.parametrize(
    "stream, field, value, match",
    [
        ("odom", "pose", np.nan, "/robot2/odom: message 1 has pose.pose.position.x nan, not a finite number"),
        ("ground_truth", "pose", np.inf, "/robot2/ground_truth: message 1 has pose.position.x inf"),
        ("landmarks", "range", np.nan, "/robot2/landmarks: message 3 has range nan"),
        ("scans", "ranges", np.nan, "/robot2/scan: message 0 has range nan at beam 3"),
        ("scans", "ranges", -np.inf, "/robot2/scan: message 0 has range -inf at beam 3"),
    ],
)
def test_the_canonical_reader_refuses_readings_that_are_not_finite(tmp_path, stream, field, value, match):
    bad = _damaged_stream(toy_dataset(robots=2), "robot2", stream, field, value)
    path = mcap_io.write_dataset(tmp_path / "toy.mcap", bad)
    with pytest.raises(FormatError, match=match):
        mcap_io.read_dataset(path)


def test_what_a_source_may_not_measure_stays_nan(tmp_path):
    ds = _damaged_stream(toy_dataset(robots=2), "robot2", "odom", "twist", np.nan)
    ds = _damaged_stream(ds, "robot2", "scans", "ranges", np.inf)  # a beam without return
    back = mcap_io.read_dataset(mcap_io.write_dataset(tmp_path / "toy.mcap", ds))
    assert np.isnan(back.robots["robot2"].odom.twist.flat[3]) and np.isinf(back.robots["robot2"].scans.ranges.flat[3])
