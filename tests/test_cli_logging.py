"""Logging: the `mrslam` loggers are configured once, by the entry points
(`mrslam`, the workflow), with -v/-q or MRSLAM_LOG_LEVEL; the lines look
as the hand-written ones did; library code only logs."""

from __future__ import annotations

import ast
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from mrslam.pipelines import cli
from mrslam.records.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("core", "records", "datasets", "algorithms", "evaluation", "reports", "pipelines")
STAMP = r"\[mrslam \d\d:\d\d:\d\d\] "


@pytest.fixture
def configured(monkeypatch):
    """The CLI's set-up in this process, undone afterwards."""
    monkeypatch.delenv(cli.ENV_LOG_LEVEL, raising=False)
    root = logging.getLogger("mrslam")
    handlers, level = list(root.handlers), root.level
    yield cli.configure_logging
    root.handlers[:] = handlers
    root.setLevel(level)


def test_lines_look_as_the_hand_written_ones(configured, capsys):
    configured()
    logging.getLogger("mrslam.datasets.x").info("csail: read %d robots", 2)
    logging.getLogger("mrslam.pipelines.x").error("error: %s: bad key", "cfg.yaml")
    logging.getLogger("mrslam.pipelines.x").warning("note: not in the data root")
    logging.getLogger("mrslam.pipelines.progress").info("[mrslam] 1/3 jobs", extra={"verbatim": True})
    logging.getLogger("mrslam.core.x").debug("hidden by default")
    err = capsys.readouterr().err.splitlines()
    assert re.fullmatch(STAMP + "csail: read 2 robots", err[0]), err
    assert err[1:] == ["error: cfg.yaml: bad key", "note: not in the data root", "[mrslam] 1/3 jobs"]


def test_configuring_again_replaces_the_handler(configured, capsys):
    configured()
    configured(quiet=1)
    logging.getLogger("mrslam.x").info("notice")
    logging.getLogger("mrslam.x").error("error: once")
    assert capsys.readouterr().err == "error: once\n"


@pytest.mark.parametrize(
    "verbose, quiet, env, level",
    [
        (0, 0, None, logging.INFO),
        (1, 0, None, logging.DEBUG),
        (0, 1, None, logging.WARNING),
        (0, 2, None, logging.ERROR),
        (0, 5, None, logging.ERROR),
        (0, 0, "warning", logging.WARNING),
        (0, 0, " DEBUG ", logging.DEBUG),
        (1, 0, "error", logging.DEBUG),
        (0, 0, "", logging.INFO),
    ],
)
def test_flags_then_environment_then_info(verbose, quiet, env, level):
    assert cli.log_level(verbose, quiet, env) == level


def test_a_bad_level_names_the_variable():
    with pytest.raises(ConfigError, match="MRSLAM_LOG_LEVEL: 'loud' is not a log level"):
        cli.log_level(0, 0, "loud")


def _mrslam(*argv, env=None, **kw):
    env = {k: v for k, v in os.environ.items() if k != cli.ENV_LOG_LEVEL} | (env or {})
    return subprocess.run(
        [sys.executable, "-m", "mrslam.pipelines.cli", *argv], capture_output=True, text=True, cwd=REPO, env=env, **kw
    )


def test_the_command_and_the_environment_set_the_level(tmp_path):
    out = _mrslam("simulate", "--dataset", "landmark_field", "--out", str(tmp_path / "a"))
    lines = out.stderr.splitlines()
    assert out.returncode == 0 and lines, out.stderr
    assert all(re.match(STAMP + "landmark_field", line) for line in lines), lines
    assert "simulating scenario scenario.yaml (seed 1)" in lines[0]
    quiet = _mrslam("-q", "simulate", "--dataset", "landmark_field", "--out", str(tmp_path / "b"))
    assert (quiet.returncode, quiet.stderr) == (0, "")
    # how the workflow's jobs get it: from the environment Snakemake passes on
    env = _mrslam(
        "simulate", "--dataset", "landmark_field", "--out", str(tmp_path / "c"), env={cli.ENV_LOG_LEVEL: "warning"}
    )
    assert (env.returncode, env.stderr) == (0, "")


def test_a_bad_level_is_one_line_and_status_2():
    out = _mrslam("list", env={cli.ENV_LOG_LEVEL: "loud"})
    assert out.returncode == 2
    assert out.stderr.splitlines() == [
        "error: MRSLAM_LOG_LEVEL: 'loud' is not a log level (use one of debug, info, warning, error)"
    ]


def _calls(path: Path):
    """(line, dotted callee) of every call in `path`."""
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Call):
            yield node.lineno, ast.unparse(node.func), node


def _sources():
    return [p for package in PACKAGES for p in sorted((REPO / package).rglob("*.py"))]


def test_library_code_does_not_configure_logging():
    # the CLI configures; progress.py installs its handler on Snakemake's logger
    allowed = {REPO / "pipelines" / "cli.py", REPO / "pipelines" / "progress.py"}
    found = [
        f"{p.relative_to(REPO)}:{line}: {name}"
        for p in _sources()
        if p not in allowed
        for line, name, _ in _calls(p)
        if name.endswith((".addHandler", ".setLevel", "basicConfig", "dictConfig", "fileConfig"))
    ]
    assert not found, found


def test_messages_go_through_logging_not_prints_to_stderr():
    found = []
    for p in _sources():
        for line, name, node in _calls(p):
            to_stderr = name == "print" and any(
                k.arg == "file" and "stderr" in ast.unparse(k.value) for k in node.keywords
            )
            if to_stderr or name == "sys.stderr.write":
                found.append(f"{p.relative_to(REPO)}:{line}: {ast.unparse(node)[:60]}")
    # the one place that writes log records to stderr: the CLI's handler
    assert found == [f"pipelines/cli.py:{_handler_line()}: sys.stderr.write(self.format(record) + '\\n')"], found


def _handler_line() -> int:
    text = (REPO / "pipelines" / "cli.py").read_text().splitlines()
    return next(i for i, line in enumerate(text, 1) if "sys.stderr.write(self.format(record)" in line)


@pytest.mark.parametrize(
    "method, seed, message",
    [
        ("odometry", "0", "error: --seed: 0 is not a seed >= 1"),
        ("odometry", "-3", "error: --seed: -3 is not a seed >= 1"),
        ("../x", "1", "error: --method: '../x' is not a method name"),
    ],
)
def test_the_command_line_refuses_what_the_workflow_refuses(tmp_path, method, seed, message):
    out = _mrslam(
        "run",
        "--method", method,
        "--method-config", '{"module": "odometry", "params": {}}',
        "--seed", seed,
        "--mcap", str(tmp_path / "r1.mcap"),
        "--out-dir", str(tmp_path / "out"),
    )  # fmt: skip
    assert out.returncode == 2
    assert [ln for ln in out.stderr.splitlines() if ln.strip()] == [out.stderr.strip()]
    assert out.stderr.startswith(message), out.stderr
    assert not (tmp_path / "out").exists()
