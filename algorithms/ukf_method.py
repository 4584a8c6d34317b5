"""Method `ukf`: multi-robot SLAM with the unscented Kalman filter of
Dong, Lee, Han, "Multi-robot SLAM based on Enhanced UKF".

`init: oracle` is the paper's known-initial-poses case (the runner passes
the true start poses in `params["initial_poses"]`; the result is labelled
oracle-initialised); `init: encounter` the unknown-initial-poses case,
merging robots when they meet. Other parameters: `ukf.params.SlamParams`.
"""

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
    return run_method("ukf", dataset, params)
