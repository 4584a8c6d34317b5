"""World geometry, ray casting, line of sight and the ground-truth grid."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrslam.datasets.simulator.raycast import cast_ray, cast_scans, lines_clear
from mrslam.datasets.simulator.world import WorldError, build_world, ground_truth_grid, occupied


def wall_world(**extra):
    # A 0.2 m thick wall whose near face is at x = 4.9, from y = -5 to 5.
    spec = {"bounds": [-1, -6, 7, 6], "walls": [{"points": [[5, -5], [5, 5]], "thickness": 0.2}]}
    spec.update(extra)
    return build_world(spec)


def test_beam_straight_at_a_wall_returns_the_distance_to_its_face():
    w = wall_world()
    assert cast_ray(0.0, 0.0, 0.0, 10.0, w.segments, w.circles) == pytest.approx(4.9, abs=1e-12)


@pytest.mark.parametrize("angle_deg", [-40.0, -10.0, 25.0, 44.0])
def test_oblique_beam_at_a_wall_returns_the_slant_distance(angle_deg):
    w = wall_world()
    a = math.radians(angle_deg)
    assert cast_ray(0.0, 0.0, a, 10.0, w.segments, w.circles) == pytest.approx(4.9 / math.cos(a), abs=1e-12)


def test_beam_away_from_every_wall_has_no_return():
    w = wall_world()
    assert cast_ray(0.0, 0.0, math.pi, 10.0, w.segments, w.circles) == math.inf


def test_wall_beyond_the_maximum_range_gives_no_return():
    w = wall_world()
    assert cast_ray(0.0, 0.0, 0.0, 4.0, w.segments, w.circles) == math.inf


def test_beam_hits_the_near_side_of_a_pole():
    w = wall_world(circles=[{"center": [3.0, 0.0], "radius": 0.1}])
    assert cast_ray(0.0, 0.0, 0.0, 10.0, w.segments, w.circles) == pytest.approx(2.9, abs=1e-12)


def test_beam_from_inside_a_circle_ignores_that_circle():
    # The laser sits inside its own robot's body.
    w = wall_world(circles=[{"center": [0.0, 0.0], "radius": 0.3}])
    assert cast_ray(0.0, 0.0, 0.0, 10.0, w.segments, w.circles) == pytest.approx(4.9, abs=1e-12)


def test_box_rotated_by_yaw_is_hit_on_its_corner():
    # A unit square turned by 45 degrees shows its corner at 3 - sqrt(0.5).
    w = build_world({"bounds": [-1, -3, 6, 3], "boxes": [{"center": [3.0, 0.0], "size": [1.0, 1.0], "yaw_deg": 45}]})
    assert cast_ray(0.0, 0.0, 0.0, 10.0, w.segments, w.circles) == pytest.approx(3 - math.sqrt(0.5), abs=1e-9)


def test_scan_of_moving_circles_sees_the_other_robot_only_in_its_own_scan():
    w = wall_world()
    poses = np.zeros((2, 3))
    angles = np.array([0.0, math.pi / 2])
    moving = np.array([[[3.0, 0.0, 0.2]], [[-9.0, -9.0, 0.2]]])
    r = cast_scans(poses, angles, 10.0, w.segments, w.circles, moving)
    assert r[0, 0] == pytest.approx(2.8, abs=1e-12)
    assert r[1, 0] == pytest.approx(4.9, abs=1e-12)
    assert np.isinf(r[:, 1]).all()


def test_line_of_sight_is_blocked_by_a_wall_and_not_by_the_target_pole():
    w = wall_world(circles=[{"center": [3.0, 2.0], "radius": 0.1}, {"center": [2.0, -1.0], "radius": 0.3}])
    a = np.zeros((4, 2))
    b = np.array(
        [
            [6.0, 0.0],  # behind the wall
            [3.0, 2.0],  # the centre of a pole: the pole itself does not hide it
            [4.0, -2.0],  # behind the 0.3 m pole at (2, -1)
            [4.0, 0.5],
        ]
    )  # clear
    assert lines_clear(a, b, w.segments, w.circles).tolist() == [False, True, False, True]


def test_grid_marks_walls_and_leaves_free_space_free():
    w = wall_world()
    g = ground_truth_grid(w, 0.05)
    assert g.origin == (-1.0, -6.0) and g.resolution == 0.05
    assert g.occupancy.shape == (240, 160)
    occ = g.occupancy.astype(bool)
    # Cell centres x = 4.925 .. 5.075 lie inside the wall (4.9 .. 5.1).
    col = lambda x: int((x + 1.0) / 0.05)  # noqa: E731
    row = lambda y: int((y + 6.0) / 0.05)  # noqa: E731
    assert occ[row(0.0), col(4.95)] and occ[row(3.0), col(5.05)]
    assert not occ[row(0.0), col(4.85)] and not occ[row(0.0), col(5.15)]
    assert not occ[row(5.5), col(5.0)]  # beyond the wall's end cap
    assert set(np.unique(g.occupancy)) == {0, 1}


def test_grid_keeps_a_pole_thinner_than_a_cell():
    w = build_world({"bounds": [0, 0, 2, 2], "circles": [{"center": [1.03, 1.02], "radius": 0.01}]})
    g = ground_truth_grid(w, 0.1)
    assert g.occupancy.sum() >= 1 and g.occupancy[10, 10] == 1


def test_occupied_grows_solids_by_the_robot_radius():
    w = wall_world()
    pts = np.array([[4.75, 0.0], [4.65, 0.0]])
    assert occupied(w, pts, inflate=0.2).tolist() == [True, False]


def test_landmarks_come_from_points_and_id_carrying_poles_sorted_by_id():
    w = build_world(
        {
            "bounds": [0, 0, 5, 5],
            "circles": [{"center": [1, 1], "radius": 0.05, "landmark": 9}, {"center": [2, 2], "radius": 0.1}],
            "landmarks": [{"id": 3, "xy": [4, 4]}],
        }
    )
    assert w.landmark_ids.tolist() == [3, 9]
    assert w.landmark_xy.tolist() == [[4.0, 4.0], [1.0, 1.0]]
    assert len(w.circles) == 2


@pytest.mark.parametrize(
    "spec, key",
    [
        ({"walls": []}, "bounds"),
        ({"bounds": [0, 0, 1, 1], "walls": [{"points": [[0, 0]]}]}, "walls[0].points"),
        ({"bounds": [0, 0, 1, 1], "boxes": [{"center": [0, 0], "size": [0, 1]}]}, "boxes[0].size"),
        ({"bounds": [0, 0, 1, 1], "landmarks": [{"id": 1, "xy": [0, 0]}, {"id": 1, "xy": [1, 1]}]}, "duplicate"),
        ({"bounds": [0, 0, 1, 1], "poles": []}, "unknown keys"),
    ],
)
def test_bad_world_descriptions_name_the_key(spec, key):
    with pytest.raises(WorldError, match=key.replace("[", r"\[").replace("]", r"\]")):
        build_world(spec)
