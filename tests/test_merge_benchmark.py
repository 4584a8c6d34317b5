"""The merge-decision benchmark runs from its command line and classes its
decisions: on vicon_lab (maps that merge cleanly) every accepted attempt
is a correct merge, the pair is merged by both policies, and the table
prints every part (decision matrix, ROC over the acceptance threshold,
both policies, the whole method). And, on small synthetic records, the
whole-method table's reading of them: robots left out split into
mergeable and never-overlapped, merge latencies, runs without decision
records; its source lists and seed ranges."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from mrslam.datasets.simulator.scenario import build_scenario
from mrslam.datasets.simulator.world import build_world
from mrslam.datasets.simulator.worldgen import generate_world

from helpers.merge_bench import load_merge_bench

BENCH = Path(__file__).resolve().parent / "benchmarks" / "bench_merge_decisions.py"


@pytest.mark.slow
def test_the_benchmark_classes_vicon_lab_decisions(tmp_path):
    out = tmp_path / "md.jsonl"
    run = subprocess.run(
        [sys.executable, str(BENCH), "run", "--sources", "vicon_lab", "--seeds", "1", "--jobs", "1", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    recs = [json.loads(line) for line in out.read_text().splitlines()]
    attempts = [r for r in recs if r["kind"] == "attempt"]
    hybrid = {r["policy"]: r for r in recs if r["kind"] == "hybrid"}
    assert len(attempts) >= 5 and set(hybrid) == {"default", "literal"}
    accepted = [r for r in attempts if r["success_low"] and r["verdict_acceptance"] >= 0.9]
    assert accepted and all(r["trans_err"] <= 0.3 and r["rot_err"] <= 0.0524 for r in accepted)
    for policy in ("default", "literal"):
        assert [m["robot"] for m in hybrid[policy]["merges"]] == ["robot2"]
        assert hybrid[policy]["merges"][0]["class"] == "correct"
    # the default refuses aliased successes only: never earlier than the first success
    assert hybrid["default"]["merges"][0]["t"] >= hybrid["literal"]["merges"][0]["t"]
    assert all(len(r["hyps"][0]) == 7 for r in attempts if r["hyps"])  # transform, omega, agreeing, walls
    table = subprocess.run(
        [sys.executable, str(BENCH), "table", str(out), "--figure", str(tmp_path / "roc.png")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert table.returncode == 0, table.stderr[-2000:]
    text = table.stdout
    for part in (
        "Single attempts, default verdict",
        "| threshold |",
        "paper-literal (first acceptance)",
        "default (first acceptance neither aliased by wall evidence nor refuted by sightings",
        "wall evidence only (`merge_sightings: false`)",
        "confirmed by a later agreeing attempt",
        "The whole method",
    ):
        assert part in text, part
    assert (tmp_path / "roc.png").stat().st_size > 1000


# ---------------------------------------------------------------- the table's logic, on synthetic records


@pytest.fixture(scope="module")
def bench():
    return load_merge_bench()


@pytest.fixture(scope="module")
def classification():
    return load_merge_bench("merge_classification")


@pytest.fixture(scope="module")
def tables():
    return load_merge_bench("merge_tables")


def _attempt(a, b, t, mergeable, source="office-1", seed=1):
    return {
        "kind": "attempt",
        "source": source,
        "seed": seed,
        "a": a,
        "b": b,
        "t": float(t),
        "truth_sufficient": mergeable,
        "truth_ambiguous": False,
    }


def _merge(robot, into, t, trans_err=0.05):
    return {"robot": robot, "into": into, "t": float(t), "trans_err": trans_err, "rot_err": 0.0} | {
        "supported_trans_err": trans_err,
        "supported_rot_err": 0.0,
    }


def _run(merges, team=("robot1", "robot2", "robot3"), policy="default", source="office-1", seed=1):
    joined = {n for m in merges for n in (m["robot"], m["into"])}
    return {
        "kind": "hybrid",
        "source": source,
        "seed": seed,
        "policy": policy,
        "frame": "common" if merges else "per_robot",
        "robots": len(team),
        "team": list(team),
        "in_result": sorted(joined) if merges else list(team),
        "merges": merges,
    }


def test_a_robot_left_out_is_mergeable_when_a_pair_of_it_had_a_mergeable_attempt(classification):
    attempts = [
        _attempt("robot1", "robot2", 10, False),
        _attempt("robot1", "robot2", 20, True),
        _attempt("robot1", "robot3", 20, False),
        _attempt("robot2", "robot3", 30, True),  # robot3 overlapped robot2, the method never merged it
    ]
    o = classification.read_run(_run([_merge("robot2", "robot1", 30)]), attempts)
    assert o.decided and o.joint == ("robot1", "robot2")
    assert o.mergeable_left_out == ("robot3",) and o.never_overlapped == ()
    assert o.every_mergeable_merged is False
    assert (o.pairs_mergeable, o.pairs_found) == (2, 1)


def test_a_robot_that_never_overlapped_anyone_mergeably_is_counted_apart(classification):
    attempts = [_attempt("robot1", "robot2", 20, True), _attempt("robot1", "robot3", 20, False)]
    o = classification.read_run(_run([_merge("robot2", "robot1", 30)]), attempts)
    assert o.mergeable_left_out == () and o.never_overlapped == ("robot3",)
    assert o.every_mergeable_merged is True


def test_with_no_merge_at_all_one_robot_is_the_frame_the_others_failed_to_join(classification):
    team = ("robot1", "robot2")
    mergeable = classification.read_run(_run([], team), [_attempt("robot1", "robot2", 40, True)])
    assert mergeable.left_out == ("robot2",) and mergeable.mergeable_left_out == ("robot2",)
    never = classification.read_run(_run([], team), [_attempt("robot1", "robot2", 40, False)])
    assert never.left_out == ("robot2",) and never.never_overlapped == ("robot2",)
    assert never.every_mergeable_merged is True


def test_latency_runs_from_the_first_mergeable_attempt_of_the_pair_to_the_merge(classification):
    attempts = [_attempt("robot1", "robot2", t, t >= 20) for t in (10, 20, 30, 40)]
    attempts += [_attempt("robot1", "robot3", t, False) for t in (10, 20, 30, 40, 50, 60)]
    attempts += [_attempt("robot2", "robot3", t, t >= 50) for t in (10, 20, 30, 40, 50, 60)]
    merges = [
        _merge("robot2", "robot1", 40.0004),
        _merge("robot3", "robot1", 60),
    ]  # robot3: via robot2, in the joint filter
    o = classification.read_run(_run(merges), attempts)
    assert o.latencies[0].attempts == 3 and o.latencies[0].seconds == pytest.approx(20.0, abs=1e-3)
    assert o.latencies[1].attempts == 2 and o.latencies[1].seconds == pytest.approx(10.0)
    early = classification.read_run(_run([_merge("robot2", "robot1", 10)]), attempts)
    assert early.latencies[0] == classification.Latency(None, None)  # before any mergeable attempt


def test_a_gross_wrong_merge_does_not_count_as_finding_the_pair(classification):
    o = classification.read_run(
        _run([_merge("robot2", "robot1", 30, trans_err=5.0)], ("robot1", "robot2")),
        [_attempt("robot1", "robot2", 20, True)],
    )
    assert (o.pairs_mergeable, o.pairs_found) == (1, 0) and o.mergeable_left_out == ()


def test_the_table_says_which_runs_have_no_decision_records(tables, capsys):
    attempts = [_attempt("robot1", "robot2", 20, True), _attempt("robot1", "robot2", 30, True)]
    runs = [
        _run([_merge("robot2", "robot1", 30)], ("robot1", "robot2")),
        _run([_merge("robot2", "robot1", 30)], ("robot1", "robot2"), policy="literal"),
        _run([], ("robot1", "robot2"), source="warehouse-2"),  # its decisions were never recorded
    ]
    tables._run_table(runs, attempts, {("office-1", 1)})
    text = capsys.readouterr().out
    assert "No decision records in this file for warehouse-2 seed 1" in text
    assert "| default | warehouse-2 | 1 | none | no decision records | not split: robot2 left out |" in text
    assert "| default | office-1 | 1 | robot2 into robot1 at 30 s, correct, 2 / 10 s | - | - |" in text
    row = next(line for line in text.splitlines() if line.startswith("| default | **all** | 2 |"))
    assert row.endswith("| 1 | 0 | 0 | 1/1 (100%) | 1 |")  # left out 1; mergeable 0, never 0 (undecided)
    assert "- default, whole method, 1 runs: recall of mergeable pairs 1/1 = 1.000 (met)" in text
    assert "median latency 2 attempts (met)" in text and "gross wrong merges 0 (met)" in text
    assert "1/1 (100%) of those with a mergeable pair" in text


def test_goals_line_judges_each_of_the_issues_figures(classification, tables):
    lat = [classification.Latency(1, 10.0), classification.Latency(4, 30.0), classification.Latency(5, 40.0)]
    line = tables.goals_line("x", 10, 8, lat, 1, (9, 10))
    assert "8/10 = 0.800 (not met)" in line and "median latency 4 attempts (not met)" in line
    assert "9/10 (90%) (met)" in line and "gross wrong merges 1 (not met)" in line
    assert "runs merging" not in tables.goals_line("pairs", 0, 0, [], 0)


def test_the_pair_replay_reports_data_seconds_from_the_first_mergeable_attempt(classification):
    def attempt(t, mergeable, accepted):
        return _attempt("robot1", "robot2", t, mergeable) | {
            "success_low": accepted,
            "verdict_acceptance": 0.95 if accepted else 0.0,
            "best_wall_agreement": 0.9,
            "rival_acceptance": 0.0,
            "best_agreeing": 500,
            "transform": [1.0, 2.0, 0.1],
            "covariance": np.diag([0.01, 0.01, 0.001]).tolist(),
            "truth_transform": [1.0, 2.0, 0.1],
            "trans_err": 0.02,
            "rot_err": 0.001,
        }

    seq = [attempt(10, False, False), attempt(20, True, False), attempt(30, True, True)]
    assert classification.committed_at(seq, classification.PAPER) == ("correct merge", 2, 10.0)
    assert classification.committed(seq, classification.PAPER) == ("correct merge", 2)


def test_the_pair_replay_of_the_evidence_rule_refuses_an_aliased_acceptance(classification):
    def attempt(t, hyps, sight=None):
        return _attempt("robot1", "robot2", t, True) | {
            "success_low": True,
            "verdict_acceptance": 0.95,
            "best_wall_agreement": 0.9,
            "rival_acceptance": 0.0,
            "best_agreeing": 500,
            "transform": hyps[0][:3],
            "covariance": np.diag([0.01, 0.01, 0.001]).tolist(),
            "truth_transform": [1.0, 2.0, 0.1],
            "truth": [1.0, 2.0, 0.1],
            "trans_err": 0.02,
            "rot_err": 0.001,
            "hyps": hyps,
            "sight": sight,
        }

    aliased = [[1.0, 2.0, 0.1, 0.95, 500, 480, 10], [3.4, 2.0, 0.1, 0.94, 480, 450, 12]]
    clear = [[1.0, 2.0, 0.1, 0.95, 520, 500, 10], [6.0, 1.0, 0.5, 0.90, 200, 150, 90]]
    seq = [attempt(10, aliased), attempt(20, clear)]
    assert classification.committed_at(seq, classification.PAPER) == ("correct merge", 1, 0.0)
    assert classification.committed_at(seq, classification.DEFAULT) == ("correct merge", 2, 10.0)
    with pytest.raises(SystemExit, match="recorded before attempts kept their hypotheses"):
        classification.committed_at([{k: v for k, v in seq[0].items() if k != "hyps"}], classification.DEFAULT)
    # the sighting check: a clear success whose placement predicted 8 sightings that never came, then one
    # that predicted none; wall evidence alone takes the first
    seq = [attempt(10, clear, sight=[8, 8, 0]), attempt(20, clear, sight=[0, 0, 0])]
    assert classification.committed_at(seq, classification.DEFAULT) == ("correct merge", 2, 10.0)
    walls = replace(classification.DEFAULT, sightings=False)
    assert classification.committed_at(seq, walls) == ("correct merge", 1, 0.0)
    with pytest.raises(SystemExit, match="recorded before attempts kept their sightings"):
        classification.committed_at([{k: v for k, v in seq[0].items() if k != "sight"}], classification.DEFAULT)


def test_sources_take_ranges_and_the_two_seed_groups(bench):
    assert set(bench.TUNING_SEEDS).isdisjoint(bench.HELD_OUT_SEEDS)
    assert bench.expand_sources("office-1..3,vicon_lab,office-2", False) == [
        "office-1",
        "office-2",
        "office-3",
        "vicon_lab",
    ]
    assert bench.expand_sources("corridor-held_out/poor", False)[:2] == ["corridor-101/poor", "corridor-102/poor"]
    tuning = bench.expand_sources("tuning", False)
    assert len(tuning) == 20 * len(bench.KINDS) and "office_symmetric-20" in tuning and "outdoor_sparse-1" in tuning
    assert "office-4" in bench.expand_sources("all", False)  # the old default set is still there
    for bad in ("castle-1", "office-3..1", "office-x", "office-1/good"):
        with pytest.raises(ValueError, match=re.escape(bad)):
            bench.expand_sources(bad, False)


def test_source_groups_tell_the_seed_ranges_apart(classification):
    assert classification.source_group("office_symmetric-7") == "generated office_symmetric (tuning)"
    assert classification.source_group("office_symmetric-107") == "generated office_symmetric (held out)"
    assert classification.source_group("warehouse-5") == "generated warehouse (tuning; unseen by the current gate)"
    assert classification.source_group("office-1/poor") == "poor filter"
    assert classification.is_held_out("corridor-120") and not classification.is_held_out("corridor-20")


@pytest.mark.parametrize("source", ["outdoor-4", "warehouse-11", "outdoor_sparse-101"])
def test_generated_worlds_start_their_robots_apart(bench, source):
    # worlds whose tours drew one start node for two robots before tours avoided each other's
    kind, _, seed = source.partition("-")
    spec = yaml.safe_load(bench.generated_scenario(kind, int(seed)))
    params = {k: v for k, v in spec["world"].items() if k not in ("generate", "seed")}
    generated = generate_world(kind, int(seed), **params)
    sc = build_scenario(spec, build_world(generated.spec), roadmap=generated.roadmap)
    starts = [r.route.start[:2] for r in sc.robots]
    assert len(set(starts)) == len(starts)
