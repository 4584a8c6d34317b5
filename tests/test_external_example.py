"""The worked example of external methods (docs/external.md, "Evaluating your own
SLAM system"): runs of this repository's written in the shapes outside
systems leave (pipelines/external_example.py), imported back as external
methods (pipelines/import_stage.py), evaluate to the runs' own metrics."""

from __future__ import annotations

import math

import pytest

from mrslam.evaluation.metric_registry import METRICS
from mrslam.pipelines import evaluate_stage, run_stage
from mrslam.pipelines.cli import main
from mrslam.pipelines.external_example import write_example
from mrslam.records.errors import DataError
from mrslam.records.run_record import read_run_info

from helpers.tiny_scenario import tiny_mcap

INTERNAL = {
    # a common frame with a map: the slam_toolbox bag's /map and map -> odom
    "posegraph": {"module": "posegraph", "params": {"solver": "batch"}},
    "odometry": {"module": "odometry", "params": {"init": "oracle"}},
    # each robot in its own frame; the filter's poses at its processed scans only, not at every odometry message
    "odometry_local": {"module": "odometry", "params": {"init": "none"}},
    "rbpf": {"module": "rbpf", "params": {"particles": 10}},
}
CASES = [
    ("posegraph", "ros2", "common"),
    ("odometry", "tum", "common"),
    ("odometry_local", "ros2", "per_robot"),
    ("rbpf", "ros2", "per_robot"),
    ("rbpf", "tum", "per_robot"),
]
# what an outside system's trajectories and map give; its merges and
# landmarks are not imported (docs/external.md, "Evaluating your own SLAM system")
IMPORTED_KINDS = ("coverage", "trajectory", "map")
IMPORTED = tuple(m.key for m in METRICS if m.kind in IMPORTED_KINDS)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("example")
    mcap = tiny_mcap(tmp)
    for name, cfg in INTERNAL.items():
        run_stage.run(mcap, name, cfg, 1, tmp / "runs" / name)
    return mcap, tmp


def _evaluate(mcap, run_dir):
    out = evaluate_stage.evaluate(mcap, run_dir)
    return {k: v for k, v in out["metrics"].items() if k.startswith(IMPORTED)}, out["unavailable"]


@pytest.mark.parametrize("method, fmt, frame", CASES)
def test_imported_results_evaluate_to_the_runs_own_metrics(runs, method, fmt, frame):
    mcap, tmp = runs
    folder = write_example(mcap, tmp / "runs" / method, tmp / "external" / f"{method}_{fmt}", fmt)
    cfg = {"external": {"path": str(folder), "format": fmt, "frame": frame}}
    info = run_stage.run(mcap, f"{method}_{fmt}", cfg, 1, tmp / "imported" / f"{method}_{fmt}")
    assert info["labels"] == ["external"] and info["frame"] == frame
    assert info["external"]["files"] and all(len(f["sha256"]) == 64 for f in info["external"]["files"])
    own, own_why = _evaluate(mcap, tmp / "runs" / method)
    imported, why = _evaluate(mcap, tmp / "imported" / f"{method}_{fmt}")
    assert set(imported) == set(own)
    for key, value in own.items():
        if value is None:
            assert imported[key] is None and why[key] == own_why[key], key
        else:
            assert math.isclose(imported[key], value, rel_tol=1e-6, abs_tol=1e-6), (key, imported[key], value)
    assert (own.get("team_ape_rmse") is not None) == (frame == "common")
    if method == "posegraph":
        assert own["map_precision"] is not None  # the map came through the bag
    # not timed here, and the evaluation says so
    assert why["time.total_s"].startswith("not timed here")


def test_a_run_not_applicable_stays_not_applicable(runs, tmp_path):
    mcap, tmp = runs
    folder = tmp_path / "ext"
    folder.mkdir()
    (folder / "not_applicable.txt").write_text("needs a camera\n")
    info = run_stage.run(mcap, "mine", {"external": {"path": str(folder)}}, 1, tmp_path / "run")
    assert info == read_run_info(tmp_path / "run" / "run.json")
    assert (info["status"], info["reason"]) == ("not_applicable", "needs a camera")


def test_missing_results_are_one_line_naming_the_folder_and_nothing_is_marked_done(runs, tmp_path, capsys):
    mcap, _ = runs
    missing = tmp_path / "nothing" / "here"
    with pytest.raises(DataError, match=str(missing)):
        run_stage.run(mcap, "mine", {"external": {"path": str(missing), "format": "tum"}}, 1, tmp_path / "run")
    assert not (tmp_path / "run" / "run.json").exists()
    code = main(
        ["evaluate", "--mcap", str(mcap), "--external", str(missing), "--format", "tum"]
        + ["--run-dir", str(tmp_path / "run2"), "--out", str(tmp_path / "e.json")]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1 and str(missing) in err[0], err
    assert not (tmp_path / "e.json").exists()


def test_evaluate_external_from_the_command_line(runs, tmp_path):
    mcap, tmp = runs
    folder = write_example(mcap, tmp / "runs" / "odometry", tmp_path / "tum", "tum")
    out = tmp_path / "eval.json"
    argv = ["evaluate", "--mcap", str(mcap), "--external", str(folder), "--format", "tum", "--frame", "common"]
    assert main(argv + ["--run-dir", str(tmp_path / "run"), "--out", str(out)]) == 0
    own, _ = _evaluate(mcap, tmp / "runs" / "odometry")
    from mrslam.records.run_record import read_evaluation

    got = read_evaluation(out)
    assert got["method"] == "external" and got["labels"] == ["external"]
    assert math.isclose(got["metrics"]["team_ape_rmse"], own["team_ape_rmse"], rel_tol=1e-6)
