"""The metric registry: every metric declared once, and the evaluation, the
report's tables and the diff's tolerances reading it (docs/evaluation.md,
"Evaluation: adding a metric")."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from mrslam.core.streams import GridMap, Poses
from mrslam.evaluation import metric_registry as reg
from mrslam.evaluation import metric_types
from mrslam.evaluation.run_view import RunView
from mrslam.reports import diff, render

from helpers import toy_dataset

BASELINE = Path(__file__).resolve().parents[1] / "reports" / "baseline" / "metrics.json"
STATISTICS = {
    "mean",
    "std",
    "ci95_low",
    "ci95_high",
    "n_seeds",
    "unavailable",
    "mean_difference",
    "ratio_of_means",
    "t_statistic",
    "p_value",
    "n_pairs",
    "not_comparable",
    "missing",
}
NOT_METRICS = {"status", "labels", "robots", "robots_left_out"}
# of a comparison as a whole (`<dataset>.compare.<a>_vs_<b>.<key>`), not of a metric
COMPARISON_KEYS = {"coverage", "unpaired_seeds"}


def shifted(poses: Poses, dx: float) -> Poses:
    xyt = poses.pose.copy()
    xyt[:, 0] += dx
    return Poses(t=poses.t.copy(), pose=xyt)


def view(ground_truth: bool = True, frame: str = "common", merges=(), **info) -> RunView:
    ds = toy_dataset(robots=2)
    est = {r: shifted(rs.ground_truth, 0.1) for r, rs in ds.robots.items()}
    if not ground_truth:
        ds.robots = {r: dataclasses.replace(rs, ground_truth=None) for r, rs in ds.robots.items()}
    record = {
        "frame": frame,
        "merges": list(merges),
        "timing": {"total_s": 2.0, "jit_compile_s": 0.5, "integration_s": 0.25, "update_s": 1.0},
        "cpu_timing": {"total_s": 3.0, "integration_s": 0.5},
        "memory": {"peak_rss_mb": 100.0},
    } | info
    return RunView(info=record, dataset=ds, estimate=est)


def test_names_are_unique_and_kinds_known():
    names = [m.name for m in reg.METRICS]
    assert len(names) == len(set(names))
    assert {m.kind for m in reg.METRICS} <= set(metric_types.KINDS)
    assert all(m.label is None or m.unit is not None for m in reg.METRICS)


def test_every_metric_of_the_committed_baseline_is_declared():
    """A key the evaluation writes and the registry does not know would get
    the default tolerance and no column without anyone deciding so."""
    keys = json.loads(BASELINE.read_text())
    unknown = set()
    for key in keys:
        parts = key.split(".")
        if parts[0] == "claims" or parts[-1] in NOT_METRICS and len(parts) == 3:
            continue
        if parts[1] == "compare" and len(parts) == 4 and parts[-1] in COMPARISON_KEYS:
            continue
        start = 3 if parts[1] == "compare" else 2
        assert parts[-1] in STATISTICS, key
        if reg.lookup(".".join(parts[start:-1])) is None:
            unknown.add(".".join(parts[start:-1]))
    assert unknown == set()


def test_a_run_without_ground_truth_says_why_and_leaves_out_what_does_not_apply():
    metrics, unavailable = reg.evaluate(view(ground_truth=False))
    for name in ("ape_rmse", "team_ape_rmse", "rpe_1m", "rpe_10f"):
        assert metrics[name] is None and unavailable[name] == "toy has no ground truth"
    assert not any(k.startswith(("landmark", "map_", "merge_", "ape_rmse.")) for k in metrics)
    assert metrics["time.total_s"] == 2.0 and metrics["time.update_s"] == 1.0
    assert metrics["cpu_time.integration_whole_s"] == 0.5 and metrics["robots.evaluated"] == 0


def test_trajectory_metrics_and_the_team_in_one_frame():
    metrics, unavailable = reg.evaluate(view())
    assert metrics["ape_rmse.robot1"] == pytest.approx(0.0, abs=1e-9)  # a shift is aligned away
    assert metrics["team_ape_rmse"] == pytest.approx(0.0, abs=1e-9)
    assert set(metrics) >= {"team_ape_rmse.robot1", "team_ape_rmse.robot2", "rpe_10f"}
    assert unavailable["cpu_time.integration_whole_per_merge_s"].startswith("the run made no merge")
    separate, why = reg.evaluate(view(frame="separate"))
    assert separate["team_ape_rmse"] is None and "each is in its own frame" in why["team_ape_rmse"]


def test_each_timed_phase_once_and_per_merge_over_estimated_merges():
    merge = {"robot": "robot2", "into": "robot1", "t": 1.0, "via": "map_merge", "transform": [0.0, 0.0, 0.0]}
    metrics, _ = reg.evaluate(
        view(
            merges=[merge, merge | {"via": "oracle"}],
            deferred={"fusion": "integration"},
            timing={"total_s": 2.0, "jit_compile_s": 0.5, "integration_s": 0.25, "fusion_s": 0.5},
        )
    )
    assert metrics["time.integration_whole_s"] == 0.75
    assert metrics["time.integration_whole_per_merge_s"] == 0.75  # the oracle merge is not counted
    timing = [k for k in metrics if k.startswith("time.")]
    assert len(timing) == len(set(timing)) and "time.fusion_s" in timing


def test_adding_a_metric_is_one_declaration(monkeypatch):
    slip = reg.Metric(
        "wheel_slip",
        "trajectory",
        "m",
        "how far the wheels slipped",
        lambda v: 0.125,
        needs=(reg.GROUND_TRUTH,),
        tolerance=metric_types.Tolerance(abs=0.1, rel=0.0),
    )
    monkeypatch.setattr(reg, "METRICS", reg.METRICS + (slip,))
    assert reg.evaluate(view())[0]["wheel_slip"] == 0.125
    assert reg.evaluate(view(ground_truth=False))[1]["wheel_slip"] == "toy has no ground truth"
    ok, _ = diff.compare({"d.m.wheel_slip.mean": 0.1}, {"d.m.wheel_slip.mean": 0.19})
    assert all(c.ok for c in ok)
    moved, _ = diff.compare({"d.m.wheel_slip.mean": 0.1}, {"d.m.wheel_slip.mean": 0.21})
    assert not any(c.ok for c in moved)


def test_the_report_table_and_the_flags_come_from_the_registry():
    assert [h for _, h in render.TABLE_METRICS][:2] == ["team APE [m]", "APE per robot [m]"]
    assert {name for name, _ in render.TABLE_METRICS} == {m.name for m in reg.METRICS if m.label}
    flat = {
        "d.m.ape_rmse.mean": 0.5,
        "d.m.ape_rmse.n_seeds": 1,
        "d.m.robots": "2/3",
        "d.m.time.total_s.mean": 1.0,
        "d.m.time.total_s.n_seeds": 1,
    }
    assert render.cell(flat, "d.m", "ape_rmse").endswith("(robots 2/3)")
    assert "robots" not in render.cell(flat, "d.m", "time.total_s")


def test_volatile_metrics_are_the_timing_and_memory_ones():
    assert reg.lookup("time.map_update_s").volatile and reg.lookup("memory.peak_rss_mb").volatile
    assert not reg.lookup("ape_rmse.robot3").volatile
    assert reg.lookup("no_such_metric") is None
    rules = diff.load_rules()
    assert diff._rule_for("d.compare.a_vs_b.time.total_s.p_value", rules)["ignore"]
    assert diff._rule_for("d.compare.a_vs_b.ape_rmse.p_value", rules) == {"pattern": "*.p_value", "abs": 0.25}
    assert np.isclose(diff._rule_for("d.m.time.x_s.mean", rules)["ratio"], 4.0)


def test_claims_name_declared_metrics_only(tmp_path):
    from mrslam.reports import claims

    assert claims.load_claims()  # the committed ones do
    text = claims.CLAIMS_PATH.read_text().replace("howard.team_ape_rmse", "howard.team_ape_rsme", 1)
    broken = tmp_path / "claims.yaml"
    broken.write_text(text)
    with pytest.raises(ValueError, match=r"'howard\.team_ape_rsme' names no metric"):
        claims.load_claims(broken)


def _with_estimate(v: RunView, robot: str, poses: Poses) -> RunView:
    return RunView(info=v.info, dataset=v.dataset, estimate=v.estimate | {robot: poses})


@pytest.mark.parametrize(
    "damage, reason",
    [
        (lambda p: Poses(t=p.t[:1] + 1e6, pose=p.pose[:1]), "no estimate timestamps within"),
        (lambda p: Poses(t=p.t[:1], pose=p.pose[:1]), "fewer than 2 associated poses"),
        (lambda p: Poses(t=p.t, pose=np.where(np.arange(len(p.t))[:, None] == 3, np.nan, p.pose)), "not finite"),
        (lambda p: Poses(t=p.t[:0], pose=p.pose[:0]), "the estimate has no poses"),
    ],
)
def test_a_trajectory_that_cannot_be_evaluated_makes_its_metrics_unavailable_with_the_reason(damage, reason):
    v = view()
    v = _with_estimate(v, "robot2", damage(v.estimate["robot2"]))
    metrics, unavailable = reg.evaluate(v)
    for key in ("team_ape_rmse", "ape_rmse.robot2"):
        assert metrics[key] is None and reason in unavailable[key], (key, unavailable.get(key))
    assert metrics["ape_rmse.robot1"] == pytest.approx(0.0, abs=1e-9)  # the other robot still counts


def test_map_metrics_of_a_run_with_a_robot_that_cannot_be_evaluated_are_unavailable_not_a_crash():
    v = view()
    grid = GridMap(occupancy=np.zeros((20, 20), np.int8), origin=(0.0, 0.0), resolution=0.5)
    v = RunView(
        info=v.info,
        dataset=dataclasses.replace(v.dataset, grid_map=grid),
        estimate=v.estimate | {"robot2": Poses(t=v.estimate["robot2"].t[:1], pose=v.estimate["robot2"].pose[:1])},
        grid=grid,
    )
    metrics, unavailable = reg.evaluate(v)
    assert metrics["map_precision"] is None and "robot2: fewer than 2 associated poses" in unavailable["map_precision"]
