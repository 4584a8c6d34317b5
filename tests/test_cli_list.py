"""`mrslam list`: every entry, a broken one with its one-line error; the
data root it looked in and why; checksum mismatches; a closed pipe."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from mrslam.datasets import registry
from mrslam.pipelines import cli

REPO = Path(__file__).resolve().parents[1]


def _entry(name: str, path: str, sha256: str) -> dict:
    return {
        "name": name,
        "format": "carmen",
        "description": f"{name} log",
        "citation": "Nobody, 2026.",
        "robots": 2,
        "files": [{"path": path, "sha256": sha256}],
        "protocol": {"split": {"segments": 2}},
    }


@pytest.fixture
def reg(tmp_path, monkeypatch) -> tuple[Path, Path]:
    """A registry (good, mismatched, missing and broken entries) and a data
    root holding the files of the first two; the CLI reads them."""
    folder, root = tmp_path / "registry", tmp_path / "root"
    (root / "radish").mkdir(parents=True)
    (root / "radish" / "good.log").write_text("a log\n")
    (root / "radish" / "changed.log").write_text("edited since\n")
    sha = hashlib.sha256(b"a log\n").hexdigest()
    entries = {
        "good": _entry("good", "radish/good.log", sha),
        "changed": _entry("changed", "radish/changed.log", sha),
        "gone": _entry("gone", "radish/gone.log", sha),
    }
    for name, data in entries.items():
        (folder / name).mkdir(parents=True)
        (folder / name / "dataset.yaml").write_text(yaml.safe_dump(data))
    (folder / "broken").mkdir()
    (folder / "broken" / "dataset.yaml").write_text("name: broken\nformat: [carmen\n")
    load, names = registry.load_entry, registry.list_datasets
    monkeypatch.setattr(registry, "load_entry", lambda name, registry_dir=folder: load(name, registry_dir))
    monkeypatch.setattr(registry, "list_datasets", lambda registry_dir=folder: names(registry_dir))
    monkeypatch.delenv(registry.ENV_DATA_ROOT, raising=False)
    return folder, root


def _list(capsys, *argv) -> tuple[int, list[str]]:
    try:
        code = cli.main(["list", *argv])
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().out.splitlines()


def test_every_entry_is_listed_and_a_broken_one_with_its_error(reg, capsys):
    folder, root = reg
    code, lines = _list(capsys, "--data-root", str(root))
    assert code == 2
    rows = {line.split()[0]: line for line in lines[1:]}
    assert list(rows) == ["broken", "changed", "gone", "good"]
    broken = rows["broken"].split(None, 1)[1]
    assert broken.startswith(f"error: {folder / 'broken' / 'dataset.yaml'}:") and "invalid YAML" in broken
    assert "checksum mismatch" in rows["changed"] and "available" not in rows["changed"]
    assert rows["gone"].split()[4] == "missing" and rows["good"].split()[4] == "available"


def test_the_data_root_and_how_it_was_chosen(reg, capsys, monkeypatch):
    _, root = reg
    assert _list(capsys, "--data-root", str(root))[1][0] == f"data root: {root} (from --data-root)"
    assert _list(capsys)[1][0] == (
        f"data root: {registry.REPO_DIR / 'data'} (the default, data/ in the repository (MRSLAM_DATA_ROOT is not set))"
    )
    monkeypatch.setenv(registry.ENV_DATA_ROOT, str(root))
    assert _list(capsys)[1][0] == f"data root: {root} (from the environment variable MRSLAM_DATA_ROOT)"
    assert _list(capsys, "--data-root", "elsewhere")[1][0] == (
        f"data root: {root} (from the environment variable MRSLAM_DATA_ROOT, which overrides --data-root)"
    )


def test_the_shipped_registry_lists_cleanly(capsys):
    code, lines = _list(capsys)
    assert code == 0 and lines[0].startswith("data root: ")
    assert {line.split()[0] for line in lines[1:]} == set(registry.list_datasets())


def test_a_reader_that_goes_away_ends_the_listing_quietly():
    read, write = os.pipe()
    os.close(read)  # as `mrslam list | head -1` once head has its line
    try:
        out = subprocess.run(
            [sys.executable, "-m", "mrslam.pipelines.cli", "list"],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            cwd=REPO,
        )
    finally:
        os.close(write)
    assert (out.returncode, out.stderr) == (0, "")
