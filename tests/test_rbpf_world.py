"""The synthetic room of `helpers.rbpf_world` itself: its walls, scans and path."""

from __future__ import annotations

import numpy as np

from helpers.rbpf_world import cast, loop_path


def test_cast_measures_the_distance_to_the_first_wall():
    r = cast(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, np.pi / 2]]), angles=np.array([0.0]))
    assert np.allclose(r[:, 0], [7.5, 5.5])  # east wall x = 7.5, north wall y = 5.5


def test_cast_returns_inf_beyond_the_maximum_range():
    r = cast(np.array([[0.0, 0.0, 0.0]]), angles=np.array([0.0]), range_max=5.0)
    assert np.isinf(r[0, 0])


def test_loop_path_starts_at_the_origin_and_stays_clear_of_the_walls():
    path = loop_path(0.1)
    assert np.allclose(path[0], 0.0)
    assert np.hypot(*(path[-1, :2] - path[0, :2])) < 0.2
    ahead = cast(path, angles=np.array([0.0]))[:, 0]
    assert np.all(ahead > 0.3)
