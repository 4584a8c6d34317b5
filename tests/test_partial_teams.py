"""Robots left out of a result are never hidden: the evaluation names the
robots it covers, metrics.json flags a partial team, the report shows it."""

from __future__ import annotations

import pytest

from mrslam.datasets.mcap_io import write_dataset
from mrslam.pipelines import evaluate_stage, run_stage
from mrslam.records.estimates import read_trajectories, write_trajectories
from mrslam.records.run_record import read_evaluation
from mrslam.reports import like_for_like, render
from mrslam.reports.aggregate import flat_metrics
from mrslam.reports.claims import evaluate_on
from mrslam.reports.render import markdown

from helpers import toy_dataset

METHOD = {"module": "odometry", "params": {"init": "oracle"}}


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
        "evaluated": ["robot1", "robot2", "robot3"],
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


# ------------------------------------------------------------- like for like (docs/evaluation.md, "Report and claims")

RATIO = {
    "id": "team",
    "datasets": ["toy"],
    "measure": {"kind": "ratio", "numerator": "full.team_ape_rmse", "denominator": "part.team_ape_rmse"},
    "paper_value": None,
    "decision": {"below": 1.0},
}


def _as(ev, method, seed):
    return ev | {"method": method, "seed": seed}


def test_a_team_ratio_is_taken_over_the_robots_both_results_cover(team_run, tmp_path):
    """One side leaves robot3 out: both sides' team APE is then over robot1
    and robot2 under one shared alignment, so that identical trajectories of
    those two give a ratio of exactly one, where the whole teams' differ."""
    mcap, run_dir = team_run
    full = evaluate_stage.evaluate(mcap, run_dir)
    part = evaluate_stage.evaluate(mcap, _keep(run_dir, ["robot1", "robot2"], tmp_path))
    assert full["metrics"]["team_ape_rmse"] != pytest.approx(part["metrics"]["team_ape_rmse"], rel=1e-6)
    sub = full["metrics"]["team_ape_rmse_of.robot1+robot2"]
    assert sub == pytest.approx(part["metrics"]["team_ape_rmse"], rel=1e-12)
    p = like_for_like.paired(full, part, "team_ape_rmse")
    assert p.robots == ("robot1", "robot2") and p.a == sub and p.b == part["metrics"]["team_ape_rmse"]
    per_seed = {"toy": {m: {s: _as(ev, m, s) for s in (1, 2)} for m, ev in (("full", full), ("part", part))}}
    rec = evaluate_on(RATIO, per_seed, "toy")
    assert rec["measured"] == pytest.approx(1.0, rel=1e-9) and rec["n_seeds"] == 2
    assert rec["coverage"] == {"full": "3/3 in 2 seeds", "part": "2/3 in 2 seeds"}
    assert rec["outcomes"]["part"]["robot_left_out"]["n"] == 2 and rec["outcomes"]["full"]["robot_left_out"]["n"] == 0
    flat = flat_metrics(per_seed, [["full", "part"]])
    assert flat["toy.compare.full_vs_part.team_ape_rmse.ratio_of_means"] == pytest.approx(1.0, rel=1e-9)
    assert flat["toy.compare.full_vs_part.coverage"] == "full 3/3 in 2 seeds; part 2/3 in 2 seeds"
    assert not any(k.startswith("toy.full.team_ape_rmse_of") for k in flat)  # read per seed, not summarised


def test_fewer_than_two_common_robots_is_not_comparable_and_counted(team_run, tmp_path):
    mcap, run_dir = team_run
    full = evaluate_stage.evaluate(mcap, run_dir)
    r12 = evaluate_stage.evaluate(mcap, _keep(run_dir, ["robot1", "robot2"], tmp_path))
    r13 = evaluate_stage.evaluate(mcap, _keep(run_dir, ["robot1", "robot3"], tmp_path))
    p = like_for_like.paired(r12, r13, "team_ape_rmse")
    assert p.a is None and p.robots == ("robot1",) and "fewer than 2 robots in both results" in p.reason
    per_seed = {
        "toy": {
            "full": {s: _as(full, "full", s) for s in (1, 2, 3)},
            "part": {1: _as(r12, "part", 1), 2: _as(r13, "part", 2), 3: _as(r12, "part", 3)},
        }
    }
    # each part against the whole team: comparable over the two it has
    rec = evaluate_on(RATIO, per_seed, "toy")
    assert rec["n_seeds"] == 3 and rec["not_comparable"]["n"] == 0
    per_seed["toy"]["full"][2] = _as(r12, "full", 2)  # now robot1+robot2 against robot1+robot3
    rec = evaluate_on(RATIO, per_seed, "toy")
    assert rec["n_seeds"] == 2 and rec["not_comparable"]["n"] == 1
    assert rec["not_comparable"]["text"].startswith("1 of 3 seeds (2: fewer than 2 robots in both results")
    assert "not comparable: 1 of 3 seeds" in rec["reason"]
    flat = flat_metrics(per_seed, [["full", "part"]])
    assert flat["toy.compare.full_vs_part.team_ape_rmse.n_pairs"] == 2
    assert flat["toy.compare.full_vs_part.team_ape_rmse.not_comparable"].startswith("1 of 3 seeds (2: ")


def test_apes_per_robot_are_averaged_over_the_common_robots(team_run, tmp_path):
    mcap, run_dir = team_run
    full = evaluate_stage.evaluate(mcap, run_dir)
    part = evaluate_stage.evaluate(mcap, _keep(run_dir, ["robot1", "robot3"], tmp_path))
    for metric in ("ape_rmse", "rpe_1m"):
        p = like_for_like.paired(full, part, metric)
        m = full["metrics"]
        assert p.robots == ("robot1", "robot3") and p.b == part["metrics"][metric]
        assert p.a == pytest.approx((m[f"{metric}.robot1"] + m[f"{metric}.robot3"]) / 2)


def test_a_comparison_with_no_comparable_seed_still_says_so(team_run, tmp_path):
    mcap, run_dir = team_run
    r12 = evaluate_stage.evaluate(mcap, _keep(run_dir, ["robot1", "robot2"], tmp_path))
    r13 = evaluate_stage.evaluate(mcap, _keep(run_dir, ["robot1", "robot3"], tmp_path))
    per_seed = {"toy": {"a": {s: _as(r12, "a", s) for s in (1, 2)}, "b": {s: _as(r13, "b", s) for s in (1, 2)}}}
    flat = flat_metrics(per_seed, [["a", "b"]])
    key = "toy.compare.a_vs_b.team_ape_rmse"
    assert flat[f"{key}.n_pairs"] == 0 and flat[f"{key}.not_comparable"].startswith("2 of 2 seeds (1, 2: fewer than 2")
    assert f"{key}.p_value" not in flat
    row = next(r for r in render.comparison_rows(flat, "toy") if r[1] == "team_ape_rmse")
    assert row[2:6] == ("-", "-", "-", "0") and row[6].startswith("2 of 2 seeds")
