"""Beam geometry of a planar laser, and which beams a step may use."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mrslam.core.streams import Scans


@dataclass(frozen=True)
class LaserGeometry:
    """Beam angles (B,) relative to the robot's heading (the laser sits at
    the robot pose); readings at or above `range_max`, or not above
    `range_min`, are "no return"."""

    angles: np.ndarray
    range_min: float = 0.0
    range_max: float = np.inf
    # of the angles, set by __post_init__
    cos: np.ndarray = field(init=False, repr=False, compare=False)
    sin: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        a = np.ascontiguousarray(self.angles, dtype=np.float64)
        if a.ndim != 1 or len(a) == 0:
            raise ValueError(f"angles: expected shape (B,) with B >= 1, got {a.shape}")
        object.__setattr__(self, "angles", a)
        object.__setattr__(self, "cos", np.cos(a))
        object.__setattr__(self, "sin", np.sin(a))

    @property
    def n_beams(self) -> int:
        return len(self.angles)

    @classmethod
    def from_scans(cls, scans: Scans) -> LaserGeometry:
        return cls(angles=scans.angles, range_min=scans.range_min, range_max=scans.range_max)

    def check(self, ranges) -> np.ndarray:
        r = np.asarray(ranges, dtype=np.float64)
        if r.shape != (self.n_beams,):
            raise ValueError(f"scan has shape {r.shape}, the laser has {self.n_beams} beams")
        return r

    def matching_beams(self, ranges: np.ndarray, usable_range: float, skip: int = 0) -> np.ndarray:
        """Indices of the beams that end on something within `usable_range`:
        only those say where a wall is."""
        ok = (ranges > self.range_min) & (ranges < min(usable_range, self.range_max))
        if skip > 0:
            ok &= (np.arange(len(ranges)) % (skip + 1)) == 0
        return np.flatnonzero(ok)
