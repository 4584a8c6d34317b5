"""Shared fixtures: where the real data sets are (`helpers.find_data_root`);
the `slow` mark for the tests that need a fixture over 10 s. Tests run with
the stages' NumPy kernels (`pipelines/numeric_env.py`)."""

from __future__ import annotations

from pathlib import Path

import pytest

import mrslam.pipelines  # noqa: F401  (before NumPy: pins its kernels)

from helpers import SLOW_FIXTURES, find_data_root


@pytest.fixture(scope="session")
def data_root() -> Path:
    """The mirror of the real data sets; tests that need it are skipped,
    with the reason, on machines that do not have it."""
    root = find_data_root()
    if root is None:
        pytest.skip("no data root: set MRSLAM_DATA_ROOT to the real data sets")
    return root


def pytest_collection_modifyitems(items):
    for item in items:
        if SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
