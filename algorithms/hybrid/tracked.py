"""A grid RBPF whose particles carry extra per-particle data through
resampling: what the joint filter needs to remember, for each robot that
joined it, which of that robot's old particles each joint particle came
from and by which transform (to read back its trajectory before the
merge)."""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.rbpf import ParticleFilter


class TrackedFilter(ParticleFilter):
    """`ParticleFilter` plus `carried`: name -> array with one row per
    particle, permuted along with the particles by every `select`
    (resampling included)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.carried: dict[str, np.ndarray] = {}

    def select(self, indices) -> None:
        super().select(indices)
        idx = np.asarray(indices, dtype=np.intp)
        for k, v in self.carried.items():
            self.carried[k] = v[idx]
