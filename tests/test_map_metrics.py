"""Map and landmark error against ground truth, in the aligned frame."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.core.streams import GridMap, LandmarkMap
from mrslam.evaluation import map_metrics as mm
from mrslam.evaluation.trajectory_metrics import Alignment

IDENTITY = Alignment(rotation=0.0, translation=np.zeros(2))


def room(res=0.05, size=4.0, offset=(0.0, 0.0)):
    n = int(size / res)
    occ = np.zeros((n, n), np.int8)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 1
    return GridMap(occupancy=occ, origin=offset, resolution=res)


def test_perfect_map_has_full_precision_and_recall():
    truth = room()
    p, r = mm.occupancy_precision_recall(truth, truth, IDENTITY)
    assert p == 1.0 and r == 1.0


def test_map_expressed_in_another_frame_is_judged_after_alignment():
    truth = room()
    moved = room(offset=(-3.0, 1.0))  # the same room, its frame shifted
    p_raw, _ = mm.occupancy_precision_recall(moved, truth, IDENTITY)
    p, r = mm.occupancy_precision_recall(moved, truth, Alignment(0.0, np.array([3.0, -1.0])))
    assert p_raw < 0.5
    assert p == 1.0 and r == 1.0


def test_spurious_walls_lower_precision_and_unseen_walls_do_not_lower_recall():
    truth = room()
    est = room()
    occ = est.occupancy.copy()
    occ[40, 10:70] = 1  # a wall that is not there
    occ[:, 60:] = -1  # the east part was never seen
    est = GridMap(occupancy=occ, origin=est.origin, resolution=est.resolution)
    p, r = mm.occupancy_precision_recall(est, truth, IDENTITY)
    assert p < 0.9
    assert r > 0.95


def test_inside_of_a_solid_obstacle_is_not_counted_as_missed():
    truth = room()
    occ = truth.occupancy.copy()
    occ[30:50, 30:50] = 1  # a solid 1 m box in the room
    truth = GridMap(occupancy=occ, origin=truth.origin, resolution=truth.resolution)
    seen = occ.copy()
    seen[31:49, 31:49] = -1  # a range sensor sees only its faces
    est = GridMap(occupancy=seen, origin=truth.origin, resolution=truth.resolution)
    # the room's walls but its four outer corners (no free neighbour), the box's faces
    room_faces, box_faces = 4 * 80 - 8, 4 * 20 - 4
    assert mm.obstacle_surface(truth).sum() == room_faces + box_faces
    p, r = mm.occupancy_precision_recall(est, truth, IDENTITY)
    assert p == 1.0 and r == 1.0
    # the faces still count: an estimate that misses the box loses recall
    seen[30:50, 30:50] = 0
    _, r_missed = mm.occupancy_precision_recall(GridMap(seen, truth.origin, truth.resolution), truth, IDENTITY)
    assert r_missed == pytest.approx(room_faces / (room_faces + box_faces))


@pytest.mark.parametrize("rows_off, agrees", [(0, True), (2, True), (3, False)])
def test_distance_is_measured_in_the_plane_not_on_the_true_lattice(rows_off, agrees):
    """A diagonal wall on a 0.1 m true grid against the same wall drawn on a
    0.05 m grid `rows_off` rows north of it: 2 rows is 7.1 cm off the wall,
    3 rows 10.6 cm, beyond the 0.1 m tolerance. Snapping the estimate to the
    true lattice had accepted half of the latter's points, and all of them
    for recall."""
    t = np.zeros((40, 40), np.int8)
    t[np.arange(40), np.arange(40)] = 1
    truth = GridMap(occupancy=t, origin=(0.0, 0.0), resolution=0.1)
    e = np.zeros((80, 80), np.int8)
    j = np.arange(80 - rows_off)
    e[j + rows_off, j] = 1
    p, r = mm.occupancy_precision_recall(GridMap(occupancy=e, origin=(0.0, 0.0), resolution=0.05), truth, IDENTITY)
    if agrees:
        assert p == 1.0 and r == 1.0
    else:
        assert p == 0.0 and r == 0.0


def test_landmark_rmse_matches_ids_and_applies_the_alignment():
    truth = LandmarkMap(
        landmark_id=np.array([1, 2, 3]), xy=np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]]), sd=np.zeros((3, 2))
    )
    # estimate in a frame rotated by 90 degrees, one landmark 0.3 m off, one extra id
    rot = np.array([[0.0, 1.0], [-1.0, 0.0]])  # world -> estimate frame
    xy = truth.xy @ rot.T
    xy[2] += [0.3, 0.0]
    est = LandmarkMap(landmark_id=np.array([1, 2, 3, 9]), xy=np.vstack([xy, [[5.0, 5.0]]]), sd=np.zeros((4, 2)))
    rmse, n = mm.landmark_rmse(est, truth, Alignment(rotation=np.pi / 2, translation=np.zeros(2)))
    assert n == 3
    assert rmse == pytest.approx(np.sqrt(0.3**2 / 3))
