"""Helpers shared by the tests: where the real data sets are, and small
synthetic datasets (`rbpf_world`, `hybrid_room` and `landmark_world` hold
the larger synthetic worlds)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mrslam.core.streams import (
    Dataset,
    GridMap,
    LandmarkMap,
    LandmarkObservations,
    Odometry,
    Poses,
    RobotDetections,
    RobotStreams,
    Scans,
)
from mrslam.datasets import registry

# A test that needs one of these module fixtures takes over 10 s alone (a
# workflow run, the conversion of the real data sets, two simulations):
# conftest marks it `slow`.
SLOW_FIXTURES = {"first_run", "converted", "mcaps"}


def find_data_root() -> Path | None:
    """The mirror of the real data sets (docs/datasets.md, "Data root":
    MRSLAM_DATA_ROOT, else the repository's data/), or None if it holds
    neither radish/ nor mrclam/."""
    return registry.data_root_holding("radish") or registry.data_root_holding("mrclam")


def toy_robot(name: str, n: int = 50, rng: np.random.Generator | None = None, beams: int = 37) -> RobotStreams:
    rng = rng or np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 10, n)) + np.arange(n) * 1e-3
    pose = np.column_stack([rng.normal(size=n), rng.normal(size=n), rng.uniform(-np.pi, np.pi, n)])
    k = max(n // 5, 1)
    return RobotStreams(
        name=name,
        odom=Odometry(t=t, pose=pose, twist=rng.normal(size=(n, 2))),
        scans=Scans(
            t=t,
            ranges=rng.uniform(0.1, 10, (n, beams)).astype(np.float32),
            angle_min=-np.pi / 2,
            angle_increment=np.pi / (beams - 1),
            range_min=0.0,
            range_max=10.0,
        ),
        ground_truth=Poses(t=t, pose=pose + 0.01),
        landmarks=LandmarkObservations(
            t=t[:k], landmark_id=np.arange(k), range=rng.uniform(1, 5, k), bearing=rng.uniform(-1, 1, k)
        ),
        detections=RobotDetections(
            t=t[:k],
            robot=np.full(k, 1),
            range=rng.uniform(1, 5, k),
            bearing=rng.uniform(-1, 1, k),
            heading=np.where(np.arange(k) % 2, np.nan, 0.5),
        ),
    )


def toy_dataset(robots: int = 2, seed: int = 0) -> Dataset:
    rng = np.random.default_rng(seed)
    rs = {f"robot{k}": toy_robot(f"robot{k}", rng=rng) for k in range(1, robots + 1)}
    return Dataset(
        name="toy",
        robots=rs,
        landmark_map=LandmarkMap(
            landmark_id=np.array([6, 7, 9]), xy=rng.normal(size=(3, 2)), sd=np.abs(rng.normal(size=(3, 2))) * 1e-3
        ),
        grid_map=GridMap(occupancy=rng.integers(-1, 2, (6, 9)), origin=(-1.0, -2.0), resolution=0.05),
        metadata={"citation": "a test", "protocol": "{}"},
    )
