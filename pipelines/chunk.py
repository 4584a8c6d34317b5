"""Several stage calls in one job: a chunk of seeds of one method on one
dataset (docs/workflow.md, "Chunks of seeds").

The job's process imports the stage (and the method's module) once; each
call then runs in a child forked from it, so that no state is carried from
one seed to the next and each has its own peak-RSS counter, without paying
the interpreter's start, the imports and the reading of a shared input
again. Each child
writes its messages to its own log. The first failing call ends the job
with its status and one line naming its log; the calls after it do not
run, and Snakemake removes the job's outputs, so that no chunk is ever
half complete (the workflow then puts back those of the last complete
run, pipelines/keep_outputs.py).
"""

from __future__ import annotations

import logging
import os
import re
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

logger = logging.getLogger(__name__)

# the last line of a chunk job's log (run_each writes it, read_summary reads it)
SUMMARY = "chunk of {calls}: {total:.2f} s CPU, {parent:.2f} s of it before and between the calls"
_SUMMARY = re.compile(r"chunk of (\d+): ([0-9.]+) s CPU, ([0-9.]+) s of it before and between the calls")


def read_summary(log: Path) -> tuple[int, float, float] | None:
    """(calls, CPU seconds of the job with its children, of which the job's
    own process) from a chunk job's log, or None when it has no such line."""
    try:
        found = _SUMMARY.findall(Path(log).read_text(errors="replace"))
    except OSError:
        return None
    if not found:
        return None
    calls, total, parent = found[-1]
    return int(calls), float(total), float(parent)


def _last_line(log: Path) -> str:
    try:
        lines = [ln for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return "no log"
    return lines[-1] if lines else "no message"


def _child(call: Callable[[], int], log: Path) -> int:
    """In the forked child: stderr to `log`, run, the exit status."""
    log.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
    sys.stderr.flush()
    os.dup2(fd, 2)
    os.close(fd)
    # whatever sys.stderr was (a test's capture, say), it is the log now
    sys.stderr = open(2, "w", buffering=1, closefd=False)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    try:
        status = call()
    except SystemExit as exc:
        status = exc.code if isinstance(exc.code, int) else 1
    except BaseException:
        import traceback

        traceback.print_exc()
        status = 1
    sys.stdout.flush()
    sys.stderr.flush()
    return status


def run_each(calls: Sequence[tuple[str, Callable[[], int], Path]]) -> int:
    """Run each (label, call, log) in a forked child, one after the other;
    0 when every call returned 0, else the failing call's status (its
    label and the last line of its log on stderr)."""
    current = {"pid": 0}

    def forward(signum, _frame):
        if current["pid"]:
            os.kill(current["pid"], signum)
        raise SystemExit(128 + signum)

    old = {s: signal.signal(s, forward) for s in (signal.SIGTERM, signal.SIGINT)}
    children_cpu = 0.0
    try:
        for label, call, log in calls:
            t0 = time.perf_counter()
            sys.stdout.flush()
            sys.stderr.flush()
            pid = os.fork()
            if pid == 0:
                os._exit(_child(call, Path(log)))
            current["pid"] = pid
            _, wait_status, usage = os.wait4(pid, 0)
            current["pid"] = 0
            status = os.waitstatus_to_exitcode(wait_status)
            cpu = usage.ru_utime + usage.ru_stime
            children_cpu += cpu
            if status != 0:
                why = f"killed by signal {-status}" if status < 0 else _last_line(Path(log))
                logger.error("error: %s: %s: %s", log, label, why)
                return status if status > 0 else 1
            logger.info("%s: done in %.1f s, %.2f s CPU (log %s)", label, time.perf_counter() - t0, cpu, log)
        # the job's process since it started: interpreter, imports, shared inputs
        end = os.times()
        parent = end.user + end.system
        summary = SUMMARY.format(calls=len(calls), total=parent + children_cpu, parent=parent)
        # the job's CPU for the end table (progress.py reads this line back from the job's log)
        logger.info("%s", summary)
        return 0
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def seed_chunks(seeds: Sequence[int], claim_seeds: Sequence[int], size: int) -> list[tuple[int, ...]]:
    """The chunks the seeds of every run fall into: `seeds` cut into runs of
    `size`, then the claim seeds beyond them likewise. A run's seeds are
    either `seeds` or `seeds` and `claim_seeds` (`common.smk`, `seeds_of`),
    so each run's seeds are a union of whole chunks, and adding claim seeds
    adds chunks without changing the earlier ones."""
    if size < 1:
        raise ValueError(f"chunk size must be >= 1, got {size}")
    base = sorted(set(seeds))
    extra = sorted(set(claim_seeds) - set(base))
    return [tuple(part[i : i + size]) for part in (base, extra) for i in range(0, len(part), size)]


def chunk_label(chunk: Sequence[int]) -> str:
    """`seeds_<first>_<last>`: unique among the chunks of `seed_chunks`."""
    return f"seeds_{chunk[0]}_{chunk[-1]}"
