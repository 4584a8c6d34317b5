"""Who descends from whom: the poses of every particle at each processed
scan, and the resampling choices in between, so that the trajectory of any
final particle can be read back through its ancestors (GMapping keeps a
tree of nodes for the same purpose). With the scans kept beside the poses,
the same walk gives every scan a particle's map took in, at the pose it
took it in at (`inserts`; `full_map` builds maps from them)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Insert(NamedTuple):
    """One scan in a particle's ancestry: robot slot, the pose it was
    inserted at, its ranges."""

    robot: int
    pose: np.ndarray
    ranges: np.ndarray


class Lineage:
    def __init__(self) -> None:
        # ("poses", robot, t, (N, 3), ranges or None), ("scan", robot, None, (N, 3), ranges)
        # or ("select", None, None, indices (N,), None)
        self._events: list[tuple[str, int | None, float | None, np.ndarray, np.ndarray | None]] = []

    def __len__(self) -> int:
        return len(self._events)

    def record(self, robot: int, t: float, poses: np.ndarray, ranges: np.ndarray | None = None) -> None:
        """The poses of `robot` in every particle at its processed scan at
        time `t`, and that scan if it is to be kept."""
        kept = None if ranges is None else np.array(ranges, dtype=float)
        self._events.append(("poses", robot, float(t), np.array(poses, dtype=float), kept))

    def record_scan(self, robot: int, poses: np.ndarray, ranges: np.ndarray) -> None:
        """A scan of `robot` inserted into the maps outside a processed step
        (no trajectory point): at poses[k] for particle k, none where the row
        is NaN."""
        self._events.append(("scan", robot, None, np.array(poses, dtype=float), np.array(ranges, dtype=float)))

    def select(self, indices) -> None:
        """Particle k of now on descends from particle indices[k]."""
        self._events.append(("select", None, None, np.asarray(indices, dtype=np.intp).copy(), None))

    def path(self, particle: int, robot: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """(t (K,), poses (K, 3)) of `robot` along the ancestry of `particle`."""
        j = int(particle)
        ts, poses = [], []
        for kind, r, t, data, _ in reversed(self._events):
            if kind == "select":
                j = int(data[j])
            elif kind == "poses" and r == robot:
                ts.append(t)
                poses.append(data[j])
        if not ts:
            return np.zeros(0), np.zeros((0, 3))
        return np.array(ts[::-1]), np.array(poses[::-1])

    def inserts(self, particle: int, since: int = 0, end: int | None = None) -> list[Insert]:
        """The scans in the ancestry of `particle` among events since <= e <
        end (default: all from `since` on), oldest first; `particle` is its
        index just before event `end`."""
        j = int(particle)
        out = []
        for e in range(len(self._events) - 1 if end is None else end - 1, since - 1, -1):
            kind, r, _, data, ranges = self._events[e]
            if kind == "select":
                j = int(data[j])
            elif ranges is not None and not np.isnan(data[j, 0]):
                assert r is not None
                out.append(Insert(r, data[j], ranges))
        return out[::-1]

    def ancestor(self, particle: int, at: int) -> int:
        """The index, when the lineage had `at` events, of the particle that
        `particle` of now descends from."""
        j = int(particle)
        for e in range(len(self._events) - 1, at - 1, -1):
            kind, _, _, data, _ = self._events[e]
            if kind == "select":
                j = int(data[j])
        return j

    def settled(self, n: int) -> tuple[int, int]:
        """(e, j): every one of the `n` current particles descends from
        particle j as it was at event e, so the events before e read the
        same row for all of them: the prefix their maps share. (0, 0) if
        they share no event."""
        anc = np.arange(n)
        for e in range(len(self._events) - 1, -1, -1):
            kind, _, _, data, _ = self._events[e]
            if kind == "select":
                anc = data[anc]
                if np.all(anc == anc[0]):
                    return e, int(anc[0])
        return 0, 0
