"""Method `posegraph`: GTSAM pose-graph smoothing, the best-achievable
reference.

It replays all the data in time order, building one factor graph per group
of robots that share a frame (see `posegraph.multirobot`): odometry, laser
scan-matching constraints and loop closures (`posegraph.laser_graph`) or
landmark observations (`posegraph.landmark_graph`), and robot detections.
Robot 1's start frame is the common frame; another robot joins it when
detections fix its relative pose, and its Merge record (via "graph") holds
its start frame as estimated right after joining. The trajectories returned
are the final smoothed estimate over all the data, so unlike a filter each
pose also benefits from later measurements: hence the label "offline
smoother". Robots that never join robot 1's frame are left out, with a note.
On laser data it also returns an occupancy grid: every scan inserted at its
smoothed pose, with the RBPF's ray casting (`posegraph.grid`).

Params (all optional): any field of `posegraph.params.PosegraphParams`,
e.g. `solver` batch (Levenberg-Marquardt) or isam2 (incremental), `sensor`
auto, laser or landmarks; some defaults depend on the sensor.
"""

from __future__ import annotations

from mrslam.algorithms.interface import Merge, MethodDeclaration, MethodResult, PhaseTimer
from mrslam.algorithms.params import load
from mrslam.core.streams import Dataset, robot_name

from .landmark_graph import LandmarkGraph
from .laser_graph import LaserGraph
from .output import trajectory
from .params import PosegraphParams, common_params, landmark_params, laser_params


def parse_params(params) -> PosegraphParams:
    """The params, checked; the sensor's defaults are filled in once the
    data are known (`PosegraphParams.resolved`)."""
    return load(PosegraphParams, params)


def build_graph(dataset: Dataset, params: PosegraphParams, timer: PhaseTimer) -> tuple[LandmarkGraph, PosegraphParams]:
    """The graph builder for `dataset`'s sensor, and the params resolved for it."""
    p = params.resolved(dataset)
    common, landmarks = common_params(p), landmark_params(p)
    if p.sensor == "laser":
        ms, seq, loop = laser_params(p)
        return LaserGraph(dataset, common, landmarks, timer, ms, seq, loop), p
    return LandmarkGraph(dataset, common, landmarks, timer), p


def run(dataset: Dataset, params: dict, seed: int) -> MethodResult:
    del seed  # deterministic
    timer = PhaseTimer()
    g, p = build_graph(dataset, parse_params(params), timer)
    g.run()
    first = g.robots[0]
    common = g.graph.cluster_of[first]
    trajectories, merges, notes = {}, [], []
    for r in sorted(common.robots):
        name = robot_name(r)
        nodes = g.graph.pose_arrays(r, range(len(g.tracks[r])))
        trajectories[name] = trajectory(g.tracks[r], nodes, dataset.robots[name].odom)
        if r != first:
            t, start = g.joined[r]
            merges.append(Merge(robot=name, t=t, start_in_common=start, via="graph"))
    left_out = [robot_name(r) for r in g.robots if r not in common.robots]
    if left_out:
        notes.append(
            f"{', '.join(left_out)} never joined robot{first}'s frame (no detections that fix "
            "the relative pose): left out of the common-frame trajectories"
        )
    for what, n in sorted(g.counters.dropped.items()):
        if n:
            notes.append(f"{n} {what} not used")
    stats = getattr(g, "stats", None)
    if stats:
        notes.append("scan matching: " + ", ".join(f"{k} {v}" for k, v in stats.items()))
    notes.append(
        f"solver {p.solver}, {common.smoother.graph.size()} factors, "
        f"{sum(len(g.tracks[r]) for r in common.robots)} poses in robot{first}'s graph"
    )
    landmarks, history, origin = None, [], {}
    if common.landmark_origin:
        landmarks, who = g.landmark_map(first)
        history = list(g.history) + [(max(float(tr.t[-1]) for tr in g.tracks.values()), landmarks)]
        origin = {i: robot_name(r) for i, r in who.items()}
    grid = None
    if p.sensor == "laser" and p.grid and trajectories:
        # imported here: landmark data sets need nothing of the RBPF package
        from mrslam.algorithms.rbpf import RBPFParams

        from .grid import grid_map

        with timer.phase("mapping"):
            scans = {}
            for rn in trajectories:
                sc = dataset.robots[rn].scans
                assert sc is not None  # sensor "laser": every robot has scans
                scans[rn] = sc
            grid = grid_map(trajectories, scans, RBPFParams(resolution=p.grid_resolution))
    return MethodResult(
        trajectories=trajectories,
        frame="common",
        merges=merges,
        frame_origin=robot_name(first),
        grid_map=grid,
        landmarks=landmarks,
        landmark_history=history,
        landmark_origin=origin,
        phases=timer.totals,
        phases_cpu=timer.cpu,
        deferred=timer.deferred,
        labels=["offline smoother"],
        notes=notes,
    )


METHOD = MethodDeclaration("posegraph", parse_params, run)
