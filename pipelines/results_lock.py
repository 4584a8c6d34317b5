"""One workflow run at a time per results folder.

Snakemake's own lock (.snakemake/locks) belongs to the working directory, and
any other Snakemake run there that finishes, or `snakemake --unlock`, removes
all of it: a second run on the same results folder is then accepted and
re-runs the jobs the first one has in progress. This module holds an OS
advisory lock (flock) on `<results>/.mrslam.lock` for the whole life of the
Snakemake main process instead. The kernel releases it when the process
dies, so a hard kill never leaves a stale lock, and only the lock itself,
never the file's contents, says whether a folder is in use; the contents
(pid, host, start time, command line) only make the messages useful.

The jobs hold the folder too, so that one the workflow leaves behind when
it is killed does not write beside the jobs of the next run: each stage
command a workflow started (`join_workflow`, from pipelines/cli.py; the
workflow names the folder and itself in the environment) holds an
exclusive flock on a file of its own in `<results>/.mrslam.jobs/`, which its
forked children share, and a watchdog thread stops the command once the
workflow's process is gone (on the same host; a cluster job only holds its
file). A new run refuses the folder while any job holds its file.

The Snakefile (pipelines/common.smk) calls `hold(workflow, RESULTS)`. `make unlock` runs

    python -m mrslam.pipelines.results_lock check [RESULTS_DIR...]

which exits 2, one line per folder, when a live run, or a job left by one,
holds any of them.
"""

from __future__ import annotations

import atexit
import errno
import fcntl
import json
import logging
import os
import select
import shlex
import signal
import socket
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

from mrslam.records.errors import ConfigError

# Its messages are whole lines at WARNING and above, which Python prints as
# they are where nothing configured logging (`make unlock`, a bare Snakefile).
# by name: run as `python -m`, this module is __main__
log = logging.getLogger("mrslam.pipelines.results_lock")
LOCK_NAME = ".mrslam.lock"
# a file per live job, each holding an exclusive flock on itself
JOBS_NAME = ".mrslam.jobs"
# what a workflow run tells the jobs it starts (`hold`): the folder it holds,
# and "<host> <pid> <start time>" of its own process
ENV_FOLDER = "MRSLAM_RESULTS_HELD"
ENV_WORKFLOW = "MRSLAM_WORKFLOW_PROCESS"
# how long a job stopped by its watchdog may take to clean up before it is killed
_STOP_GRACE = 10.0
# folders `check` looks at when given none, if the configuration files cannot be read
DEFAULT_RESULTS = ("results", "results/ci")
CONFIG_DIR = Path(__file__).resolve().parent

# realpath of a lock file -> (open descriptor, holder info). The descriptor
# stays open for the life of the process: closing it would release the lock.
# Keyed by path because flock locks belong to an open file description, so a
# second open() of the same file in this process would conflict with the first.
_HELD: dict[str, tuple[int, dict]] = {}

# A `check` (holder()) takes a shared lock for an instant; a run starting in
# that instant retries briefly rather than report a folder in use that is not.
_RETRIES = 10
_RETRY_DELAY = 0.05


def lock_path(results_dir: str | os.PathLike) -> Path:
    return Path(results_dir) / LOCK_NAME


def _shown(results_dir: str | os.PathLike) -> str:
    return os.path.join(str(results_dir), "")


def _try_lock(fd: int, kind: int) -> bool:
    try:
        fcntl.flock(fd, kind | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False


def _read_info(fd: int) -> dict:
    # the holder writes its details just after taking the lock; a reader that
    # comes in between sees an empty or partial file and waits a little
    for _ in range(_RETRIES):
        try:
            info = json.loads(os.pread(fd, 65536, 0).decode("utf-8", "replace"))
            if isinstance(info, dict):
                return info
        except (OSError, ValueError):
            pass
        time.sleep(_RETRY_DELAY)
    return {}


def describe(info: dict) -> str:
    """`pid 1234 on host, started 10:02:11: snakemake --cores 2`, from what
    the holder wrote (parts it did not write are left out)."""
    parts = []
    if info.get("pid"):
        parts.append(f"pid {info['pid']}" + (f" on {info['host']}" if info.get("host") else ""))
    started = info.get("started")
    if started:
        try:
            when = datetime.fromisoformat(started)
            fmt = "%H:%M:%S" if when.date() == datetime.now().date() else "%Y-%m-%d %H:%M:%S"
            started = when.strftime(fmt)
        except ValueError:
            pass
        parts.append(f"started {started}")
    text = ", ".join(parts) or "details not written"
    command = info.get("command")
    if command:
        # one line: a long command line is cut, the full one is in the lock file
        command = " ".join(str(command).split())
        text += f": {command if len(command) <= 80 else command[:77] + '...'}"
    return text


def _own_info() -> dict:
    argv = list(sys.argv)
    if argv:
        # `.venv/bin/snakemake` rather than its absolute path
        argv[0] = os.path.basename(argv[0])
    return {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "started": datetime.now().isoformat(timespec="seconds"),
        "command": shlex.join(argv),
        "cwd": os.getcwd(),
    }


def acquire(results_dir: str | os.PathLike) -> None:
    """Hold `results_dir` for this process until it exits, or raise
    ConfigError naming the run that holds it. A no-op when this process
    holds it already (the Snakefile can be parsed more than once)."""
    shown = _shown(results_dir)
    path = lock_path(results_dir)
    try:
        os.makedirs(results_dir, exist_ok=True)
        if os.path.islink(path):
            raise ConfigError(shown, f"the lock file {path} is a symbolic link; remove it")
        key = os.path.realpath(path)
        if key in _HELD:
            return
        # closed on exec (O_CLOEXEC, as Python does by default, PEP 446): a job
        # still running after Snakemake is killed must not keep the folder held
        # never through a symbolic link: it could name any file the run may write
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW, 0o644)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ConfigError(shown, f"the lock file {path} is a symbolic link; remove it") from None
        raise ConfigError(shown, f"cannot open the lock file {path}: {exc.strerror or exc}") from None
    try:
        if os.fstat(fd).st_nlink > 1:  # a hard link would be written through as well
            raise ConfigError(shown, f"the lock file {path} has other names (hard links); remove it")
        for attempt in range(_RETRIES):
            if _try_lock(fd, fcntl.LOCK_EX):
                break
            if attempt == _RETRIES - 1:
                raise ConfigError(
                    shown,
                    f"in use by another workflow run ({describe(_read_info(fd))}); "
                    "wait for it to finish, or use another results folder",
                )
            time.sleep(_RETRY_DELAY)
        _refuse_live_jobs(results_dir)
        info = _own_info()
        data = (json.dumps(info) + "\n").encode()
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0)
    except OSError as exc:
        os.close(fd)
        if exc.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS):
            problem = f"the file system does not support locks ({path}); use a results folder on another one"
        else:
            problem = f"cannot lock {path}: {exc.strerror or exc}"
        raise ConfigError(shown, problem) from None
    except BaseException:
        os.close(fd)
        raise
    _HELD[key] = (fd, info)


def _refuse_live_jobs(results_dir: str | os.PathLike) -> None:
    """ConfigError naming a job an earlier run left running in the folder."""
    try:
        jobs = live_jobs(results_dir)
    except OSError as exc:
        raise ConfigError(_shown(results_dir), f"cannot check its jobs: {exc.strerror or exc}") from None
    if jobs:
        raise ConfigError(
            _shown(results_dir),
            f"a job of an earlier workflow run still runs ({_jobs_text(jobs)}); wait for it to end, or stop it",
        )


def release(results_dir: str | os.PathLike) -> None:
    """Give up a folder this process holds (the process's exit does the same)."""
    entry = _HELD.pop(os.path.realpath(lock_path(results_dir)), None)
    if entry is not None:
        os.close(entry[0])


def holder(results_dir: str | os.PathLike) -> dict | None:
    """Who holds `results_dir` (pid, host, started, command, cwd, as far as
    the holder wrote them), or None when it is free. Decided by trying the
    lock, not by the file's contents, which a killed run leaves behind."""
    path = lock_path(results_dir)
    try:
        key = os.path.realpath(path)
        if key in _HELD:
            return dict(_HELD[key][1])
        # read-only and shared: no write permission needed, and over NFS (where
        # flock is emulated with byte-range locks) a shared lock needs only read access
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC | os.O_NOFOLLOW)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ConfigError(_shown(results_dir), f"the lock file {path} is a symbolic link; remove it") from None
        raise
    try:
        if _try_lock(fd, fcntl.LOCK_SH):
            fcntl.flock(fd, fcntl.LOCK_UN)
            return None
        return _read_info(fd)
    finally:
        os.close(fd)


# Command-line options after which Snakemake does not run the workflow, in
# the order snakemake/cli.py (args_to_api) tests them, with whether that
# action writes to the results folder or to Snakemake's records of it.
_CLI_ACTIONS = (
    ("lint", False),
    ("list_target_rules", False),
    ("list_rules", False),
    ("print_compilation", False),
    ("containerize", False),
    ("reporter", False),  # set by --report; with --report-after-run the run comes first
    ("generate_unit_tests", False),
    ("dag", False),
    ("rulegraph", False),
    ("filegraph", False),
    ("d3dag", False),
    ("unlock", False),
    ("cleanup_metadata", True),
    ("conda_cleanup_envs", False),
    ("conda_create_envs_only", False),
    ("list_conda_envs", False),
    ("cleanup_shadow", False),
    ("container_cleanup_images", False),
    ("list_changes", False),
    ("list_input_changes", False),
    ("list_params_changes", False),
    ("list_untracked", False),
    ("summary", False),
    ("detailed_summary", False),
    ("archive", False),
    ("delete_all_output", True),
    ("delete_temp_output", True),
)


def _cli_args():
    """The namespace snakemake.cli.args_to_api was called with, profiles
    applied, from the call stack (the Snakefile is parsed inside that call);
    None when Snakemake was started some other way (its Python API)."""
    frame = sys._getframe(1)
    while frame is not None:
        if frame.f_code.co_name == "args_to_api" and frame.f_globals.get("__name__") == "snakemake.cli":
            return frame.f_locals.get("args")
        frame = frame.f_back
    return None


def should_lock(workflow) -> bool:
    """Whether this parse of the Snakefile is a run that writes to the
    results folder and must hold it (Snakemake 9.27). Not locked:

    - Job processes (`not workflow.is_main_process`, i.e. `workflow.exec_mode`
      is ExecMode.SUBPROCESS or REMOTE): the local executor runs each `run:`
      job as `python -m snakemake --mode subprocess ...`, and on Slurm each job
      (and the slurm-jobstep executor inside it) runs `python -m snakemake
      --mode remote ...`; both parse the Snakefile again while the main
      process holds the folder, and work for it.
    - Dry runs (`-n`): `workflow.output_settings.dryrun`. `workflow.dryrun` is
      always False here: it asks the executor plugin, which is only set after
      the Snakefile has been read.
    - `--lint`: the linter builds its workflow with `check_envvars=False`
      (`workflow.lint` is a method, always true).
    - `--unlock`, `--list-rules`, `--summary`, `--report`, `--dag`, the
      `--list-*-changes` and the other queries: the workflow object is the
      same as for a run, so the command line decides (`_cli_args`). They only
      read the results folder, and `--unlock` must work while a run goes on.

    `--touch`, `--delete-all-output`, `--delete-temp-output` and
    `--cleanup-metadata` change the outputs or their records, so they lock
    (unless combined with `-n`); so does anything not recognised here.
    """
    if not workflow.is_main_process:
        return False
    if workflow.output_settings is not None and workflow.output_settings.dryrun:
        return False
    if not workflow.check_envvars:
        return False
    args = _cli_args()
    if args is not None:
        for name, writes in _CLI_ACTIONS:
            value = getattr(args, name, None)
            if name == "containerize":
                value = value is not None
            elif name == "reporter":
                value = bool(value) and not getattr(args, "report_after_run", False)
            if value:
                return writes
    return True


def hold(workflow, results_dir: str | os.PathLike) -> None:
    """What the Snakefile calls: hold `results_dir` for this run when
    `should_lock(workflow)`, or stop with one line and exit 2."""
    if not should_lock(workflow):
        return
    try:
        acquire(results_dir)
        remove_stale_jobs(results_dir)
    except ConfigError as exc:
        log.error("error: %s", exc)
        sys.exit(2)
    except OSError as exc:
        log.error("error: %s: %s", exc.filename or jobs_path(results_dir), exc.strerror or exc)
        sys.exit(2)
    # the jobs inherit the environment of this process (pipelines/cli.py reads it)
    os.environ[ENV_FOLDER] = os.path.abspath(results_dir)
    os.environ[ENV_WORKFLOW] = f"{socket.gethostname()} {os.getpid()} {_start_time(os.getpid())}"


# --- the jobs -----------------------------------------------------------------


def jobs_path(results_dir: str | os.PathLike) -> Path:
    return Path(results_dir) / JOBS_NAME


def _jobs_text(jobs: list[dict]) -> str:
    more = f"; and {len(jobs) - 1} more job(s)" if len(jobs) > 1 else ""
    return describe(jobs[0]) + more


def _job_files(results_dir: str | os.PathLike):
    """(path, open read-only descriptor, whether a live job holds it) of each
    job file; the caller closes the descriptors."""
    folder = jobs_path(results_dir)
    try:
        names = sorted(os.listdir(folder))
    except (FileNotFoundError, NotADirectoryError):
        return
    for name in names:
        if not name.endswith(".json"):
            continue
        try:
            fd = os.open(folder / name, os.O_RDONLY | os.O_CLOEXEC | os.O_NOFOLLOW)
        except (FileNotFoundError, IsADirectoryError):
            continue  # a job that ended meanwhile
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                continue  # not a file a job made
            raise
        if _try_lock(fd, fcntl.LOCK_SH):
            fcntl.flock(fd, fcntl.LOCK_UN)
            yield folder / name, fd, False
        else:
            yield folder / name, fd, True


def live_jobs(results_dir: str | os.PathLike) -> list[dict]:
    """What each live job of `results_dir` wrote about itself (pid, host,
    started, command), by its file's name where it could write nothing.
    Decided by the locks, so the files killed jobs left do not count."""
    found = []
    for path, fd, live in _job_files(results_dir):
        try:
            if live:
                info = _read_info(fd) or {"pid": path.name.split("@", 1)[0]}
                found.append(info)
        finally:
            os.close(fd)
    return found


def remove_stale_jobs(results_dir: str | os.PathLike) -> None:
    """Remove the files of jobs that have ended (a killed job leaves its
    file); only the workflow that holds the folder calls this."""
    os.makedirs(jobs_path(results_dir), exist_ok=True)
    for path, fd, live in _job_files(results_dir):
        try:
            if not live:
                path.unlink(missing_ok=True)
        finally:
            os.close(fd)


def _start_time(pid: int) -> str:
    """When process `pid` started, in clock ticks since boot (field 22 of
    /proc/<pid>/stat), which tells it from a later process given the same
    pid; '' where there is no /proc."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return ""


# the job file of this process: (descriptor, path), kept open for its life
_JOB: list[tuple[int, Path]] = []


def join_workflow(command: str) -> bool:
    """In a stage command that a workflow run started (its environment names
    the folder, `hold`): hold the folder for this process's life, and stop
    the command once the workflow's process is gone; ConfigError naming the
    folder when it cannot register, or when the workflow has ended already.
    Whether this process is such a job (False outside a workflow run)."""
    folder = os.environ.get(ENV_FOLDER)
    if not folder:
        return False
    if _JOB:
        return True
    shown = _shown(folder)
    path = jobs_path(folder) / f"{os.getpid()}@{socket.gethostname()}.json"
    try:
        os.makedirs(path.parent, exist_ok=True)
        # a new file: one a killed job left with this pid, or any other name
        # put here (a link), is never opened, let alone written through
        path.unlink(missing_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC | os.O_NOFOLLOW, 0o644)
    except OSError as exc:
        raise ConfigError(shown, f"cannot register this job in {path.parent}: {exc.strerror or exc}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        # without locks (the workflow found the folder's file system has
        # them; a cluster node may mount it otherwise) the job runs unheld
        if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS):
            os.close(fd)
            raise ConfigError(shown, f"cannot lock {path}: {exc.strerror or exc}") from None
    _JOB.append((fd, path))
    owner = os.getpid()
    # a forked child (pipelines/chunk.py) shares the lock and leaves by os._exit, never through here
    atexit.register(_leave, owner)
    info = _own_info() | {"command": command}
    try:
        os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
    except OSError:
        pass  # a full disk: the lock holds without the details
    # registered first: a run that starts after the workflow died sees this
    # job, or this job sees the workflow gone, whichever comes first
    watched = _workflow_process(os.environ.get(ENV_WORKFLOW, ""))
    if watched is None:
        return True
    pid, pidfd = watched
    if pidfd is None:
        raise ConfigError(shown, f"the workflow run that started this job (pid {pid}) has ended; not starting")
    threading.Thread(target=_watch, args=(pid, pidfd, shown), name="workflow-watchdog", daemon=True).start()
    return True


def _leave(owner: int) -> None:
    if os.getpid() != owner:
        return
    while _JOB:
        fd, path = _JOB.pop()
        try:
            path.unlink(missing_ok=True)
        except OSError:
            pass
        os.close(fd)


def _workflow_process(text: str) -> tuple[int, int | None] | None:
    """(pid, a pidfd of it, or None when it has ended) of the workflow
    process "<host> <pid> <start>" names; None when it runs on another host
    or cannot be watched (no pidfd_open: this is not Linux)."""
    parts = text.split()
    if len(parts) < 2 or parts[0] != socket.gethostname() or not parts[1].isdigit():
        return None
    pid = int(parts[1])
    start = parts[2] if len(parts) > 2 else ""
    if not hasattr(os, "pidfd_open"):
        return None
    try:
        pidfd = os.pidfd_open(pid)
    except ProcessLookupError:
        return pid, None
    except OSError:
        return None
    if start and _start_time(pid) != start:  # the pid belongs to another process now
        os.close(pidfd)
        return pid, None
    return pid, pidfd


def _watch(pid: int, pidfd: int, shown: str) -> None:
    """The watchdog thread: once process `pid` has ended (its pidfd turns
    readable), stop this command as Snakemake would (SIGTERM in the main
    thread, whose handler ends it and removes its temporaries), and kill it
    if it has not ended after _STOP_GRACE seconds."""
    poller = select.poll()
    poller.register(pidfd, select.POLLIN)
    poller.poll()
    log.error("error: %s: the workflow run that started this job (pid %d) has ended; stopping", shown, pid)
    main = threading.main_thread().ident
    if main is not None:
        signal.pthread_kill(main, signal.SIGTERM)
    time.sleep(_STOP_GRACE)
    os.kill(os.getpid(), signal.SIGKILL)


def configured_results() -> list[str]:
    """The `results:` folders of pipelines/config*.yaml (the default, CI and
    full configurations), or DEFAULT_RESULTS when they cannot be read."""
    try:
        import yaml

        found = []
        for path in sorted(CONFIG_DIR.glob("config*.yaml")):
            cfg = yaml.safe_load(path.read_text())
            if isinstance(cfg, dict) and isinstance(cfg.get("results"), str) and cfg["results"] not in found:
                found.append(cfg["results"])
        return found or list(DEFAULT_RESULTS)
    except Exception:
        return list(DEFAULT_RESULTS)


USAGE = "usage: python -m mrslam.pipelines.results_lock check [RESULTS_DIR...]"


def main(argv: list[str] | None = None) -> int:
    """`check [RESULTS_DIR...]`: exit 2, with one line per folder, when a
    live workflow run holds any of the folders (default: the configured
    ones); 0 when all are free."""
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] != "check" or any(a.startswith("-") for a in argv[1:]):
        log.error("%s", USAGE)
        return 1
    held = 0
    for folder in argv[1:] or configured_results():
        try:
            info = holder(folder)
        except ConfigError as exc:
            log.error("%s", exc)
            return 1
        except OSError as exc:
            log.error("%s: cannot check the lock: %s", _shown(folder), exc.strerror or exc)
            return 1
        if info is not None:
            held += 1
            log.error(
                "%s: in use by a running workflow (%s); not unlocking: wait for it to finish, or stop it first",
                _shown(folder),
                describe(info),
            )
            continue
        try:
            jobs = live_jobs(folder)
        except OSError as exc:
            log.error("%s: cannot check its jobs: %s", _shown(folder), exc.strerror or exc)
            return 1
        if jobs:
            held += 1
            log.error(
                "%s: a job whose workflow run has ended still runs (%s); not unlocking: "
                "wait for it to end, or stop it first",
                _shown(folder),
                _jobs_text(jobs),
            )
    return 2 if held else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit(130)
    except Exception as exc:  # one line, never a traceback: this runs from `make unlock`
        log.error("results_lock: %s: %s", type(exc).__name__, exc)
        sys.exit(1)
