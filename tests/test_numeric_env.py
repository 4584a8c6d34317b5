"""The stages' NumPy kernels are the same on every machine with AVX2
(`pipelines/numeric_env.py`; docs/workflow.md, "Same numbers on every machine")."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import numpy as np
import pytest

from mrslam.pipelines import numeric_env

CHILD = """
import json, os, sys
import mrslam.pipelines.cli
from numpy._core import _multiarray_umath as umath
from mrslam.pipelines import numeric_env
print(json.dumps({"env": os.environ.get(numeric_env.ENV),
                  "off": [f for f in numeric_env.DISABLED if umath.__cpu_features__.get(f)],
                  "in_use": numeric_env.simd_in_use()}))
"""


pytestmark = pytest.mark.skipif(
    platform.machine().lower() not in ("x86_64", "amd64"), reason="the pinned targets are x86-64's"
)


def _child(env: dict[str, str]) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def test_the_entry_point_turns_the_avx512_kernels_off_before_numpy_loads():
    env = {k: v for k, v in os.environ.items() if k != numeric_env.ENV}
    got = _child(env)
    assert got["env"] == " ".join(numeric_env.DISABLED)
    assert got["off"] == []
    assert not set(got["in_use"]) & set(numeric_env.DISABLED)


def test_a_users_own_setting_is_kept():
    env = {k: v for k, v in os.environ.items() if k != numeric_env.ENV} | {numeric_env.ENV: "AVX512_SPR"}
    assert _child(env)["env"] == "AVX512_SPR"


def test_every_dispatch_target_above_avx2_is_named():
    # a NumPy upgrade that adds a target (a new AVX-512 level) must add it here too
    from numpy._core import _multiarray_umath as umath

    above = [t for t in umath.__cpu_dispatch__ if t not in ("X86_V2", "X86_V3")]
    assert sorted(above) == sorted(numeric_env.DISABLED), np.__version__


def test_the_test_process_runs_the_pinned_kernels_too():
    assert not set(numeric_env.simd_in_use()) & set(numeric_env.DISABLED)
