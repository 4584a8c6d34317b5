"""Stage digests: a job re-runs when the source of its stage changes."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from mrslam.pipelines.code_digest import STAGES, digest

REPO = Path(__file__).resolve().parents[1]


def tree(tmp_path: Path) -> Path:
    (tmp_path / "algorithms" / "sub").mkdir(parents=True)
    (tmp_path / "algorithms" / "a.py").write_text("x = 1\n")
    (tmp_path / "algorithms" / "sub" / "b.yaml").write_text("k: 1\n")
    return tmp_path


def test_digest_follows_content_and_names_and_nothing_else(tmp_path):
    root = tree(tmp_path)
    before = digest(["algorithms"], root)
    assert digest(["algorithms"], root) == before
    (root / "algorithms" / "__pycache__").mkdir()
    (root / "algorithms" / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"\0compiled")
    (root / "algorithms" / "notes.txt").write_text("not source")
    assert digest(["algorithms"], root) == before
    (root / "algorithms" / "sub" / "b.yaml").write_text("k: 2\n")
    changed = digest(["algorithms"], root)
    assert changed != before
    (root / "algorithms" / "sub" / "b.yaml").rename(root / "algorithms" / "sub" / "c.yaml")
    assert digest(["algorithms"], root) not in (before, changed)


def test_missing_path_is_an_error_naming_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="nosuch"):
        digest(["nosuch"], tree(tmp_path))


def test_every_stage_path_exists_in_the_package():
    for paths in STAGES.values():
        digest(paths)


def test_every_rule_that_runs_package_code_passes_its_stage_digest():
    for smk in sorted((REPO / "pipelines").glob("*.smk")):
        for name, body in re.findall(r"^rule (\w+):\n(.*?)(?=^rule |\Z)", smk.read_text(), re.S | re.M):
            if "{params.cli}" in body:
                assert re.search(r'code=CODE\["(\w+)"\]', body), f"{smk.name}: rule {name} has no code digest"
