"""Baseline `odometry`: dead reckoning.

With `init: oracle` (the default) every robot's odometry is placed in the
team frame at its TRUE initial pose relative to robot 1, which the runner
passes in `params["initial_poses"]`; the result is labelled
oracle-initialised, because no real method knows those poses. With
`init: none` each robot stays in its own odom frame (`frame="per_robot"`),
the honest baseline for unknown initial poses.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrslam.algorithms.interface import Merge, MethodDeclaration, MethodResult, PhaseTimer
from mrslam.algorithms.params import load
from mrslam.core.se2 import between, compose
from mrslam.core.streams import Dataset, Poses

INIT = ("oracle", "none")


@dataclass(frozen=True)
class OdometryParams:
    init: str = "oracle"

    def __post_init__(self):
        if self.init not in INIT:
            raise ValueError(f"init must be one of {INIT}, got {self.init!r}")


def parse_params(params: Mapping[str, Any] | None) -> OdometryParams:
    return load(OdometryParams, params)


def run(dataset: Dataset, params: dict, seed: int) -> MethodResult:
    del seed  # deterministic
    timer = PhaseTimer()
    init = parse_params(params).init
    trajectories = {}
    merges = []
    with timer.phase("dead_reckoning"):
        if init == "oracle":
            starts = params["initial_poses"]
            first = dataset.robot_names()[0]
            for r in dataset.robot_names():
                odom = dataset.robots[r].odom
                start = between(starts[first], starts[r])
                pose = compose(np.broadcast_to(start, odom.pose.shape), odom.pose)
                trajectories[r] = Poses(t=odom.t, pose=pose)
                merges.append(Merge(robot=r, t=float(odom.t[0]), start_in_common=start, via="oracle"))
            frame, labels = "common", ["oracle-initialised"]
        else:
            for r in dataset.robot_names():
                odom = dataset.robots[r].odom
                trajectories[r] = Poses(t=odom.t, pose=odom.pose)
            frame, labels = "per_robot", []
    return MethodResult(
        trajectories=trajectories,
        frame=frame,
        merges=merges[1:],
        frame_origin=dataset.robot_names()[0] if frame == "common" else None,
        phases=timer.totals,
        phases_cpu=timer.cpu,
        deferred=timer.deferred,
        labels=labels,
    )


METHOD = MethodDeclaration("odometry", parse_params, run, oracle_inputs=("initial_poses",))
