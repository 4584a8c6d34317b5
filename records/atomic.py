"""Outputs that appear whole or not at all.

Every file or folder the package writes is first written to a temporary
sibling and renamed into place only when complete: a run that fails or is
killed leaves no partial output and never touches what was there. A set of
files written into one folder (`atomic_files`) is staged in a hidden
folder inside it and renamed into place together. The result is readable
by the group and others as the umask allows (a temporary file is created
0600), or keeps the mode of the file it replaces. An OSError while writing
(a full disk, say) names the output, never the temporary: the command
line turns it into one line `error: <output>: <reason>`. A process killed
mid-write leaves its temporary (`is_leftover` tells one by its name),
which the next workflow run removes (pipelines/keep_outputs.py).
"""

from __future__ import annotations

import os
import re
import shutil
import stat
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

# the names of the temporaries below: `.<name>.<hex>.tmp`, `.<name>.tmp-<hex>`,
# `.<name>.old-<hex>`, `.staging-<hex>`
_LEFTOVER = re.compile(r"\.(?:.+\.[0-9a-f]{12}\.tmp|.+\.(?:tmp|old)-[0-9a-f]{12}|staging-[0-9a-f]{12})")


def is_leftover(name: str) -> bool:
    """Whether `name` is that of a temporary these writers make, which a
    process killed mid-write leaves behind."""
    return _LEFTOVER.fullmatch(name) is not None


@contextmanager
def _naming(tmp: Path, path: Path) -> Iterator[None]:
    """An OSError raised within names `path` where it named the temporary
    `tmp` (or something in it), or named no file at all (one made with a
    message only, which a file name would replace in its text, stays)."""
    try:
        yield
    except OSError as exc:
        if exc.errno is None:
            raise
        for attr in ("filename", "filename2"):
            name = getattr(exc, attr)
            if isinstance(name, (str, os.PathLike)):
                text, staged = os.fspath(name), os.fspath(tmp)
                if text == staged or text.startswith(staged + os.sep):
                    setattr(exc, attr, os.fspath(path) + text[len(staged) :])
        if exc.filename is None:
            exc.filename = os.fspath(path)
        raise


def _existing_mode(path: Path) -> int | None:
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except FileNotFoundError:
        return None


@contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """Yield a temporary sibling path that replaces `path` when the block
    completes (its data flushed to disk first); on any error it is removed
    and `path` stays as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp")
    # created 0666 less the umask, as an ordinary new file (mkstemp's are 0600)
    with _naming(tmp, path):
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    try:
        with _naming(tmp, path):
            yield tmp
            mode = _existing_mode(path)
            if mode is not None:
                os.chmod(tmp, mode)
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text(path: str | Path, text: str) -> Path:
    """`text` into `path`, atomically."""
    with atomic_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


@contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Yield a fresh sibling folder that becomes `path` when the block
    completes; on error it is removed and `path` stays as it was. POSIX
    cannot rename a folder over a non-empty one, so an existing folder is
    moved aside first and put back if the second rename fails."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:12]}")
    with _naming(tmp, path):
        tmp.mkdir()  # 0777 less the umask
    mode = _existing_mode(path)
    if mode is not None:
        os.chmod(tmp, mode)
    try:
        with _naming(tmp, path):
            yield tmp
            if not path.exists():
                os.rename(tmp, path)
                return
            old = path.with_name(f".{path.name}.old-{uuid.uuid4().hex[:12]}")
            os.rename(path, old)
            try:
                os.rename(tmp, path)
            except BaseException:
                os.rename(old, path)
                raise
            shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@contextmanager
def atomic_files(folder: str | Path) -> Iterator[Path]:
    """Yield a fresh staging folder; when the block completes, each file
    written into it replaces its namesake in `folder` (its data flushed to
    disk first, an existing file's mode kept), and other files in `folder`
    stay as they are. On any error, in the block or in the renames, no
    staged file is left in `folder` and the ones replaced are put back.
    (POSIX renames one file at a time: a process killed amid the renames
    can leave some files new, the old ones kept in the hidden staging
    folder; a whole folder swaps at once with `atomic_dir`.)"""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    # inside `folder`, so that every rename stays on one file system
    stage = folder / f".staging-{uuid.uuid4().hex[:12]}"
    with _naming(stage, folder):
        stage.mkdir()
    try:
        with _naming(stage, folder):
            yield stage
            _replace_all(stage, folder)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _replace_all(stage: Path, folder: Path) -> None:
    names = sorted(p.name for p in stage.iterdir())
    for name in names:
        if not (stage / name).is_file():
            raise IsADirectoryError(f"atomic_files: staged {name!r} is not a file; only files are moved into place")
        if (folder / name).is_dir():
            raise IsADirectoryError(f"atomic_files: {folder / name} is a folder; a file cannot replace it")
    # Hard links keep the files being replaced, without copying them, until
    # every rename has succeeded.
    previous = stage / f".previous-{uuid.uuid4().hex[:12]}"
    previous.mkdir()
    for name in names:
        src = stage / name
        mode = _existing_mode(folder / name)
        if mode is not None:
            os.chmod(src, mode)
            _keep(folder / name, previous / name)
        fd = os.open(src, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    done: list[str] = []
    try:
        for name in names:
            os.replace(stage / name, folder / name)
            done.append(name)
    except BaseException:
        for name in reversed(done):
            if (previous / name).exists():
                os.replace(previous / name, folder / name)
            else:
                (folder / name).unlink(missing_ok=True)
        raise


def _keep(path: Path, copy: Path) -> None:
    try:
        os.link(path, copy)
    except OSError:  # a file system without hard links
        shutil.copy2(path, copy)
