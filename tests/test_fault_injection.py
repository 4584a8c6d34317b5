"""Damaged inputs through the command line: every one ends with exit code 2,
one line on stderr naming the file and the problem, and no output written.
(Inputs a method could not run on: test_unusable_inputs; a second workflow
run on a held results folder: test_results_lock; stale results after a code
change: test_code_digest.)

The files: a small dataset MCAP (helpers.toy_dataset), one odometry run on
it, and copies of each with bytes flipped inside a compressed chunk, in the
summary or in a record header, cut short, emptied or replaced by garbage."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from mrslam.datasets.mcap_io import write_dataset
from mrslam.pipelines import cli, run_outputs, run_stage

from helpers import toy_dataset
from helpers.disk import fill, small_disk

METHOD = {"module": "odometry", "params": {"init": "oracle"}}


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A dataset MCAP and a complete run on it."""
    tmp = tmp_path_factory.mktemp("good")
    mcap = write_dataset(tmp / "toy.mcap", toy_dataset())
    run_dir = tmp / "run"
    run_stage.run(mcap, "odometry", METHOD, 1, run_dir)
    return mcap, run_dir


def _chunk(path: Path) -> tuple[int, int]:
    with open(path, "rb") as f:
        index = make_reader(f).get_summary().chunk_indexes[0]
    return index.chunk_start_offset, index.chunk_length


def damaged(src: Path, dst: Path, how: str) -> Path:
    """A copy of the MCAP file `src`, damaged as `how` says."""
    data = bytearray(src.read_bytes())
    start, length = _chunk(src)
    summary_start = int.from_bytes(data[-28:-20], "little")
    if how == "chunk bytes":  # a few hundred bytes inside the compressed data
        for k in range(start + length // 3, start + length // 3 + 300):
            data[k] ^= 0xA5
    elif how == "summary byte":
        data[summary_start + 60] ^= 0x01
    elif how == "record header":  # the chunk record's length field
        data[start + 4] ^= 0x10
    elif how.startswith("cut at "):
        data = data[: int(len(data) * float(how.removeprefix("cut at ")))]
    elif how == "empty":
        data = bytearray()
    elif how == "garbage":
        data = bytearray(bytes(range(256)) * 20)
    elif how == "text":
        data = bytearray(b"# not an MCAP file\n")
    dst.write_bytes(bytes(data))
    return dst


DAMAGE = [
    "chunk bytes",
    "summary byte",
    "record header",
    "cut at 0.01",
    "cut at 0.5",
    "cut at 0.97",
    "cut at 0.9999",
    "empty",
    "garbage",
    "text",
]


def run_cli(capsys, *argv) -> tuple[int, list[str]]:
    code = cli.main([str(a) for a in argv])
    return code, capsys.readouterr().err.splitlines()


def assert_one_error_line(code: int, lines: list[str], path: Path, reason: str = "") -> None:
    assert code == 2, lines
    assert len(lines) == 1, lines
    named = re.match(rf"error: {re.escape(str(path))}(:\d+)?: (.+)", lines[0])  # file[:line]: reason
    assert named and len(named.group(2)) > 5, lines[0]
    assert reason in named.group(2)


@pytest.mark.parametrize("how", DAMAGE)
def test_evaluate_refuses_a_damaged_dataset(good, tmp_path, capsys, how):
    mcap, run_dir = good
    bad = damaged(mcap, tmp_path / "toy.mcap", how)
    out = tmp_path / "eval" / "seed1.json"
    code, lines = run_cli(capsys, "evaluate", "--mcap", bad, "--run-dir", run_dir, "--out", out)
    assert_one_error_line(code, lines, bad)
    assert not out.exists() and not out.parent.exists()


@pytest.mark.parametrize("how", ["chunk bytes", "summary byte", "record header", "cut at 0.5", "empty"])
def test_run_refuses_a_damaged_dataset_and_writes_nothing(good, tmp_path, capsys, how):
    mcap, _ = good
    bad = damaged(mcap, tmp_path / "toy.mcap", how)
    out_dir = tmp_path / "run"
    code, lines = run_cli(
        capsys,
        "run",
        "--method",
        "odometry",
        "--method-config",
        json.dumps(METHOD),
        "--seed",
        1,
        "--mcap",
        bad,
        "--out-dir",
        out_dir,
    )
    assert_one_error_line(code, lines, bad)
    assert not out_dir.exists()


def test_a_failed_run_leaves_no_run_json_behind(good, tmp_path, capsys, monkeypatch):
    """A run that stops after it began replacing a previous run's outputs
    leaves no run.json to vouch for them."""
    mcap, _ = good
    out_dir = tmp_path / "run"
    run_stage.run(mcap, "odometry", METHOD, 1, out_dir)
    assert (out_dir / "run.json").is_file()

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(run_outputs, "write_maps", full_disk)
    with pytest.raises(OSError):
        run_stage.run(mcap, "odometry", METHOD, 1, out_dir)
    assert not (out_dir / "run.json").exists()


@pytest.mark.parametrize("how", ["chunk bytes", "summary byte", "cut at 0.5", "garbage"])
def test_evaluate_refuses_a_damaged_estimate(good, tmp_path, capsys, how):
    mcap, run_dir = good
    copy = tmp_path / "run"
    copy.mkdir()
    for name in ("run.json", "maps.npz"):
        (copy / name).write_bytes((run_dir / name).read_bytes())
    bad = damaged(run_dir / "estimate.mcap", copy / "estimate.mcap", how)
    out = tmp_path / "seed1.json"
    code, lines = run_cli(capsys, "evaluate", "--mcap", mcap, "--run-dir", copy, "--out", out)
    assert_one_error_line(code, lines, bad)
    assert not out.exists()


def _run_copy(run_dir: Path, dst: Path) -> Path:
    dst.mkdir()
    for f in run_dir.iterdir():
        (dst / f.name).write_bytes(f.read_bytes())
    return dst


@pytest.mark.parametrize(
    "name, cut, reason",
    [
        ("run.json", 0.5, "not valid JSON"),
        ("run.json", 0.0, "empty file"),
        ("maps.npz", 0.5, "not an .npz archive"),
        ("maps.npz", 0.0, "not an .npz archive"),
    ],
)
def test_evaluate_refuses_a_cut_run_record(good, tmp_path, capsys, name, cut, reason):
    mcap, run_dir = good
    copy = _run_copy(run_dir, tmp_path / "run")
    data = (copy / name).read_bytes()
    (copy / name).write_bytes(data[: int(len(data) * cut)])
    out = tmp_path / "seed1.json"
    code, lines = run_cli(capsys, "evaluate", "--mcap", mcap, "--run-dir", copy, "--out", out)
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith(f"error: {copy / name}"), lines[0]
    assert reason in lines[0]
    assert not out.exists()


def test_evaluate_refuses_a_run_of_another_dataset(good, tmp_path, capsys):
    mcap, run_dir = good
    copy = _run_copy(run_dir, tmp_path / "run")
    info = json.loads((copy / "run.json").read_text())
    (copy / "run.json").write_text(json.dumps(info | {"dataset": "intel"}))
    code, lines = run_cli(capsys, "evaluate", "--mcap", mcap, "--run-dir", copy, "--out", tmp_path / "e.json")
    assert_one_error_line(code, lines, copy / "run.json", "'intel'")


@pytest.mark.parametrize(
    "config, reason",
    [
        ('{"module": "odometry"', "not valid JSON"),
        ('["odometry"]', "expected a JSON object"),
        ('{"module": "odometry", "params": [1]}', "key 'params'"),
    ],
)
def test_run_refuses_a_bad_method_config(good, tmp_path, capsys, config, reason):
    mcap, _ = good
    code, lines = run_cli(
        capsys,
        "run",
        "--method",
        "odometry",
        "--method-config",
        config,
        "--seed",
        1,
        "--mcap",
        mcap,
        "--out-dir",
        tmp_path / "run",
    )
    assert code == 2 and lines == [lines[0]] and lines[0].startswith("error: --method-config: " + reason), lines
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    "params, reason",
    [
        ({"init": "oracel"}, "must be one of"),
        ({"init": 1}, "must be a string"),
        ({"int": "oracle"}, "unknown parameter"),
    ],
)
def test_run_refuses_bad_method_params_before_writing_anything(good, tmp_path, capsys, params, reason):
    mcap, _ = good
    config = json.dumps(METHOD | {"params": params})
    code, lines = run_cli(
        capsys,
        "run",
        "--method",
        "odometry",
        "--method-config",
        config,
        "--seed",
        1,
        "--mcap",
        mcap,
        "--out-dir",
        tmp_path / "run",
    )
    assert code == 2 and lines == [lines[0]], lines
    assert lines[0].startswith("error: --method-config: key 'methods.odometry.params.") and reason in lines[0]
    assert not (tmp_path / "run").exists()


def test_report_refuses_a_cut_evaluation(good, tmp_path, capsys):
    mcap, run_dir = good
    ev = tmp_path / "eval" / "seed1.json"
    assert run_cli(capsys, "evaluate", "--mcap", mcap, "--run-dir", run_dir, "--out", ev)[0] == 0
    ev.write_text(ev.read_text()[:50])
    out = tmp_path / "report"
    code, lines = run_cli(capsys, "report", "--results", tmp_path, "--out", out, ev)
    assert_one_error_line(code, lines[-1:], ev, "not valid JSON")
    assert len(lines) == 1 and not out.exists()
    code, lines = run_cli(capsys, "report", "--results", tmp_path, "--comparisons", "[[1, 2]", "--out", out, ev)
    assert code == 2 and lines == ["error: --comparisons: not valid JSON (Expecting ',' delimiter, column 8)"]


@pytest.mark.parametrize("how", ["chunk bytes", "cut at 0.5"])
def test_summary_refuses_a_damaged_dataset(good, tmp_path, capsys, how):
    mcap, _ = good
    bad = damaged(mcap, tmp_path / "toy.mcap", how)
    out = tmp_path / "summary.md"
    code, lines = run_cli(capsys, "summary", "--out", out, bad)
    assert_one_error_line(code, lines, bad)
    assert not out.exists()


def test_diff_refuses_a_binary_metrics_file(tmp_path, capsys):
    base = tmp_path / "base.json"
    base.write_text("{}")
    fresh = tmp_path / "fresh.json"
    fresh.write_bytes(b"\x89PNG\r\n\x1a\n")
    code, lines = run_cli(capsys, "diff", "--baseline", base, fresh)
    assert_one_error_line(code, lines, fresh, "not UTF-8")


def test_the_command_line_itself_prints_one_line(good, tmp_path):
    """As the workflow calls it: a process of its own, stderr as it is."""
    mcap, run_dir = good
    bad = damaged(mcap, tmp_path / "toy.mcap", "chunk bytes")
    out = tmp_path / "seed1.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "mrslam.pipelines.cli",
            "evaluate",
            "--mcap",
            str(bad),
            "--run-dir",
            str(run_dir),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {bad}: data section CRC mismatch (recorded "), lines
    assert "Traceback" not in proc.stderr and not out.exists()


@pytest.fixture
def results(good, tmp_path):
    """A results folder of the toy run, evaluated, for the report to read."""
    mcap, run_dir = good
    res = tmp_path / "results"
    (res / "mcap" / "toy").mkdir(parents=True)
    (res / "mcap" / "toy" / "r1.mcap").write_bytes(mcap.read_bytes())
    (res / "runs" / "toy" / "odometry").mkdir(parents=True)
    _run_copy(run_dir, res / "runs" / "toy" / "odometry" / "seed1")
    ev = res / "eval" / "toy" / "odometry" / "seed1.json"
    assert (
        cli.main(
            [
                "evaluate",
                "--mcap",
                str(mcap),
                "--run-dir",
                str(res / "runs" / "toy" / "odometry" / "seed1"),
                "--out",
                str(ev),
            ]
        )
        == 0
    )
    return res, ev


@pytest.fixture
def full_disk(tmp_path):
    with small_disk(tmp_path / "disk", "4m") as disk:
        yield disk


@pytest.mark.parametrize("stage", ["simulate", "run", "evaluate", "summary", "report"])
def test_a_full_disk_is_one_line_naming_the_output(good, results, full_disk, capsys, stage):
    """Each stage writing onto a full disk: exit 2, one line `error: <output>:
    No space left on device`, nothing left on the disk."""
    mcap, run_dir = good
    res, ev = results
    out = full_disk / "out"
    argv = {
        "simulate": ["simulate", "--dataset", "landmark_field", "--out", out],
        "run": [
            "run",
            "--method",
            "odometry",
            "--method-config",
            json.dumps(METHOD),
            "--seed",
            1,
            "--mcap",
            mcap,
            "--out-dir",
            out,
        ],
        "evaluate": ["evaluate", "--mcap", mcap, "--run-dir", run_dir, "--out", out],
        "summary": ["summary", "--out", out, mcap],
        "report": ["report", "--results", res, "--out", out, ev],
    }[stage]
    fill(full_disk)
    code, lines = run_cli(capsys, *argv)
    errors = [ln for ln in lines if ln.startswith("error: ")]
    assert code == 2 and len(errors) == 1 and errors == lines[-1:], lines
    assert errors[0].startswith(f"error: {out}") and errors[0].endswith(": No space left on device"), errors
    assert sorted(p.name for p in full_disk.rglob("*") if p.name != "filler" and not p.is_dir()) == []
