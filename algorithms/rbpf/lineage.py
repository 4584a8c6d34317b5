"""Who descends from whom: the poses of every particle at each processed
scan, and the resampling choices in between, so that the trajectory of any
final particle can be read back through its ancestors (GMapping keeps a
tree of nodes for the same purpose)."""

from __future__ import annotations

import numpy as np


class Lineage:
    def __init__(self) -> None:
        # ("poses", robot, t, (N, 3)) or ("select", None, None, indices (N,))
        self._events: list[tuple[str, int | None, float | None, np.ndarray]] = []

    def record(self, robot: int, t: float, poses: np.ndarray) -> None:
        self._events.append(("poses", robot, float(t), np.array(poses, dtype=float)))

    def select(self, indices) -> None:
        """Particle k of now on descends from particle indices[k]."""
        self._events.append(("select", None, None, np.asarray(indices, dtype=np.intp).copy()))

    def path(self, particle: int, robot: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """(t (K,), poses (K, 3)) of `robot` along the ancestry of `particle`."""
        j = int(particle)
        ts, poses = [], []
        for kind, r, t, data in reversed(self._events):
            if kind == "select":
                j = int(data[j])
            elif r == robot:
                ts.append(t)
                poses.append(data[j])
        if not ts:
            return np.zeros(0), np.zeros((0, 3))
        return np.array(ts[::-1]), np.array(poses[::-1])
