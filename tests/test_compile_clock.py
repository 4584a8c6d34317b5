"""Phase timings exclude numba compilation, whatever the cache holds."""

import time

import numba
import numpy as np

from mrslam.algorithms.compile_clock import compile_seconds
from mrslam.algorithms.interface import PhaseTimer


def test_first_call_compile_time_goes_to_the_clock_not_the_phase():
    # a kernel defined here, never cached: its first call compiles
    @numba.njit(cache=False)
    def kernel(x):
        s = 0.0
        for v in x:
            s += np.sin(v) * np.cos(v)
        return s

    timer = PhaseTimer()
    c0 = time.perf_counter(), compile_seconds()
    with timer.phase("work"):
        kernel(np.arange(10.0))
        time.sleep(0.05)
    wall = time.perf_counter() - c0[0]
    compiled = compile_seconds() - c0[1]
    assert compiled > 0.02  # a numba compilation takes tens of ms at least
    assert 0.05 <= timer.totals["work"] < wall - compiled + 0.01
    # a second call compiles nothing
    c1 = compile_seconds()
    with timer.phase("again"):
        kernel(np.arange(10.0))
    assert compile_seconds() == c1


def test_the_clock_does_not_import_numba(tmp_path):
    import subprocess
    import sys

    code = (
        "import sys\nfrom mrslam.algorithms.interface import PhaseTimer\nt = PhaseTimer()\n"
        "with t.phase('x'):\n    pass\nprint('numba' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
