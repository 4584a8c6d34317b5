"""NumPy chooses its SIMD kernels by the CPU when it is imported, and its
AVX-512 kernels round some functions differently in the last bits; a
scan match then settles elsewhere and a discrete decision flips, so two
machines gave two reports from the same inputs (docs/workflow.md, "Same numbers on
every machine"). `pin` turns those kernels off for every stage process;
it must run before NumPy is imported, which importing
`mrslam.pipelines` ensures for the `cli` entry point."""

from __future__ import annotations

import os
import platform
import sys

ENV = "NPY_DISABLE_CPU_FEATURES"
# NumPy's dispatch targets above X86_V3 (AVX2 and FMA): every target of the
# pinned NumPy's build from X86_V4 up
DISABLED = ("X86_V4", "AVX512_ICL", "AVX512_SPR")


def pin() -> None:
    """Sets the variable unless the user set it or NumPy is loaded already
    (then `simd_in_use` in the run record shows what was used); x86-64
    only, the targets are its."""
    if platform.machine().lower() in ("x86_64", "amd64") and "numpy" not in sys.modules:
        os.environ.setdefault(ENV, " ".join(DISABLED))


def simd_in_use() -> list[str]:
    """NumPy's dispatch targets this process runs, for the run record."""
    from numpy._core import _multiarray_umath as umath  # type: ignore[attr-defined]

    features = umath.__cpu_features__
    return [name for name in umath.__cpu_dispatch__ if features.get(name)]
