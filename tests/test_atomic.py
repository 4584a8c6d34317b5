"""Outputs appear whole or not at all (a file, a folder, a set of files in
a folder), readable by the group and others."""

from __future__ import annotations

import errno
import os
import stat

import pytest

from mrslam.records import atomic
from mrslam.records.atomic import atomic_dir, atomic_file, atomic_files, write_text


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


def test_files_replace_their_namesakes_together_and_leave_the_rest(tmp_path, umask_022):
    (tmp_path / "a.bag").write_text("old a")
    os.chmod(tmp_path / "a.bag", 0o640)
    (tmp_path / "notes.txt").write_text("mine")
    with atomic_files(tmp_path) as stage:
        (stage / "a.bag").write_text("new a")
        (stage / "b.csv").write_text("new b")
        assert not (tmp_path / "b.csv").exists()
    assert (tmp_path / "a.bag").read_text() == "new a" and mode(tmp_path / "a.bag") == 0o640
    assert (tmp_path / "b.csv").read_text() == "new b" and mode(tmp_path / "b.csv") == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bag", "b.csv", "notes.txt"]


def test_failure_in_the_block_changes_nothing(tmp_path):
    (tmp_path / "a.bag").write_text("old a")
    with pytest.raises(RuntimeError):
        with atomic_files(tmp_path) as stage:
            (stage / "a.bag").write_text("half")
            (stage / "b.csv").write_text("new b")
            raise RuntimeError("killed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bag"]
    assert (tmp_path / "a.bag").read_text() == "old a"


def test_failed_rename_puts_back_the_files_already_replaced(tmp_path, monkeypatch):
    for name in ("a.bag", "b.bag"):
        (tmp_path / name).write_text(f"old {name}")
    real_replace = os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 3:  # a.bag and b.bag moved in, c.csv fails
            raise OSError("disk full")
        real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", replace)
    with pytest.raises(OSError, match="disk full"):
        with atomic_files(tmp_path) as stage:
            for name in ("a.bag", "b.bag", "c.csv"):
                (stage / name).write_text(f"new {name}")
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bag", "b.bag"]
    assert [(tmp_path / n).read_text() for n in ("a.bag", "b.bag")] == ["old a.bag", "old b.bag"]


def test_only_files_are_moved_into_place(tmp_path):
    (tmp_path / "sub").mkdir()
    with pytest.raises(IsADirectoryError, match="is a folder"):
        with atomic_files(tmp_path) as stage:
            (stage / "sub").write_text("a file over a folder")
    with pytest.raises(IsADirectoryError, match="not a file"):
        with atomic_files(tmp_path) as stage:
            (stage / "nested").mkdir()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"]


def _no_space(*_args, **_kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_an_os_error_names_the_output_never_the_temporary(tmp_path):
    out = tmp_path / "out.json"
    with pytest.raises(OSError) as exc:
        with atomic_file(out):
            _no_space()  # a write's error names no file
    assert exc.value.filename == str(out) and exc.value.errno == errno.ENOSPC
    with pytest.raises(OSError) as exc:
        with atomic_file(out) as tmp:
            open(tmp / "not a folder")
    assert exc.value.filename == str(out / "not a folder")
    report = tmp_path / "report"
    with pytest.raises(OSError) as exc:
        with atomic_dir(report) as tmp:
            open(tmp / "figures" / "a.png", "wb")
    assert exc.value.filename == str(report / "figures" / "a.png")
    with pytest.raises(OSError) as exc:
        with atomic_files(tmp_path / "bag") as stage:
            open(stage / "missing" / "a.csv", "w")
    assert exc.value.filename == str(tmp_path / "bag" / "missing" / "a.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]


def test_the_temporaries_a_killed_writer_leaves_are_told_by_name(tmp_path):
    names = []
    with atomic_file(tmp_path / "r1.mcap") as tmp:
        names.append(tmp.name)
    with atomic_dir(tmp_path / "report") as tmp:
        names.append(tmp.name)
    with atomic_dir(tmp_path / "report") as tmp:  # the old folder goes aside
        names.append(tmp.name)
    with atomic_files(tmp_path / "bag") as stage:
        names.append(stage.name)
    names.append(".report.old-" + names[1].rsplit("-", 1)[1])
    assert all(atomic.is_leftover(n) for n in names), names
    for name in ("r1.mcap", "report", ".mrslam.lock", ".snakemake_timestamp", ".x.tmp", ".staging-notours"):
        assert not atomic.is_leftover(name), name
