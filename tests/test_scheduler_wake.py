"""One pending scheduler wake-up (pipelines/scheduler_wake.py)."""

from __future__ import annotations

import threading
import time

from mrslam.pipelines import scheduler_wake


class _Scheduler:
    """The two things of Snakemake's JobScheduler the patch touches."""

    def __init__(self):
        self._open_jobs = threading.Semaphore(0)

    def _schedule_reevalutation(self, delay):  # upstream: a new timer every call
        threading.Timer(delay, self._open_jobs.release).start()


def _timers():
    """The patch's timers alive now (another test's are not counted)."""
    return [
        t
        for t in threading.enumerate()
        if isinstance(t, threading.Timer) and t.is_alive() and "_reevaluate_once" in t.function.__qualname__
    ]


def _patched():
    cls = type("Scheduler", (_Scheduler,), {})
    assert scheduler_wake.install(cls)
    return cls()


def test_passes_in_a_row_leave_one_daemon_timer():
    s = _patched()
    for _ in range(50):
        s._schedule_reevalutation(0.2)
    pending = [t for t in _timers() if t.function.__closure__[0].cell_contents is s]
    assert len(pending) == 1 and pending[0].daemon
    assert s._open_jobs.acquire(timeout=2.0)
    # one wake-up for the 50 passes, not 50
    assert not s._open_jobs.acquire(timeout=0.4)


def test_the_pass_a_wake_up_starts_schedules_the_next():
    s = _patched()
    wakes = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < 1.0:
        s._schedule_reevalutation(0.05)
        if s._open_jobs.acquire(timeout=0.5):
            wakes += 1
    # a chain that keeps going (a loaded machine may stretch each turn), at
    # most one wake-up per timespan
    assert 3 <= wakes <= 21


def test_upstream_chain_multiplies_and_the_patch_does_not():
    """What the patch is for: passes woken by something else (a finished
    job) each start a timer of their own upstream."""
    upstream, patched = _Scheduler(), _patched()
    for s in (upstream, patched):
        for _ in range(20):
            s._schedule_reevalutation(0.1)
    time.sleep(0.4)
    woken = {}
    for name, s in (("upstream", upstream), ("patched", patched)):
        n = 0
        while s._open_jobs.acquire(timeout=0.05):
            n += 1
        woken[name] = n
    assert woken == {"upstream": 20, "patched": 1}


def test_installs_on_the_pinned_snakemake(monkeypatch):
    from snakemake.scheduling.job_scheduler import JobScheduler

    monkeypatch.setattr(JobScheduler, "_schedule_reevalutation", JobScheduler._schedule_reevalutation)
    assert scheduler_wake.install()
    assert JobScheduler._schedule_reevalutation is scheduler_wake._reevaluate_once


def test_leaves_another_scheduler_alone():
    cls = type("Other", (), {})
    assert not scheduler_wake.install(cls)
    assert not hasattr(cls, "_schedule_reevalutation")
