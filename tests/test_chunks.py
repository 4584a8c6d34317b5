"""Chunks of seeds in one job (pipelines/chunk.py): the same per-seed
outputs as one job per seed, a failing seed ends the chunk with one line,
and the progress lines and end table of a run (pipelines/progress.py)."""

from __future__ import annotations

import io
import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrslam.pipelines import cli
from mrslam.pipelines.chunk import chunk_label, run_each, seed_chunks
from mrslam.pipelines.progress import Progress, stage_of

RBPF = json.dumps({"module": "rbpf", "params": {"particles": 3}})
REPO = Path(__file__).resolve().parents[1]
TIMING = ("time.", "cpu_time.", "memory.")


def test_seed_chunks_cover_every_run_and_adding_claim_seeds_keeps_the_earlier_chunks():
    chunks = seed_chunks([1, 2, 3, 4, 5], range(1, 13), 5)
    assert chunks == [(1, 2, 3, 4, 5), (6, 7, 8, 9, 10), (11, 12)]
    assert seed_chunks([1, 2, 3, 4, 5], range(1, 21), 5)[:2] == chunks[:2]
    # a run has either the seeds or the seeds and the claim seeds: whole chunks either way
    assert sorted(s for c in chunks[:1] for s in c) == [1, 2, 3, 4, 5]
    assert sorted(s for c in chunks for s in c) == list(range(1, 13))
    assert len({chunk_label(c) for c in seed_chunks([3, 1, 2], [9, 4, 2], 2)}) == 3
    assert seed_chunks([2, 1], [], 1) == [(1,), (2,)]
    with pytest.raises(ValueError, match="chunk size"):
        seed_chunks([1], [], 0)


@pytest.fixture(scope="module")
def mcaps(tmp_path_factory):
    """vicon_lab's data realisations 1 and 2."""
    tmp = tmp_path_factory.mktemp("chunks")
    out = []
    for k in (1, 2):
        raw, mcap = tmp / f"raw{k}", tmp / f"r{k}.mcap"
        assert cli.main(["simulate", "--dataset", "vicon_lab", "--realisation", str(k), "--out", str(raw)]) == 0
        assert (
            cli.main(
                ["convert", "--dataset", "vicon_lab", "--realisation", str(k), "--raw", str(raw), "--out", str(mcap)]
            )
            == 0
        )
        out.append(mcap)
    return out


def _cli(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mrslam.pipelines.cli", *argv],
        capture_output=True,
        text=True,
        cwd=REPO,
        env=os.environ | {"NUMBA_NUM_THREADS": "1"},
    )


def _same_run(a: Path, b: Path) -> None:
    assert (a / "estimate.mcap").read_bytes() == (b / "estimate.mcap").read_bytes()
    ma, mb = np.load(a / "maps.npz"), np.load(b / "maps.npz")
    assert sorted(ma.files) == sorted(mb.files) and all(np.array_equal(ma[k], mb[k]) for k in ma.files)
    ia, ib = (json.loads((d / "run.json").read_text()) for d in (a, b))
    for key in ("timing", "cpu_timing", "memory"):
        ia.pop(key), ib.pop(key)
    assert ia == ib


@pytest.mark.slow
def test_a_chunk_writes_exactly_what_one_job_per_seed_writes(mcaps, tmp_path):
    seeds, dirs = ["1", "2"], [str(tmp_path / "chunk" / f"seed{s}") for s in (1, 2)]
    logs = [str(tmp_path / "logs" / f"seed{s}.log") for s in (1, 2)]
    out = _cli(
        "run",
        "--method",
        "rbpf",
        "--method-config",
        RBPF,
        "--seed",
        *seeds,
        "--mcap",
        *map(str, mcaps),
        "--out-dir",
        *dirs,
        "--log",
        *logs,
    )
    assert out.returncode == 0, out.stderr
    assert "rbpf seed 2: done in" in out.stderr and "chunk of 2:" in out.stderr
    assert "rbpf (seed 2)" in Path(logs[1]).read_text()
    evals = [str(tmp_path / "chunk" / f"eval{s}.json") for s in (1, 2)]
    elogs = [str(tmp_path / "logs" / f"eval{s}.log") for s in (1, 2)]
    out = _cli("evaluate", "--mcap", *map(str, mcaps), "--run-dir", *dirs, "--out", *evals, "--log", *elogs)
    assert out.returncode == 0, out.stderr
    for k, seed in enumerate(seeds):
        single = tmp_path / "single" / f"seed{seed}"
        assert (
            _cli(
                "run",
                "--method",
                "rbpf",
                "--method-config",
                RBPF,
                "--seed",
                seed,
                "--mcap",
                str(mcaps[k]),
                "--out-dir",
                str(single),
            ).returncode
            == 0
        )
        _same_run(Path(dirs[k]), single)
        ev = tmp_path / "single" / f"eval{seed}.json"
        assert _cli("evaluate", "--mcap", str(mcaps[k]), "--run-dir", str(single), "--out", str(ev)).returncode == 0
        a, b = (json.loads(Path(p).read_text()) for p in (evals[k], ev))
        assert a["realisation"] == k + 1
        assert {m: v for m, v in a["metrics"].items() if not m.startswith(TIMING)} == {
            m: v for m, v in b["metrics"].items() if not m.startswith(TIMING)
        }


def test_a_failing_seed_ends_the_chunk_with_one_line_naming_its_log(mcaps, tmp_path):
    dirs = [str(tmp_path / f"seed{s}") for s in (1, 2, 3)]
    logs = [str(tmp_path / f"seed{s}.log") for s in (1, 2, 3)]
    missing = str(tmp_path / "no.mcap")
    out = _cli(
        "run",
        "--method",
        "rbpf",
        "--method-config",
        RBPF,
        "--seed",
        "1",
        "2",
        "3",
        "--mcap",
        str(mcaps[0]),
        missing,
        str(mcaps[1]),
        "--out-dir",
        *dirs,
        "--log",
        *logs,
    )
    assert out.returncode == 2
    errors = [ln for ln in out.stderr.splitlines() if ln.startswith("error:")]
    assert errors == [f"error: {logs[1]}: rbpf seed 2: error: {missing}: no such MCAP file"], out.stderr
    assert "Traceback" not in out.stderr + Path(logs[1]).read_text()
    assert not Path(dirs[2]).exists()  # the seeds after it do not run


def test_several_calls_need_one_log_each_and_lists_of_the_same_length(mcaps, tmp_path, capsys):
    assert (
        cli.main(
            [
                "run",
                "--method",
                "rbpf",
                "--method-config",
                RBPF,
                "--seed",
                "1",
                "2",
                "--mcap",
                str(mcaps[0]),
                str(mcaps[1]),
                "--out-dir",
                str(tmp_path / "a"),
                str(tmp_path / "b"),
            ]
        )
        == 2
    )
    assert "error: --log: 0 logs for 2 calls" in capsys.readouterr().err
    assert cli.main(["evaluate", "--mcap", str(mcaps[0]), "--run-dir", "a", "b", "--out", "x"]) == 2
    assert "error: --run-dir: 2 values for 1 calls" in capsys.readouterr().err


def test_a_crashing_call_is_reported_with_its_traceback_in_its_log(tmp_path, caplog):
    def boom():
        raise RuntimeError("kernel exploded")

    log = tmp_path / "x.log"
    assert (
        run_each(
            [
                ("first", lambda: 0, tmp_path / "ok.log"),
                ("second", boom, log),
                ("third", lambda: 0, tmp_path / "never.log"),
            ]
        )
        == 1
    )
    # the library logs; the command formats (tests/test_cli_logging.py)
    errors = [r.getMessage() for r in caplog.records if r.levelno == logging.ERROR]
    assert errors == [f"error: {log}: second: RuntimeError: kernel exploded"]
    assert "Traceback" in log.read_text() and not (tmp_path / "never.log").exists()


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _record(**fields) -> logging.LogRecord:
    rec = logging.LogRecord("snakemake", logging.INFO, __file__, 0, "", None, None)
    rec.__dict__.update(fields)
    return rec


def test_progress_lines_give_the_time_left_from_earlier_records_and_a_table_by_rule(tmp_path):
    bench = tmp_path / "benchmarks" / "run" / "d" / "m"
    bench.mkdir(parents=True)
    header = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
    for name, s in (("seeds_1_5.tsv", 100.0), ("seeds_6_10.tsv", 60.0)):
        (bench / name).write_text(header + f"{s}\t0:01:40\t100\t1\t1\t1\t0\t0\t99\t{s - 1}\n")
    paths = [str(bench / "seeds_1_5.tsv"), str(bench / "seeds_6_10.tsv")]
    left = [("run_seeds_1_5", paths[0]), ("run_seeds_6_10", paths[1]), ("all", None)]
    clock, stream = _Clock(), io.StringIO()
    p = Progress(str(tmp_path), 2, jobs_left=lambda: list(left), stream=stream, clock=clock)
    p.emit(
        _record(
            event="job_info",
            jobid=1,
            rule_name="run_seeds_1_5",
            wildcards={"dataset": "d", "method": "m"},
            benchmark=paths[0],
        )
    )
    clock.t = 30.0
    # 70 s of the first job and the 60 s of the second remain, over 2 cores
    assert p.expected_left() == (65.0, 0)
    clock.t = 100.0
    p.emit(_record(event="job_finished", job_id=1))
    left.pop(0)
    p.emit(_record(event="progress", done=1, total=3))
    line = stream.getvalue().strip()
    assert line.startswith("[mrslam] 1/3 jobs (33 %), 1 min 40 s elapsed, about 30 s left")
    assert line.endswith("finished run_seeds_1_5 d/m in 1 min 40 s")
    table = p.table()
    assert "run_seeds_1_5" in table and "99.0" in table and "all rules" in table
    assert stage_of("evaluate_seeds_6_10") == "evaluate" and stage_of("report") == "report"
