"""Encounters: two robots that detect each other within `pair_window`.

The paper's relative pose needs both robots' measurements of each other
(range and bearing each way, eq. 4). Detections arrive one robot at a time;
when a robot detects another, the other's detections of it from the last
`pair_window` seconds are searched (never later ones: the merge happens
when the data that make it have arrived) and the closest in time pairs with
it. Both detections are then taken as simultaneous at the later stamp; with
MRCLAM's slow robots (~0.1 m/s) a 0.5 s window moves them by a few cm.
A pair whose two ranges disagree by more than `range_agreement` standard
deviations of their difference is a misdetection and is skipped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.core.streams import Dataset, RobotDetections, robot_name


@dataclass(frozen=True)
class Encounter:
    t: float
    robot: str  # i, already in the common frame
    newcomer: str  # j
    r_ij: float  # i's measurement of j
    b_ij: float
    r_ji: float  # j's measurement of i
    b_ji: float
    h_ij: float  # heading of j relative to i, NaN where not measured
    gap: float  # seconds between the two detections


class EncounterFinder:
    def __init__(self, ds: Dataset, window: float, range_var, range_agreement: float):
        self.ds = ds
        self.window = window
        self.range_var = range_var  # range -> variance of a detection's range
        self.range_agreement = range_agreement
        self.rejected_ranges = 0
        # (observer, target) -> rows of observer's detections of target, in time order
        self._rows: dict[tuple[str, str], np.ndarray] = {}
        for name in ds.robot_names():
            de = ds.robots[name].detections
            if de is None:
                continue
            for idx in np.unique(de.robot):
                target = robot_name(idx)
                if target in ds.robots and target != name:
                    self._rows[(name, target)] = np.flatnonzero(de.robot == idx)

    def _detections(self, name: str) -> RobotDetections:
        de = self.ds.robots[name].detections
        assert de is not None, f"{name} has no detections"  # callers hold a row of them
        return de

    def target(self, observer: str, row: int) -> str | None:
        de = self._detections(observer)
        name = robot_name(de.robot[row])
        return name if name in self.ds.robots and name != observer else None

    def pair(self, observer: str, row: int, merged: set[str]) -> Encounter | None:
        """The encounter that observer's detection `row` completes, if it
        links a merged robot with one that is not."""
        target = self.target(observer, row)
        if target is None or (observer in merged) == (target in merged):
            return None
        back = self._rows.get((target, observer))
        if back is None or len(back) == 0:
            return None
        de_o, de_t = self._detections(observer), self._detections(target)
        t = float(de_o.t[row])
        times = de_t.t[back]
        ok = (times <= t) & (times >= t - self.window)
        if not ok.any():
            return None
        cand = back[ok]
        other = int(cand[np.argmin(np.abs(de_t.t[cand] - t))])
        r_o, r_t = float(de_o.range[row]), float(de_t.range[other])
        if abs(r_o - r_t) > self.range_agreement * np.sqrt(self.range_var(r_o) + self.range_var(r_t)):
            self.rejected_ranges += 1
            return None
        if observer in merged:
            i, j, ri, rj = observer, target, row, other
        else:
            i, j, ri, rj = target, observer, other, row
        di, dj = self._detections(i), self._detections(j)
        return Encounter(
            t=t,
            robot=i,
            newcomer=j,
            r_ij=float(di.range[ri]),
            b_ij=float(di.bearing[ri]),
            r_ji=float(dj.range[rj]),
            b_ji=float(dj.bearing[rj]),
            h_ij=_heading(di, ri, dj, rj),
            gap=abs(float(de_o.t[row] - de_t.t[other])),
        )


def _heading(di: RobotDetections, ri: int, dj: RobotDetections, rj: int) -> float:
    if np.isfinite(di.heading[ri]):
        return float(di.heading[ri])
    if np.isfinite(dj.heading[rj]):
        return float(-dj.heading[rj])
    return float("nan")
