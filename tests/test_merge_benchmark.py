"""The merge-decision benchmark runs from its command line and classes its
decisions: on vicon_lab (maps that merge cleanly) every accepted attempt
is a correct merge, the pair is merged by both policies, and the table
prints every part (decision matrix, ROC over the acceptance threshold,
both policies, the whole method)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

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
    assert hybrid["default"]["merges"][0]["t"] > hybrid["literal"]["merges"][0]["t"]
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
        "default (confirmed by a later agreeing attempt",
        "The whole method",
    ):
        assert part in text, part
    assert (tmp_path / "roc.png").stat().st_size > 1000
