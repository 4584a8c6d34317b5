"""End to end on the synthetic room: with small odometry noise (a1..a4 =
0.02, 0.2 m of odometry ATE after one lap) and 1 cm range noise, the filter
must recover the drive around the block and the walls."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.rbpf import ParticleFilter, RBPFParams

from helpers.rbpf_world import aligned_ate, precision_recall, room_run, seen_wall_cells

ATE_BOUND = 0.04  # m; measured 0.008 to 0.022 over seeds 0-9
PR_TOLERANCE = 2  # cells (10 cm)
PR_BOUND = 0.95  # measured precision 0.99, recall 1.0


@pytest.fixture(scope="module", params=[0, 1])
def mapped(request):
    run = room_run(seed=request.param, noise=0.02)
    pf = ParticleFilter(RBPFParams(particles=10, linear_update=0.3, angular_update=0.3), run.laser, seed=0)
    for k in range(len(run.truth)):
        pf.step(run.odom[k], run.ranges[k], t=float(k))
    return run, pf


def test_trajectory_of_the_best_particle_is_close_to_the_truth(mapped):
    run, pf = mapped
    t, poses = pf.trajectory()
    truth = run.truth[t.astype(int)]
    assert len(t) > 40
    assert aligned_ate(run.odom, run.truth) > 3 * ATE_BOUND  # the odometry alone is far off
    assert aligned_ate(poses, truth) < ATE_BOUND
    # the estimate stays in the odometry start frame: close even without alignment
    assert np.max(np.hypot(*(poses[:, :2] - truth[:, :2]).T)) < 0.15


def test_final_map_matches_the_walls(mapped):
    run, pf = mapped
    g = pf.map_of()
    occupied = g.logodds > 0
    seen = seen_wall_cells(run, g.resolution, g.origin, occupied.shape)
    precision, recall = precision_recall(occupied, g.origin, g.resolution, seen, tolerance=PR_TOLERANCE)
    assert precision > PR_BOUND and recall > PR_BOUND, (precision, recall)


def test_grid_map_export_marks_walls_free_space_and_unknown(mapped):
    _, pf = mapped
    gm = pf.grid_map()
    values = set(np.unique(gm.occupancy).tolist())
    assert values == {-1, 0, 1}
    assert gm.resolution == pytest.approx(0.05)
    # the robot's start cell is free
    col = int(np.floor((0.0 - gm.origin[0]) / gm.resolution))
    row = int(np.floor((0.0 - gm.origin[1]) / gm.resolution))
    assert gm.occupancy[row, col] == 0
