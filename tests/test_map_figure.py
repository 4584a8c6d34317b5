"""The report's map figure: the estimate against the true map where there
is one, aligned as the evaluate stage aligns it."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.core.streams import Dataset, GridMap, Odometry, Poses, RobotStreams
from mrslam.evaluation import map_metrics as mm
from mrslam.evaluation.trajectory_metrics import Alignment
from mrslam.pipelines import report_stage


def room(res=0.05, n=80):
    occ = np.zeros((n, n), np.int8)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 1
    return occ


def test_agreement_flags_the_cells_behind_precision_and_recall():
    occ = room()
    truth = GridMap(occupancy=occ, origin=(0.0, 0.0), resolution=0.05)
    est = occ.copy()
    est[40, 10:70] = 1  # a wall that is not there
    est[:, 75:] = 0  # the east wall seen as free space: missed
    a = mm.map_agreement(GridMap(occupancy=est, origin=(0.0, 0.0), resolution=0.05), truth, Alignment(0.0, np.zeros(2)))
    spurious = a.walls[~a.wall_true]
    assert len(spurious) and np.allclose(spurious[:, 1], 40.5 * 0.05)
    missed = a.surface[~a.surface_found]
    # the east wall (but its corners, which no free cell touches) and the
    # last three cells of the north and south walls, > 0.1 m from any wall left
    assert len(missed) == 78 + 2 * 3 and (missed[:, 0] > 3.8).all()
    assert (a.precision, a.recall) == mm.occupancy_precision_recall(
        GridMap(occupancy=est, origin=(0.0, 0.0), resolution=0.05), truth, Alignment(0.0, np.zeros(2))
    )


def _dataset(truth: GridMap) -> Dataset:
    t = np.linspace(0.0, 10.0, 50)
    gt = Poses(t=t, pose=np.column_stack([1 + 0.2 * t, 2 + 0.1 * t, np.zeros_like(t)]))
    odom = Odometry(t=t, pose=np.zeros((50, 3)), twist=np.full((50, 2), np.nan))
    return Dataset(
        name="room", robots={"robot1": RobotStreams(name="robot1", odom=odom, ground_truth=gt)}, grid_map=truth
    )


@pytest.mark.parametrize("frame, against_truth", [("common", True), ("own", False)])
def test_map_figure_is_drawn_against_the_truth_only_in_a_common_frame(tmp_path, monkeypatch, frame, against_truth):
    truth = GridMap(occupancy=room(), origin=(0.0, 0.0), resolution=0.05)
    ds = _dataset(truth)
    # the estimate in a frame shifted by (-1, -2): the run's trajectory says so
    est_traj = {
        "robot1": Poses(
            t=ds.robots["robot1"].ground_truth.t, pose=ds.robots["robot1"].ground_truth.pose - [1.0, 2.0, 0.0]
        )
    }
    maps = tmp_path / "maps.npz"
    np.savez(maps, grid=truth.occupancy, grid_origin=np.array([-1.0, -2.0]), grid_resolution=np.array(0.05))
    drawn = {}

    def overlay(path, title, true_map, agreement):
        drawn["agreement"] = agreement
        return path

    def plain(path, title, occupancy):
        drawn["plain"] = occupancy
        return path

    monkeypatch.setattr(report_stage.figures, "map_against_truth", overlay)
    monkeypatch.setattr(report_stage.figures, "grid", plain)
    out = report_stage._map_figure(tmp_path / "m.png", "room", maps, ds, (est_traj, frame))
    assert out == tmp_path / "m.png"
    if against_truth:
        a = drawn["agreement"]
        assert a.precision == pytest.approx(1.0) and a.recall == pytest.approx(1.0)
    else:
        assert "plain" in drawn and "agreement" not in drawn


def test_map_figure_writes_a_png(tmp_path):
    truth = GridMap(occupancy=room(), origin=(0.0, 0.0), resolution=0.05)
    a = mm.map_agreement(truth, truth, Alignment(0.0, np.zeros(2)))
    from mrslam.reports import figures

    path = figures.map_against_truth(tmp_path / "f.png", "room", truth, a)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
