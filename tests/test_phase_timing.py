"""Phases timed in process CPU time beside wall time, carved phases that
complete another's work, and the whole of that work in the evaluation."""

from __future__ import annotations

import json
import time

import pytest

from mrslam.algorithms.interface import PhaseTimer
from mrslam.datasets.mcap_io import write_dataset
from mrslam.pipelines import evaluate_stage, run_stage
from mrslam.records.run_record import read_evaluation, read_run_info, write_run_info

from helpers import toy_dataset

METHOD = {"module": "odometry", "params": {"init": "oracle"}}


def _busy(cpu_seconds: float) -> None:
    """Burn this much CPU time, however long a loaded machine makes it take."""
    end = time.process_time() + cpu_seconds
    x = 0
    while time.process_time() < end:
        x += 1


def test_a_busy_phase_uses_about_its_wall_time_in_cpu_and_a_sleeping_one_none():
    timer = PhaseTimer()
    with timer.phase("busy"):
        _busy(0.2)
    with timer.phase("sleep"):
        time.sleep(0.2)
    # one thread uses no more CPU than wall time (a loaded machine makes the wall time longer)
    assert 0.2 <= timer.cpu["busy"] <= timer.totals["busy"] + 0.02
    assert timer.totals["sleep"] >= 0.2 and timer.cpu["sleep"] < 0.02
    assert timer.deferred == {}


def test_carved_phases_come_out_of_the_phases_around_them_in_wall_and_cpu(monkeypatch):
    from mrslam.algorithms import interface

    wall, cpu = [0.0], [0.0]
    monkeypatch.setattr(interface.time, "perf_counter", lambda: wall[0])
    monkeypatch.setattr(interface.time, "process_time", lambda: cpu[0])
    monkeypatch.setattr(interface, "compile_seconds", lambda: 0.0)

    def work(w, c):
        wall[0] += w
        cpu[0] += c

    timer = PhaseTimer()
    with timer.phase("outer"):
        work(2.0, 6.0)
        with timer.phase("deferred_fusion", carve=True, completes="integration"):
            work(5.0, 20.0)
        with timer.phase("plain"):  # an ordinary nested phase stays in the outer one
            work(1.0, 1.5)
    assert timer.totals == {"deferred_fusion": 5.0, "plain": 1.0, "outer": 3.0}
    assert timer.cpu == {"deferred_fusion": 20.0, "plain": 1.5, "outer": 7.5}
    assert timer.deferred == {"deferred_fusion": "integration"}


def test_compilation_comes_off_the_cpu_time_too(monkeypatch):
    from mrslam.algorithms import interface

    clock = [0.0]
    compiled = [0.0]
    monkeypatch.setattr(interface.time, "perf_counter", lambda: clock[0])
    monkeypatch.setattr(interface.time, "process_time", lambda: clock[0])
    monkeypatch.setattr(interface, "compile_seconds", lambda: compiled[0])
    timer = PhaseTimer()
    with timer.phase("work"):
        clock[0] += 3.0
        compiled[0] += 1.0
    assert timer.totals == {"work": 2.0} and timer.cpu == {"work": 2.0}


def test_only_a_carved_phase_completes_another():
    with pytest.raises(ValueError, match="carved"):
        with PhaseTimer().phase("deferred_fusion", completes="integration"):
            pass


@pytest.fixture(scope="module")
def toy_run(tmp_path_factory):
    """An odometry run on a three-robot toy dataset of realisation 3."""
    tmp = tmp_path_factory.mktemp("timing")
    ds = toy_dataset(robots=3)
    ds.metadata["realisation"] = "3"
    mcap = write_dataset(tmp / "toy.mcap", ds)
    info = run_stage.run(mcap, "odometry", METHOD, 1, tmp / "run")
    return mcap, tmp / "run", info


def test_run_json_holds_cpu_timing_deferred_phases_and_the_realisation(toy_run):
    mcap, run_dir, info = toy_run
    assert info == read_run_info(run_dir / "run.json")
    assert set(info["cpu_timing"]) == set(info["timing"]) - {"jit_compile_s"} == {"total_s", "dead_reckoning_s"}
    assert all(v >= 0 for v in info["cpu_timing"].values())
    assert info["deferred"] == {} and info["realisation"] == 3
    out = evaluate_stage.evaluate(mcap, run_dir)
    assert out["realisation"] == 3
    m = out["metrics"]
    assert m["cpu_time.total_s"] == info["cpu_timing"]["total_s"]
    assert m["cpu_time.dead_reckoning_s"] == info["cpu_timing"]["dead_reckoning_s"]
    assert m["time.total_s"] == info["timing"]["total_s"] and "time.jit_compile_s" in m
    assert "cpu_time.jit_compile_s" not in m
    # no integration phase: no whole of it
    assert not any("whole" in k for k in m)


def _rewritten(run_dir, tmp_path, **changes):
    """A copy of the run folder whose run.json has `changes`."""
    copy = tmp_path / "run"
    copy.mkdir()
    for f in run_dir.iterdir():
        (copy / f.name).write_bytes(f.read_bytes())
    info = json.loads((copy / "run.json").read_text())
    write_run_info(copy / "run.json", info | changes)
    return copy


def _timed(info, via):
    return dict(
        timing=info["timing"] | {"integration_s": 0.5, "deferred_fusion_s": 0.25, "map_export_s": 4.0},
        cpu_timing=info["cpu_timing"] | {"integration_s": 1.5, "deferred_fusion_s": 0.5, "map_export_s": 8.0},
        deferred={"deferred_fusion": "integration"},
        merges=[m | {"via": via} for m in info["merges"]],
    )


def test_the_whole_integration_adds_the_phases_that_complete_it_and_is_shared_by_the_merges(toy_run, tmp_path):
    mcap, run_dir, info = toy_run
    assert len(info["merges"]) == 2
    out = evaluate_stage.evaluate(mcap, _rewritten(run_dir, tmp_path, **_timed(info, "map_merging")))
    m = out["metrics"]
    assert m["time.integration_whole_s"] == 0.75 and m["cpu_time.integration_whole_s"] == 2.0
    assert m["time.integration_whole_per_merge_s"] == 0.375 and m["cpu_time.integration_whole_per_merge_s"] == 1.0
    # the parts keep their own metrics
    assert (m["time.integration_s"], m["time.deferred_fusion_s"]) == (0.5, 0.25)
    assert (m["cpu_time.integration_s"], m["cpu_time.deferred_fusion_s"]) == (1.5, 0.5)
    assert "time.map_export_whole_s" not in m and not out["unavailable"]


def test_without_a_merge_of_its_own_the_integration_per_merge_is_unavailable(toy_run, tmp_path):
    mcap, run_dir, info = toy_run
    out = evaluate_stage.evaluate(mcap, _rewritten(run_dir, tmp_path, **_timed(info, "oracle")))
    m, why = out["metrics"], out["unavailable"]
    assert m["time.integration_whole_s"] == 0.75 and m["cpu_time.integration_whole_s"] == 2.0
    for kind in ("time", "cpu_time"):
        name = f"{kind}.integration_whole_per_merge_s"
        assert m[name] is None and "no merge" in why[name]
    evaluate_stage.write(out, tmp_path / "eval.json")
    assert read_evaluation(tmp_path / "eval.json")["unavailable"] == why


def test_an_integration_without_deferred_work_is_its_own_whole(toy_run, tmp_path):
    mcap, run_dir, info = toy_run
    changes = _timed(info, "encounter") | {"deferred": {}}
    m = evaluate_stage.evaluate(mcap, _rewritten(run_dir, tmp_path, **changes))["metrics"]
    assert m["time.integration_whole_s"] == 0.5 and m["cpu_time.integration_whole_s"] == 1.5


def test_a_run_that_could_not_run_keeps_the_realisation_and_defaults_to_1(tmp_path):
    ds = toy_dataset()
    ds.robots["robot2"].ground_truth = None  # no true start pose for the oracle initialisation
    mcap = write_dataset(tmp_path / "toy.mcap", ds)
    info = run_stage.run(mcap, "odometry", METHOD, 1, tmp_path / "run")
    assert info["status"] == "not_applicable" and info["realisation"] == 1
    out = evaluate_stage.evaluate(mcap, tmp_path / "run")
    assert out["status"] == "not_applicable" and out["realisation"] == 1
    legacy = {k: v for k, v in info.items() if k != "realisation"}
    write_run_info(tmp_path / "run" / "run.json", legacy)
    assert evaluate_stage.evaluate(mcap, tmp_path / "run")["realisation"] == 1
