"""Seconds this process has spent compiling numba kernels.

A kernel is compiled on its first call unless numba's on-disk cache already
holds it, so the same run takes seconds longer on a fresh clone than on a
warm one. Phase timings subtract this clock, so that they measure the
algorithm and not the state of the cache; the compile time itself is
reported on its own (`time.jit_compile_s`).
"""

from __future__ import annotations

import sys
import time

_state = {"total": 0.0, "depth": 0, "t0": 0.0, "installed": False}


def _install() -> None:
    from numba.core import event

    class _Clock(event.Listener):
        # compilations nest (a kernel compiles the kernels it calls): only
        # the outermost one is timed
        def on_start(self, ev):
            if _state["depth"] == 0:
                _state["t0"] = time.perf_counter()
            _state["depth"] += 1

        def on_end(self, ev):
            _state["depth"] -= 1
            if _state["depth"] == 0:
                _state["total"] += time.perf_counter() - _state["t0"]

    event.register("numba:compile", _Clock())
    _state["installed"] = True


def compile_seconds() -> float:
    """Cumulative compile time so far, counting an unfinished compilation up
    to now (a phase may end inside one only if it raises).

    Zero until something has imported numba: importing it here would add
    numba's memory to the peak of methods that never use it. Methods
    import their kernels before they are timed, so the clock is running
    before their first compilation."""
    if not _state["installed"]:
        if "numba" not in sys.modules:
            return 0.0
        _install()
    running = time.perf_counter() - _state["t0"] if _state["depth"] else 0.0
    return _state["total"] + running
