"""Outputs appear whole or not at all, readable by the group and others."""
from __future__ import annotations

import os
import stat

import pytest

from mrslam.datasets.atomic import atomic_dir, atomic_file, write_text


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def test_new_file_follows_the_umask_not_mkstemp(tmp_path, umask_022):
    path = write_text(tmp_path / "a" / "out.json", "{}")
    assert path.read_text() == "{}"
    assert mode(path) == 0o644


def test_replaced_file_keeps_its_mode(tmp_path, umask_022):
    path = tmp_path / "out.txt"
    path.write_text("old")
    os.chmod(path, 0o640)
    write_text(path, "new")
    assert path.read_text() == "new" and mode(path) == 0o640


def test_failure_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "out.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_file(path) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_folder_swapped_whole_and_readable(tmp_path, umask_022):
    dest = tmp_path / "report"
    with atomic_dir(dest) as tmp:
        (tmp / "a.md").write_text("one")
    assert mode(dest) == 0o755
    with pytest.raises(RuntimeError):
        with atomic_dir(dest) as tmp:
            (tmp / "b.md").write_text("two")
            raise RuntimeError("killed")
    assert sorted(p.name for p in dest.iterdir()) == ["a.md"]
    with atomic_dir(dest) as tmp:
        (tmp / "b.md").write_text("two")
    assert sorted(p.name for p in dest.iterdir()) == ["b.md"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]
