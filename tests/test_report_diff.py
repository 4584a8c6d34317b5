"""The CI report diff: a deliberate regression fails it, a rerun passes."""

from __future__ import annotations

import copy
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

from mrslam.datasets import registry
from mrslam.datasets.convert import convert
from mrslam.pipelines import evaluate_stage, run_stage
from mrslam.reports import diff, run_outcome
from mrslam.reports.aggregate import flat_metrics, load_evaluations

METHOD = {"module": "odometry", "params": {"init": "oracle"}}


def metrics_for(tmp: Path, data_root: Path, noise_scale: float, tag: str) -> Path:
    """csail through convert -> run -> evaluate -> metrics.json, with the
    odometry noise of its protocol scaled."""
    entry = registry.load_entry("csail")
    protocol = copy.deepcopy(entry.protocol)
    noise = protocol["odometry"]["noise"]
    for k in ("a1", "a2", "a3", "a4"):
        noise[k] *= noise_scale
    entry = dataclasses.replace(entry, protocol=protocol)
    mcap = convert(entry, data_root, tmp / tag / "csail.mcap")
    evals = []
    for seed in (1, 2):
        run_dir = tmp / tag / f"seed{seed}"
        run_stage.run(mcap, "odometry", METHOD, seed, run_dir)
        out = evaluate_stage.evaluate(mcap, run_dir)
        evaluate_stage.write(out, run_dir / "eval.json")
        evals.append(run_dir / "eval.json")
    path = tmp / tag / "metrics.json"
    path.write_text(json.dumps(flat_metrics(load_evaluations(evals))))
    return path


@pytest.fixture(scope="module")
def baseline(tmp_path_factory, data_root):
    tmp = tmp_path_factory.mktemp("diff")
    return tmp, metrics_for(tmp, data_root, 1.0, "baseline")


def test_unchanged_rerun_passes(baseline, data_root):
    tmp, base = baseline
    ok, table = diff.check(base, metrics_for(tmp, data_root, 1.0, "rerun"))
    assert ok, table
    assert "0 beyond tolerance" in table


def test_noisier_odometry_fails_the_diff_and_names_the_metric(baseline, data_root):
    tmp, base = baseline
    ok, table = diff.check(base, metrics_for(tmp, data_root, 3.0, "noisy"))
    assert not ok
    assert "csail.odometry.team_ape_rmse.mean" in table and "**NO**" in table


def test_timings_move_within_their_loose_ratio():
    rules = diff.load_rules()
    base = {"d.m.time.total_s.mean": 2.0, "d.m.ape_rmse.mean": 1.0}
    ok_changes, _ = diff.compare(base, {"d.m.time.total_s.mean": 5.0, "d.m.ape_rmse.mean": 1.0}, rules)
    assert all(c.ok for c in ok_changes)
    bad, _ = diff.compare(base, {"d.m.time.total_s.mean": 20.0, "d.m.ape_rmse.mean": 1.0}, rules)
    assert not all(c.ok for c in bad)


def test_compile_time_is_not_compared_and_tiny_phases_are_noise():
    base = {"d.m.time.jit_compile_s.mean": 0.1, "d.m.time.update_s.mean": 0.02}
    changes, _ = diff.compare(base, {"d.m.time.jit_compile_s.mean": 9.0, "d.m.time.update_s.mean": 0.09})
    assert all(c.ok for c in changes)


def test_a_phase_moving_by_under_a_second_is_noise_and_more_is_compared_by_ratio():
    # seen on one idle machine two hours apart: Howard's map export on csail 0.71 s, then 0.15 s
    base = {"d.m.time.map_export_s.mean": 0.715, "d.m.time.scan_matching_s.mean": 8.0}
    changes, _ = diff.compare(base, {"d.m.time.map_export_s.mean": 0.149, "d.m.time.scan_matching_s.mean": 1.5})
    assert [c.ok for c in changes] == [True, False]
    memory = {"d.m.memory.peak_rss_mb.mean": 300.0}
    assert all(c.ok for c in diff.compare(memory, {"d.m.memory.peak_rss_mb.mean": 340.0})[0])
    assert not all(c.ok for c in diff.compare(memory, {"d.m.memory.peak_rss_mb.mean": 700.0})[0])


def test_only_failures_are_listed_unless_verbose_and_the_summary_closes_the_table():
    changes, new = diff.compare(
        {"d.m.ape_rmse.mean": 1.0, "d.m.rpe_1m.mean": 0.1}, {"d.m.ape_rmse.mean": 2.0, "d.m.rpe_1m.mean": 0.1001}
    )
    short = diff.markdown(changes, new)
    assert "d.m.ape_rmse.mean" in short and "d.m.rpe_1m.mean" not in short
    assert short.rstrip().splitlines()[-1].startswith("Report diff: 1 beyond tolerance, 1 within")
    assert "d.m.rpe_1m.mean" in diff.markdown(changes, new, verbose=True)


def test_missing_or_broken_metrics_file_is_named(tmp_path):
    good = tmp_path / "good.json"
    good.write_text("{}")
    with pytest.raises(diff.ReportInputError, match="nothere.json: fresh metrics"):
        diff.check(good, tmp_path / "nothere.json")
    broken = tmp_path / "broken.json"
    broken.write_text('{"a": 1,\n')
    with pytest.raises(diff.ReportInputError, match="broken.json: line 2"):
        diff.check(good, broken)


def test_a_metric_that_disappears_fails_and_a_new_one_is_listed():
    changes, new = diff.compare({"d.m.ape_rmse.mean": 1.0}, {"d.m.rpe_1m.mean": 0.1})
    assert [c.rule for c in changes] == ["missing"] and not changes[0].ok
    assert new == ["d.m.rpe_1m.mean"]


def test_cli_exits_non_zero_on_regression(tmp_path):
    base = tmp_path / "base.json"
    fresh = tmp_path / "fresh.json"
    base.write_text(json.dumps({"d.m.team_ape_rmse.mean": 1.0}))
    fresh.write_text(json.dumps({"d.m.team_ape_rmse.mean": 1.5}))
    cmd = [sys.executable, "-m", "mrslam.pipelines.cli", "diff", "--baseline", str(base), str(fresh)]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode == 1 and "| d.m.team_ape_rmse.mean | 1 | 1.5 |" in out.stdout
    fresh.write_text(json.dumps({"d.m.team_ape_rmse.mean": 1.0}))
    assert subprocess.run(cmd, capture_output=True).returncode == 0


def test_a_changed_claim_verdict_fails_the_diff_with_its_own_line(tmp_path):
    base = {
        "claims.c1.verdict": "reproduced",
        "claims.c1.d1.verdict": "reproduced",
        "claims.c2.verdict": "not evaluated",
        "d.m.ape_rmse.mean": 0.1,
    }
    fresh = base | {"claims.c1.verdict": "inconclusive", "claims.c1.d1.verdict": "contradicted"}
    (tmp_path / "b.json").write_text(json.dumps(base))
    (tmp_path / "f.json").write_text(json.dumps(fresh))
    ok, table = diff.check(tmp_path / "b.json", tmp_path / "f.json")
    assert not ok
    assert "Verdict changed: claim c1 (overall): reproduced -> inconclusive" in table.splitlines()
    assert "Verdict changed: claim c1 on d1: reproduced -> contradicted" in table.splitlines()
    assert "c2" not in table
    (tmp_path / "f.json").write_text(json.dumps(base))
    assert diff.check(tmp_path / "b.json", tmp_path / "f.json")[0]


def test_the_diff_says_which_methods_and_verdicts_it_guards():
    base = {
        "claims.c1.verdict": "reproduced",
        "d1.hybrid.ape_rmse.mean": 0.1,
        "d1.howard.ape_rmse.mean": 0.2,
        "d1.compare.hybrid_vs_howard.ape_rmse.p_value": 0.5,
        "d2.ukf.ape_rmse.mean": 0.3,
        "claims.c1.d1.verdict": "reproduced",
    }
    assert diff.coverage(base) == (
        "Compared 6 baseline keys; methods per dataset: d1: howard, hybrid; d2: ukf; "
        "2 claim verdicts (overall and per dataset)"
    )


def test_a_timing_verdict_may_move_to_inconclusive_but_never_flip():
    """Even CPU time moves with the machine (one CI run put a timing claim's
    3-seed interval across its rule): a timing verdict moving to or from
    inconclusive is reported without failing; reproduced against
    contradicted fails, and deterministic claims fail on any change."""
    from mrslam.reports.claims import verdict_keys

    records = [
        {
            "id": "fast",
            "machine_dependent": True,
            "overall": {"verdict": "reproduced"},
            "datasets": [{"dataset": "d1", "verdict": "reproduced"}],
        },
        {
            "id": "exact",
            "machine_dependent": False,
            "overall": {"verdict": "reproduced"},
            "datasets": [{"dataset": "d1", "verdict": "reproduced"}],
        },
    ]
    keys = verdict_keys(records)
    assert keys["claims.fast.machine_dependent"] == "yes" and keys["claims.exact.machine_dependent"] == "no"
    moved = keys | {"claims.fast.d1.verdict": "inconclusive", "claims.fast.verdict": "inconclusive"}
    changes, _ = diff.compare(keys, moved)
    assert len(changes) == 2 and all(c.ok for c in changes)
    table = diff.markdown(changes, [])
    assert (
        "Timing verdict moved (machine-dependent, not failing): claim fast on d1: reproduced -> inconclusive"
        in table.splitlines()
    )
    flipped = keys | {"claims.fast.d1.verdict": "contradicted"}
    assert [c.key for c in diff.compare(keys, flipped)[0] if not c.ok] == ["claims.fast.d1.verdict"]
    exact = keys | {"claims.exact.d1.verdict": "inconclusive"}
    assert [c.key for c in diff.compare(keys, exact)[0] if not c.ok] == ["claims.exact.d1.verdict"]
    assert not diff.compare(keys, {k: v for k, v in keys.items() if k != "claims.fast.verdict"})[0][0].ok
    # The Slurm test compares its run with the local one by the same rule.
    assert diff.tolerated_verdict_move("claims.fast.d1.verdict", "inconclusive", "reproduced", keys)
    assert not diff.tolerated_verdict_move("claims.fast.d1.verdict", "contradicted", "reproduced", keys)
    assert not diff.tolerated_verdict_move("claims.exact.d1.verdict", "inconclusive", "reproduced", keys)
    slurm_test = (Path(__file__).parent / "cluster" / "slurm_test.sh").read_text()
    assert "tolerated_verdict_move(key, a, b, local_all)" in slurm_test


def test_the_claims_of_the_repository_know_which_are_timing():
    from mrslam.reports.claims import load_claims, machine_dependent

    timing = {c["id"] for c in load_claims() if machine_dependent(c)}
    assert "howard_integration_time" in timing and "hybrid_trajectory_error_vs_howard" not in timing


def test_a_failure_count_that_changes_fails_the_diff():
    from mrslam.reports.claims import verdict_keys

    row = {
        "dataset": "d1",
        "verdict": "reproduced",
        "outcomes": {"a": {"runs": 3} | {k: {"n": 0} for k in run_outcome.COUNTED}},
        "not_comparable": {"n": 0},
    }
    keys = verdict_keys(
        [{"id": "c", "machine_dependent": False, "overall": {"verdict": "reproduced"}, "datasets": [row]}]
    )
    worse = keys | {"claims.c.d1.a.gross_wrong_merge": 1}
    changes, _ = diff.compare(keys, worse)
    assert [(c.key, c.ok) for c in changes] == [("claims.c.d1.a.gross_wrong_merge", False)]
