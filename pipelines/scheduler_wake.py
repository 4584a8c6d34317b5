"""One pending wake-up of Snakemake's scheduler, not one per loop.

Snakemake 9's job scheduler, with its default job rate limit (100 jobs a
second), starts a one-second timer on every pass of its loop that wakes the
loop again, and every finished job wakes it too: each wake-up that is not a
timer's adds a timer chain of its own, so after N finished jobs the loop runs
about N times a second, each pass statting the inputs of every ready job.
Over the data-root reproduction (335 jobs, 70 min) that was most of the 15 %
of the run's CPU outside any job (docs/workflow.md, "Snakemake's own CPU";
the same behaviour is upstream's snakemake/snakemake#3744).

`install()` replaces the scheduler's timer with one that is started only
when none is pending, and is a daemon, so that the process does not wait
for it at exit. The rate limiter keeps its guarantee: after every pass a
wake-up comes within its timespan.
"""

from __future__ import annotations

import threading

_PENDING = "_mrslam_wake_pending"


def _reevaluate_once(scheduler, delay: float) -> None:
    """The scheduler's `_schedule_reevalutation`, with at most one timer
    pending (started from the scheduler's own thread only)."""
    if getattr(scheduler, _PENDING, False):
        return
    setattr(scheduler, _PENDING, True)

    def wake():
        # cleared before the release, so the pass it wakes may start the next
        setattr(scheduler, _PENDING, False)
        scheduler._open_jobs.release()

    timer = threading.Timer(delay, wake)
    timer.daemon = True
    timer.start()


def install(scheduler_class=None) -> bool:
    """Patch `scheduler_class` (Snakemake's JobScheduler by default); False,
    leaving it alone, when it has no such method (another Snakemake)."""
    if scheduler_class is None:
        from snakemake.scheduling.job_scheduler import JobScheduler

        scheduler_class = JobScheduler
    if not callable(getattr(scheduler_class, "_schedule_reevalutation", None)):
        return False
    scheduler_class._schedule_reevalutation = _reevaluate_once
    return True
