"""Robots left out of a result are never hidden: the evaluation names the
robots it covers, metrics.json flags a partial team, the report shows it."""

from __future__ import annotations

import pytest

from mrslam.datasets.mcap_io import read_trajectories, write_dataset, write_trajectories
from mrslam.datasets.run_record import read_evaluation
from mrslam.pipelines import evaluate_stage, run_stage
from mrslam.reports.aggregate import flat_metrics
from mrslam.reports.render import markdown

from helpers import toy_dataset

METHOD = {"module": "odometry_method", "params": {"init": "oracle"}}


@pytest.fixture(scope="module")
def team_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("team")
    mcap = write_dataset(tmp / "toy.mcap", toy_dataset(robots=3))
    run_stage.run(mcap, "odometry", METHOD, 1, tmp / "run")
    return mcap, tmp / "run"


def _keep(run_dir, robots, tmp_path):
    """A copy of the run whose estimate holds only `robots`."""
    import shutil

    out = tmp_path / f"run_{'_'.join(robots)}"
    shutil.copytree(run_dir, out)
    est, meta = read_trajectories(out / "estimate.mcap")
    write_trajectories(out / "estimate.mcap", {r: est[r] for r in robots}, {r: "common" for r in robots}, meta)
    return out


def test_a_whole_team_is_named_and_not_flagged(team_run, tmp_path):
    mcap, run_dir = team_run
    out = evaluate_stage.evaluate(mcap, run_dir)
    assert out["robots"] == {
        "dataset": ["robot1", "robot2", "robot3"],
        "in_result": ["robot1", "robot2", "robot3"],
        "left_out": [],
        "frame": "common",
    }
    assert out["metrics"]["robots.in_result"] == out["metrics"]["robots.dataset"] == 3
    flat = flat_metrics({"toy": {"odometry": {1: out}}})
    assert "toy.odometry.robots" not in flat and flat["toy.odometry.robots.in_result.mean"] == 3


def test_two_of_three_robots_are_flagged_in_metrics_and_report(team_run, tmp_path):
    mcap, run_dir = team_run
    full = evaluate_stage.evaluate(mcap, run_dir)
    part = evaluate_stage.evaluate(mcap, _keep(run_dir, ["robot1", "robot2"], tmp_path))
    assert part["robots"]["left_out"] == ["robot3"] and part["metrics"]["robots.evaluated"] == 2
    assert part["metrics"]["team_ape_rmse"] is not None  # over the two it has
    evaluate_stage.write(part, tmp_path / "eval.json")
    assert read_evaluation(tmp_path / "eval.json")["robots"]["left_out"] == ["robot3"]
    flat = flat_metrics({"toy": {"odometry": {1: part, 2: full}}})
    assert flat["toy.odometry.robots"] == "2-3/3"
    assert flat["toy.odometry.robots_left_out"] == "robot3 in 1 of 2 seeds (1)"
    md = markdown(flat, [], {}, tmp_path, {})
    row = next(line for line in md.splitlines() if line.startswith("| odometry"))
    assert "left out: robot3 in 1 of 2 seeds (1)" in row and row.count("(robots 2-3/3)") >= 2


def test_one_robot_of_several_has_no_team_error_and_says_why(team_run, tmp_path):
    mcap, run_dir = team_run
    out = evaluate_stage.evaluate(mcap, _keep(run_dir, ["robot1"], tmp_path))
    assert out["metrics"]["team_ape_rmse"] is None
    why = out["unavailable"]["team_ape_rmse"]
    assert "only robot1 of the 3 robots" in why and "left out: robot2, robot3" in why
    flat = flat_metrics({"toy": {"odometry": {1: out}}})
    assert flat["toy.odometry.robots"] == "1/3"
    assert "only robot1 of the 3 robots" in flat["toy.odometry.team_ape_rmse.unavailable"]
