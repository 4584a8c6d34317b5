"""A toy method, declared as an adapter module `algorithms/<package>/method.py`
would be: what adding a method takes (one module like this one, plus its
line in `registry.METHODS`; tests/test_method_registry.py adds the line).

It places every robot at its odometry scaled by `scale` (1 by default), each
in its own start frame, and says so in its notes."""

from __future__ import annotations

from dataclasses import dataclass

from mrslam.algorithms.interface import MethodDeclaration, MethodResult, PhaseTimer
from mrslam.algorithms.params import load
from mrslam.core.streams import Dataset, Poses


@dataclass(frozen=True)
class ToyParams:
    scale: float = 1.0

    def __post_init__(self):
        if not self.scale > 0:
            raise ValueError(f"scale must be > 0, got {self.scale!r}")


def parse_params(params) -> ToyParams:
    return load(ToyParams, params)


def run(dataset: Dataset, params: dict, seed: int) -> MethodResult:
    del seed  # deterministic
    p = parse_params(params)
    timer = PhaseTimer()
    trajectories = {}
    with timer.phase("scaling"):
        for name in dataset.robot_names():
            odom = dataset.robots[name].odom
            pose = odom.pose.copy()
            pose[:, :2] *= p.scale
            trajectories[name] = Poses(t=odom.t, pose=pose)
    return MethodResult(
        trajectories=trajectories,
        frame="per_robot",
        phases=timer.totals,
        phases_cpu=timer.cpu,
        notes=[f"odometry scaled by {p.scale}"],
    )


METHOD = MethodDeclaration("toy", parse_params, run, requires=("landmarks",))
