"""The outputs of the last complete run stay until a new run has replaced
them (docs/bad-input.md, "Bad input").

Snakemake removes a job's outputs before the job runs and again when it
fails, so without this a failed re-run (a full disk, a bug, a kill) would
leave less than the run before it. At the start of a run (in the process
that holds the results folder, pipelines/results_lock.py, before Snakemake
builds its DAG) every existing output of a rule of this workflow, a file
or a `directory()` output, is hard-linked into `<results>/.mrslam.previous/`
with a copy of its Snakemake metadata record. Hard links copy nothing, and
every output is replaced by a rename (records/atomic.py), so a link keeps
the old version, which costs space only once a job has replaced it, and
only until that job has completed (the backup of a completed job's outputs
is dropped as it finishes). When the run fails (`onerror`, or at exit when
neither hook ran), and at the next start when it was killed, each kept
output that is missing, or that Snakemake marks incomplete (its job did
not finish), is put back with its record and its incomplete marker
cleared. The record makes the next run re-run a restored output whose
code, params or inputs changed, as it would have re-run the original. On
success the backup is dropped.

The records are read and written through Snakemake's persistence object
(its key-based methods, the same for its file and database back ends;
Snakemake 9.27, requirements.lock).
"""

from __future__ import annotations

import atexit
import gzip
import json
import logging
import os
import shutil
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mrslam.pipelines import results_lock
from mrslam.records.atomic import atomic_dir, atomic_file, is_leftover

log = logging.getLogger(__name__)
BACKUP_NAME = ".mrslam.previous"
MANIFEST = "manifest.json.gz"
VERSION = 1
# Snakemake's actions that hold the folder but run no job
# (results_lock._CLI_ACTIONS): they take no backup
_NO_JOBS = ("touch", "cleanup_metadata", "delete_all_output", "delete_temp_output")


class Patterns:
    """The outputs of a workflow's rules: which paths are files and which
    folders (`directory()`) a job of this run could write. A path is tried
    only against the patterns that end in the same name."""

    def __init__(self, workflow) -> None:
        from snakemake.io import is_flagged

        self.by_name: dict[str, list] = {}
        self.other: list = []
        for rule in workflow.rules:
            for f in rule.output:
                entry = (f.regex(), is_flagged(f, "directory"))
                last = str(f).rsplit("/", 1)[-1]
                if "{" in last:
                    self.other.append(entry)
                else:
                    self.by_name.setdefault(last, []).append(entry)

    def kind(self, key: str) -> str | None:
        """'dir' or 'file' for the output `key` names, None for a path no
        rule writes."""
        for regex, is_dir in self.by_name.get(key.rsplit("/", 1)[-1], []) + self.other:
            if regex.match(key):
                return "dir" if is_dir else "file"
        return None


def _identity(path: Path) -> list[int]:
    st = path.lstat()
    return [st.st_dev, st.st_ino]


def _files(folder: Path) -> Iterator[Path]:
    for dirpath, _, filenames in os.walk(folder):
        for name in filenames:
            yield Path(dirpath, name)


def _link(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst, follow_symlinks=False)
    except FileNotFoundError:
        raise
    except OSError:  # a file system without hard links
        shutil.copy2(src, dst, follow_symlinks=False)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


def _persistence(workflow) -> Any:
    """Snakemake's metadata store: the workflow's own once it runs (onerror,
    at exit), else one made as `Workflow._prepare_dag` makes it."""
    live = getattr(workflow, "_persistence", None)
    if live is not None:
        live.deactivate_cache()
        return live
    from snakemake.persistence.db import DbPersistence
    from snakemake.persistence.file import FilePersistence
    from snakemake.settings.types import PersistenceBackend

    settings = workflow.workflow_settings
    deployment = workflow.deployment_settings
    kwargs: dict = {"nolock": True}
    if deployment is not None:
        kwargs |= {"conda_prefix": deployment.conda_prefix, "singularity_prefix": deployment.apptainer_prefix}
    if settings.persistence_backend == PersistenceBackend.DB:
        return DbPersistence(db_url=settings.persistence_backend_db_url, **kwargs)
    return FilePersistence(**kwargs)


def _record(persistence, key: str) -> dict | None:
    found = persistence._read_record(key)
    return None if found is None else json.loads(found.model_dump_json())


def _set_record(persistence, key: str, record: dict | None) -> None:
    if _record(persistence, key) == record:
        return
    if record is None:
        persistence._delete_record(key)
    else:
        from snakemake.persistence import MetadataRecord

        persistence._write_record(key, MetadataRecord.model_validate(record))


class Keeper:
    """The backup of one results folder: `take` it, `release` what jobs
    have replaced, then `drop` it on success or `restore` from it on
    failure (or at the next start)."""

    def __init__(self, results: str):
        # the keys are the paths as the rules spell them, f"{RESULTS}/..."
        self.results = results
        self.folder = Path(results)
        self.backup = self.folder / BACKUP_NAME
        self.active = False
        self.units: dict[str, dict] = {}
        self.released: set[str] = set()

    def key(self, rel: str) -> str:
        return f"{self.results}/{rel}"

    # --- taking ---------------------------------------------------------------
    def outputs(self, patterns: Patterns) -> Iterator[tuple[str, str]]:
        """(path relative to the folder, 'file' or 'dir') of every output
        there; the temporaries of killed jobs are removed on the way."""
        for dirpath, dirnames, filenames in os.walk(self.folder):
            rel_dir = os.path.relpath(dirpath, self.folder)
            prefix = "" if rel_dir == "." else rel_dir + "/"
            for name in list(dirnames):
                if name.startswith("."):
                    dirnames.remove(name)
                    if is_leftover(name):
                        shutil.rmtree(Path(dirpath, name), ignore_errors=True)
                elif patterns.kind(self.key(prefix + name)) == "dir":
                    dirnames.remove(name)
                    yield prefix + name, "dir"
            for name in filenames:
                if name.startswith("."):
                    if is_leftover(name):
                        Path(dirpath, name).unlink(missing_ok=True)
                elif patterns.kind(self.key(prefix + name)) == "file":
                    yield prefix + name, "file"

    def take(self, patterns: Patterns, persistence) -> int:
        """Link every output into the backup, its record beside it; the
        manifest, written last, marks the backup complete. The number of
        outputs kept."""
        _remove(self.backup)
        files = self.backup / "files"
        for rel, kind in self.outputs(patterns):
            path = self.folder / rel
            if kind == "dir":
                found = {}
                for f in _files(path):
                    inner = str(f.relative_to(path))
                    found[inner] = _identity(f)
                    _link(f, files / rel / inner)
                (files / rel).mkdir(parents=True, exist_ok=True)  # an empty folder too
            else:
                found = {"": _identity(path)}
                _link(path, files / rel)
            key = self.key(rel)
            self.units[key] = {
                "path": rel,
                "key": key,
                "kind": kind,
                "files": found,
                "record": _record(persistence, key),
            }
        manifest = {"version": VERSION, "results": self.results, "units": list(self.units.values())}
        with atomic_file(self.backup / MANIFEST) as tmp:
            tmp.write_bytes(gzip.compress(json.dumps(manifest).encode(), compresslevel=1))
        self.active = True
        return len(self.units)

    def release(self, keys) -> None:
        """Drop the backup of outputs a job has completed: their new
        versions exist."""
        for key in keys:
            unit = self.units.get(str(key))
            if unit is not None and unit["key"] not in self.released:
                self.released.add(unit["key"])
                try:
                    _remove(self.backup / "files" / unit["path"])
                except OSError:
                    pass  # it goes with the rest at the end

    # --- restoring ------------------------------------------------------------
    def _manifest(self) -> dict | None:
        path = self.backup / MANIFEST
        try:
            manifest = json.loads(gzip.decompress(path.read_bytes()))
        except FileNotFoundError:
            return None  # a backup cut short as it was taken: nothing had run yet
        except (OSError, EOFError, ValueError) as exc:
            log.warning("note: %s: unreadable (%s); nothing is put back from it", path, exc)
            return None
        if not isinstance(manifest, dict) or manifest.get("version") != VERSION:
            log.warning("note: %s: not a manifest of this version; nothing is put back from it", path)
            return None
        return manifest

    def _state(self, unit: dict) -> str:
        """'missing', 'old' (the very files kept) or 'new' (a job wrote it)."""
        path = self.folder / unit["path"]
        try:
            identity = _identity(path)
        except FileNotFoundError:
            return "missing"
        if unit["kind"] == "file":
            return "old" if identity == unit["files"][""] else "new"
        if not path.is_dir() or path.is_symlink():
            return "new"
        found = {str(f.relative_to(path)): _identity(f) for f in _files(path)}
        return "old" if found == unit["files"] else "new"

    def _put_back(self, unit: dict) -> None:
        path = self.folder / unit["path"]
        kept = self.backup / "files" / unit["path"]
        if unit["kind"] == "file":
            tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp")
            _link(kept, tmp)
            try:
                if path.is_dir() and not path.is_symlink():
                    shutil.rmtree(path)
                os.replace(tmp, path)
            finally:
                tmp.unlink(missing_ok=True)
            return
        if path.is_symlink() or (path.exists() and not path.is_dir()):
            path.unlink()
        with atomic_dir(path) as tmp:
            for inner in unit["files"]:
                _link(kept / inner, tmp / inner)

    def restore(self, persistence) -> list[str]:
        """Put back every kept output that is missing or incomplete, with
        its record; the keys of those put back."""
        manifest = self._manifest()
        if manifest is None:
            return []
        units = [u for u in manifest["units"] if u["key"] not in self.released]
        incomplete = persistence._filter_incomplete_keys([u["key"] for u in units])
        restored = []
        for unit in units:
            state = self._state(unit)
            if state == "new" and unit["key"] not in incomplete:
                continue  # a job of the failed run completed it
            if state != "old":
                if not (self.backup / "files" / unit["path"]).exists():
                    continue  # released by a job that completed it (the manifest on disk lists it still)
                self._put_back(unit)
                restored.append(unit["key"])
            _set_record(persistence, unit["key"], unit["record"])
            if unit["key"] in incomplete:
                persistence._unmark_incomplete(unit["key"])
        return restored

    def drop(self) -> None:
        self.active = False
        _remove(self.backup)


class Release(logging.Handler):
    """For Snakemake's logger (the Snakefile adds it): as each job finishes
    (JOB_FINISHED, logged once its outputs are checked and recorded), the
    backup of its outputs goes. Snakemake logs no such event with `--quiet progress` (or `-q`);
    the backup then stays until the run ends."""

    def __init__(self, keeper: Keeper, workflow) -> None:
        super().__init__(level=logging.INFO)
        self.keeper = keeper
        self.workflow = workflow
        self.jobs: dict[int, Any] = {}

    def emit(self, record: logging.LogRecord) -> None:
        try:
            if str(getattr(record, "event", "") or "") != "job_finished" or not self.keeper.active:
                return
            jobid = int(getattr(record, "job_id", -1))
            dag = self.workflow.dag
            if jobid not in self.jobs:
                self.jobs = {dag.jobid(j): j for j in dag.jobs}
            job = self.jobs.get(jobid)
            if job is not None:
                self.keeper.release(job.output)
        except Exception:  # keeping a backup longer never stops the run
            self.handleError(record)


def _restored_note(restored: list[str], why: str) -> None:
    if restored:
        shown = ", ".join(restored[:3]) + (f" and {len(restored) - 3} more" if len(restored) > 3 else "")
        log.warning("note: %s; put back %d output(s) of the last complete run: %s", why, len(restored), shown)


def _action() -> str | None:
    """The action of this Snakemake call, if it holds the folder but runs
    no job."""
    args = results_lock._cli_args()
    return next((name for name in _NO_JOBS if args is not None and getattr(args, name, False)), None)


def start(workflow, results: str) -> Keeper | None:
    """What the Snakefile calls once every rule is defined: in the process
    that holds `results`, restore what a killed run left (from its backup),
    then keep the outputs as this run finds them. One line and exit 2 when
    either cannot be done. The Keeper to hand to `succeeded` and `failed`;
    None where this call runs no jobs."""
    if not results_lock.should_lock(workflow):
        return None
    keeper = Keeper(results)
    action = _action()
    try:
        store = _persistence(workflow)
        if keeper.backup.exists():
            if action == "delete_all_output":
                keeper.drop()  # what it would put back is being deleted
            else:
                _restored_note(keeper.restore(store), "the last run on this folder was killed")
                keeper.drop()
        if action is not None or not keeper.folder.is_dir():
            return None
        t0 = time.perf_counter()
        kept = keeper.take(Patterns(workflow), store)
        log.debug("kept %d outputs of %s in %.2f s", kept, results, time.perf_counter() - t0)
    except OSError as exc:
        if not (keeper.backup / MANIFEST).exists():
            shutil.rmtree(keeper.backup, ignore_errors=True)  # a partial backup; a failed restore keeps its own
        where = exc.filename or keeper.backup
        log.error(
            "error: %s: %s; nothing was run (keeping the last complete run's outputs)", where, exc.strerror or exc
        )
        sys.exit(2)
    owner = os.getpid()

    def at_exit():
        if os.getpid() == owner:
            failed(keeper, workflow, why="this run ended early")

    atexit.register(at_exit)
    return keeper


def succeeded(keeper: Keeper | None) -> None:
    """onsuccess: every job completed; the old versions can go."""
    if keeper is not None and keeper.active:
        keeper.drop()


def failed(keeper: Keeper | None, workflow, why: str = "jobs of this run failed") -> None:
    """onerror (and at exit, when neither hook ran): put back what the
    failed jobs removed or left incomplete. On an error here the backup
    stays for the next start to try again."""
    if keeper is None or not keeper.active:
        return
    keeper.active = False
    try:
        restored = keeper.restore(_persistence(workflow))
        keeper.drop()
    except OSError as exc:
        where = exc.filename or keeper.backup
        log.error(
            "error: %s: %s; the outputs of the last complete run are kept in %s, the next run puts them back",
            where,
            exc.strerror or exc,
            keeper.backup,
        )
        return
    _restored_note(restored, why)
