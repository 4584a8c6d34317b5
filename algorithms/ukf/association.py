"""Nearest-neighbour data association with a Mahalanobis gate, for data
without landmark ids (`association: nearest`; with `known` the data set's
ids are the association).

A measurement goes to the landmark with the smallest squared Mahalanobis
distance of its innovation when that is within `association_gate`; it
starts a new landmark when every landmark is beyond `new_landmark_gate`;
in between it is ambiguous and dropped (a landmark initialised from a
measurement that belongs to a known one would duplicate it).
"""

from __future__ import annotations

import numpy as np

from mrslam.algorithms.ukf.filter_steps import innovation_distances


def nearest_landmark(filt, robot_slot: int, z: np.ndarray) -> tuple[int | None, str]:
    """(key, "match") or (None, "new") or (None, "ambiguous")."""
    if not filt.landmarks:
        return None, "new"
    keys = list(filt.landmarks)
    slots = np.array([filt.landmarks[k] for k in keys], dtype=np.int64)
    s = filt.state
    d2 = innovation_distances(
        filt.code,
        s.x,
        s.P,
        robot_slot,
        slots,
        float(z[0]),
        float(z[1]),
        filt.params.range_var(float(z[0])),
        filt.bearing_var,
        filt.ut_array,
    )
    j = int(np.argmin(d2))
    p = filt.params
    if d2[j] <= p.association_gate:
        return keys[j], "match"
    if d2[j] > p.new_landmark_gate:
        return None, "new"
    return None, "ambiguous"


def match_duplicates(d2: np.ndarray, gate: float) -> list[tuple[int, int]]:
    """Greedy one-to-one pairs (i, j) of smallest d2[i, j] within `gate`."""
    pairs: list[tuple[int, int]] = []
    if d2.size == 0:
        return pairs
    d2 = d2.copy()
    while True:
        i, j = np.unravel_index(int(np.argmin(d2)), d2.shape)
        if not d2[i, j] <= gate:
            return pairs
        pairs.append((int(i), int(j)))
        d2[i, :] = np.inf
        d2[:, j] = np.inf
