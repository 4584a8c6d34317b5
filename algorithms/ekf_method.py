"""Method `ekf`: the EKF twin of `ukf` (same models, state layout, data
association and merge; analytic Jacobians instead of sigma points), so
that a comparison shows what the unscented transform buys."""

from __future__ import annotations

from mrslam.algorithms.interface import MethodResult
from mrslam.algorithms.params import load
from mrslam.algorithms.ukf.method_result import run_method
from mrslam.algorithms.ukf.params import SlamParams
from mrslam.core.streams import Dataset

ORACLE_INPUTS = ("initial_poses",)
REQUIRES = ("landmarks",)


def parse_params(params) -> SlamParams:
    return load(SlamParams, params)


def run(dataset: Dataset, params: dict, seed: int) -> MethodResult:
    del seed  # deterministic
    return run_method("ekf", dataset, params)
