"""Map update: what one scan does to an empty map."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.rbpf import LaserGeometry, ParticleFilter, RBPFParams

RES = 0.05
L_FREE, L_OCC = -0.1, 0.9


def one_scan_map(ranges, angles, pose=(0.025, 0.025, 0.0), **params):
    """Dense map after inserting one scan from `pose` (the centre of cell
    (0, 0)) into an empty map, with one particle."""
    p = RBPFParams(particles=1, resolution=RES, usable_range=2.0, l_free=L_FREE, l_occ=L_OCC, **params)
    pf = ParticleFilter(p, LaserGeometry(np.asarray(angles, float), range_min=0.0, range_max=10.0), initial_pose=pose)
    assert pf.step((0.0, 0.0, 0.0), np.asarray(ranges, float))
    return pf.map_of(0, crop=False)


def cell(grid, ix, iy):
    """(log-odds, hits) of global cell (ix, iy)."""
    ox, oy = grid.cell_offset(RES)
    return float(grid.logodds[iy - oy, ix - ox]), int(grid.hits[iy - oy, ix - ox])


def touched(grid):
    ox, oy = grid.cell_offset(RES)
    rows, cols = np.nonzero(grid.logodds)
    return {(int(c + ox), int(r + oy)) for r, c in zip(rows, cols, strict=True)}


def test_a_beam_frees_the_cells_it_crosses_and_marks_its_end_cell_occupied():
    g = one_scan_map([1.0], [0.0])  # ends at x = 1.025: cell 20
    assert touched(g) == {(ix, 0) for ix in range(21)}
    for ix in range(20):
        assert cell(g, ix, 0) == (pytest.approx(L_FREE), 0)
    assert cell(g, 20, 0) == (pytest.approx(L_OCC), 1)
    # the endpoint's position inside its cell is kept: x = 1.025 is mid-cell
    ox, oy = g.cell_offset(RES)
    assert g.mean[0 - oy, 20 - ox] == pytest.approx([0.5, 0.5], abs=1 / 64)


def test_a_diagonal_beam_traces_the_diagonal_cells():
    g = one_scan_map([np.hypot(0.5, 0.5)], [np.pi / 4])  # ends at (0.525, 0.525): cell (10, 10)
    assert touched(g) == {(k, k) for k in range(11)}
    assert cell(g, 10, 10)[0] == pytest.approx(L_OCC)


def test_a_beam_with_no_return_clears_up_to_the_usable_range_and_marks_no_wall():
    g = one_scan_map([np.inf], [0.0])  # usable range 2 m: up to x = 2.025, cell 40
    assert touched(g) == {(ix, 0) for ix in range(40)}
    assert all(cell(g, ix, 0)[0] == pytest.approx(L_FREE) for ix in range(40))


def test_a_no_return_clears_no_further_than_the_lasers_reach():
    """A 1 m laser that sees nothing says nothing beyond 1 m, whatever the
    usable range (2 m here): a dropout must not clear cells behind walls."""
    p = RBPFParams(particles=1, resolution=RES, usable_range=2.0, l_free=L_FREE, l_occ=L_OCC)
    laser = LaserGeometry(np.array([0.0]), range_min=0.0, range_max=1.0)
    pf = ParticleFilter(p, laser, initial_pose=(0.025, 0.025, 0.0))
    assert pf.step((0.0, 0.0, 0.0), np.array([np.inf]))
    g = pf.map_of(0, crop=False)
    assert touched(g) == {(ix, 0) for ix in range(20)}  # up to x = 1.025, cell 20 excluded


def test_a_beam_longer_than_the_usable_range_is_cut_and_marks_no_wall():
    g = one_scan_map([3.0], [0.0])
    assert touched(g) == {(ix, 0) for ix in range(40)}


def test_no_return_beams_can_be_ignored():
    p = RBPFParams(particles=1, usable_range=2.0, clear_no_return=False)
    pf = ParticleFilter(p, LaserGeometry(np.array([0.0, 0.1]), range_max=10.0))
    pf.step((0, 0, 0), np.array([np.inf, 10.0]))
    assert pf.map_of(0).logodds.size == 0


def test_repeated_evidence_is_clamped():
    p = RBPFParams(particles=1, l_min=-0.25, l_max=2.0)
    pf = ParticleFilter(p, LaserGeometry(np.array([0.0]), range_max=10.0), initial_pose=(0.025, 0.025, 0))
    for _ in range(5):
        pf.insert_scan(np.array([1.0]))
    g = pf.map_of(0, crop=False)
    assert cell(g, 5, 0)[0] == pytest.approx(-0.25)
    assert cell(g, 20, 0) == (pytest.approx(2.0), 5)


def test_a_scan_far_from_the_origin_grows_the_map():
    g = one_scan_map([1.0], [np.pi], pose=(-40.025, 30.025, 0.0))
    assert cell(g, -821, 600)[0] == pytest.approx(L_OCC)  # x = -41.025, y = 30.025


def _bresenham(x0, y0, x1, y1):
    """The cells of the line from cell (x0, y0) to (x1, y1), both included
    (the all-octant integer algorithm, written out plainly)."""
    dx, dy = abs(x1 - x0), -abs(y1 - y0)
    sx, sy = (1 if x0 < x1 else -1), (1 if y0 < y1 else -1)
    err, out = dx + dy, []
    while True:
        out.append((x0, y0))
        if (x0, y0) == (x1, y1):
            return out
        e2 = 2 * err
        if e2 >= dy:
            err, x0 = err + dy, x0 + sx
        if e2 <= dx:
            err, y0 = err + dx, y0 + sy


@pytest.mark.parametrize("seed", range(4))
def test_every_beam_frees_its_line_and_marks_its_end_cell(seed):
    """Beams in every direction and at every length, one at a time: the
    cells before the end lose l_free, the end cell gains l_occ."""
    rng = np.random.default_rng(seed)
    for _ in range(25):
        angle, r = rng.uniform(-np.pi, np.pi), rng.uniform(0.05, 1.9)
        pose = (0.025 + rng.uniform(-0.02, 0.02), 0.025 + rng.uniform(-0.02, 0.02), 0.0)
        g = one_scan_map([r], [angle], pose=pose)
        end = (int(np.floor((pose[0] + r * np.cos(angle)) / RES)), int(np.floor((pose[1] + r * np.sin(angle)) / RES)))
        line = _bresenham(0, 0, *end)
        assert touched(g) == set(line)
        assert all(cell(g, *c) == (pytest.approx(L_FREE), 0) for c in line[:-1])
        assert cell(g, *end) == (pytest.approx(L_OCC), 1)
