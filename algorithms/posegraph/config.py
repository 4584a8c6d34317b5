"""The method's flat `params` mapping, checked, with defaults per sensor.

Defaults differ where the sensors do: MRCLAM-like landmark data have 67 Hz
odometry and a noisy range-bearing camera, so nodes are sparser and
measurement noise larger than for a laser robot. Unknown keys are an error,
so a typo cannot fall back to a default silently.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping

import numpy as np

from mrslam.core.motion_model import OdometryNoise
from mrslam.algorithms.params import ParamError, coerce, settings

from .backend import KERNELS, SOLVERS, SolverSettings
from .encounters import EncounterNoise, MergeRule
from .frontend import CommonParams
from .landmark_graph import LandmarkParams
from .laser_graph import LoopParams, SequentialParams
from .scan_match import MatchSettings
from .timeline import KeyframeRule

SENSORS = ("auto", "laser", "landmarks")

COMMON = {
    "solver": "batch",
    "sensor": "auto",
    "odom_noise": [0.05, 0.05, 0.05, 0.05],     # motion model a1..a4
    "odom_floor": [0.002, 0.002, 0.002],
    "detection_kernel": "huber", "detection_k": 1.345,
    "merge_min_points": 3, "merge_min_spread": 1.0, "merge_inlier": 0.3, "merge_window": 60.0,
    "batch_growth": 1.5,
    "max_iterations": 100,
    "landmark_kernel": "huber", "landmark_k": 1.345,
}
LASER = {
    "keyframe_distance": 0.3, "keyframe_angle": 0.3, "keyframe_period": float("inf"), "merge_dt": 0.1,
    "detection_sigma": [0.05, 0.02, 0.05],          # range m, bearing rad, heading rad
    "landmark_sigma": [0.05, 0.1],                  # bearing rad, range m
    "isam2_period": 0.0, "relinearize_threshold": 0.05, "relinearize_skip": 5,
    "usable_range": 20.0, "local_map": 5, "sequential_min_inliers": 0.4,
    "loop_every": 2, "loop_radius": 4.0, "loop_min_path": 5.0, "loop_candidates": 2,
    "loop_window_xy": 1.0, "loop_window_theta": 0.35, "loop_min_inliers": 0.6,
    "loop_max_ambiguity": 0.85, "loop_kernel": "cauchy", "loop_k": 3.0,
    "grid": True,                                   # occupancy grid from the smoothed poses
    "grid_resolution": 0.05,
}
LANDMARKS = {
    "keyframe_distance": 0.3, "keyframe_angle": 0.3, "keyframe_period": 5.0, "merge_dt": 0.5,
    "detection_sigma": [0.15, 0.05, 0.05],
    "landmark_sigma": [0.05, 0.15],
    # landmarks seen by every robot sit at the root of the Bayes tree;
    # relinearising them at iSAM2's default threshold redoes the whole tree
    "isam2_period": 2.0, "relinearize_threshold": 0.1, "relinearize_skip": 10,
}


def sensor_of(dataset, wanted: str) -> str:
    if wanted not in SENSORS:
        raise ValueError(f"sensor {wanted!r} is not one of {SENSORS}")
    if wanted != "auto":
        return wanted
    robots = dataset.robots.values()
    return "laser" if all(rs.scans is not None for rs in robots) else "landmarks"


def _hint(default):
    """The type a key's value must have: its defaults' (a list default is a
    list of that many numbers)."""
    if isinstance(default, list):
        return tuple[(float,) * len(default)]
    return type(default)


def check(params: Mapping[str, Any] | None) -> dict[str, Any]:
    """`params` with every key known, of its default's type and, for the
    choices, one of them (`algorithms.params`: errors name the key)."""
    params = settings(params)
    known = COMMON | LASER | LANDMARKS
    for key, value in params.items():
        if key not in known:
            raise ParamError(key, f"unknown parameter (known: {', '.join(sorted(known))})")
        value = coerce(_hint(known[key]), value, key)
        # every number here is a noise level, a count, a distance or a period
        numbers = value if isinstance(value, tuple) else (value,)
        if not isinstance(value, (bool, str)) and any(v < 0 for v in numbers):
            raise ParamError(key, f"must be >= 0, got {list(numbers) if isinstance(value, tuple) else value}")
        if key == "max_iterations" and value < 1:
            raise ParamError(key, f"must be >= 1, got {value}")
    choices = {"solver": SOLVERS, "sensor": SENSORS, "detection_kernel": KERNELS, "landmark_kernel": KERNELS,
               "loop_kernel": KERNELS}
    for key, allowed in choices.items():
        if key in params and params[key] not in allowed:
            raise ParamError(key, f"must be one of {', '.join(map(repr, allowed))}, got {params[key]!r}")
    return params


def resolve(params: Mapping[str, Any] | None, sensor: str) -> dict[str, Any]:
    params = check(params)
    defaults = COMMON | (LASER if sensor == "laser" else LANDMARKS)
    return defaults | {k: v for k, v in params.items() if k in defaults}


def _vec(p, key, n) -> list[float]:
    v = [float(x) for x in np.atleast_1d(p[key])]
    if len(v) != n:
        raise ValueError(f"{key}: expected {n} numbers, got {p[key]!r}")
    return v


def common_params(p: dict) -> CommonParams:
    r, b, h = _vec(p, "detection_sigma", 3)
    return CommonParams(
        solver=p["solver"],
        keyframe=KeyframeRule(distance=float(p["keyframe_distance"]), angle=float(p["keyframe_angle"]),
                              period=float(p["keyframe_period"]), merge_dt=float(p["merge_dt"])),
        odom_noise=OdometryNoise(*_vec(p, "odom_noise", 4)),
        odom_floor=tuple(_vec(p, "odom_floor", 3)),
        encounter=EncounterNoise(range=r, bearing=b, heading=h, kernel=p["detection_kernel"],
                                 k=float(p["detection_k"])),
        merge=MergeRule(min_points=int(p["merge_min_points"]), min_spread=float(p["merge_min_spread"]),
                        inlier=float(p["merge_inlier"]), window=float(p["merge_window"])),
        period=float(p["isam2_period"]),
        batch_growth=float(p["batch_growth"]),
        solver_settings=SolverSettings(max_iterations=int(p["max_iterations"]),
                                       relinearize_threshold=float(p["relinearize_threshold"]),
                                       relinearize_skip=int(p["relinearize_skip"])),
    )


def landmark_params(p: dict) -> LandmarkParams:
    bearing, rng = _vec(p, "landmark_sigma", 2)
    return LandmarkParams(bearing_sigma=bearing, range_sigma=rng, kernel=p["landmark_kernel"],
                          k=float(p["landmark_k"]))


def laser_params(p: dict) -> tuple[MatchSettings, SequentialParams, LoopParams]:
    ms = replace(MatchSettings(), usable_range=float(p["usable_range"]))
    seq = replace(SequentialParams(), local_map=int(p["local_map"]), min_inliers=float(p["sequential_min_inliers"]))
    loop = replace(LoopParams(), every=int(p["loop_every"]), radius=float(p["loop_radius"]),
                   min_path=float(p["loop_min_path"]), candidates=int(p["loop_candidates"]),
                   window_xy=float(p["loop_window_xy"]), window_theta=float(p["loop_window_theta"]),
                   min_inliers=float(p["loop_min_inliers"]), max_ambiguity=float(p["loop_max_ambiguity"]),
                   kernel=p["loop_kernel"], k=float(p["loop_k"]))
    return ms, seq, loop
