"""Robots in clusters that share a frame, and how clusters merge.

Every robot starts alone in a cluster whose frame is its own odometry
frame, held by a tight prior on its first node (the gauge). Robot 1's
prior is the one that stays: its start frame is the common frame. When a
measurement links two clusters and their relative pose is known (see
`encounters`), the cluster without the lower robot index is moved into the
other's frame, loses its prior, and both are solved as one from then on, so
the common frame is always robot 1's. A robot whose cluster never reaches
robot 1's is not in the common frame at the end.

Each cluster has its own `Smoother`; a merge rebuilds one from the union of
the factors (for iSAM2 this is a batch step, a handful of times per run).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gtsam
import numpy as np

from .backend import Smoother, SolverParams, as_array, diagonal, pose2
from .keys import decode, landmark_key, pose_key


@dataclass
class Cluster:
    robots: set[int]
    smoother: Smoother
    anchor: gtsam.NonlinearFactorGraph
    factors: gtsam.NonlinearFactorGraph = field(default_factory=gtsam.NonlinearFactorGraph)
    # landmark id -> robot whose observation first placed it
    landmark_origin: dict[int, int] = field(default_factory=dict)
    # variables at the last solve
    solved: int = 0

    @property
    def lead(self) -> int:
        return min(self.robots)


@dataclass
class MergeEvent:
    t: float
    joined: list[int]  # robots that joined the cluster of `into`
    into: int  # lowest robot index of the receiving cluster


class MultiRobotGraph:
    def __init__(
        self,
        solver: str = "batch",
        settings: SolverParams = SolverParams(),  # noqa: B008 -- a frozen dataclass
        prior_sigmas=(1e-4, 1e-4, 1e-4),
    ):
        self.solver = solver
        self.settings = settings
        self.prior_sigmas = prior_sigmas
        self.cluster_of: dict[int, Cluster] = {}
        self.nodes: dict[int, int] = {}
        self.merges: list[MergeEvent] = []

    # ------------------------------------------------------------ building

    def start(self, robot: int, pose) -> None:
        """Node 0 of `robot`, at `pose` in its own frame, alone in a cluster."""
        key = pose_key(robot, 0)
        anchor = gtsam.NonlinearFactorGraph()
        anchor.add(gtsam.PriorFactorPose2(key, pose2(pose), diagonal(self.prior_sigmas)))
        c = Cluster(robots={robot}, smoother=Smoother(self.solver, self.settings), anchor=anchor)
        c.smoother.add(anchor)
        c.smoother.insert(key, pose2(pose))
        self.cluster_of[robot] = c
        self.nodes[robot] = 1

    def add_node(self, robot: int, initial: gtsam.Pose2) -> int:
        i = self.nodes[robot]
        self.cluster_of[robot].smoother.insert(pose_key(robot, i), initial)
        self.nodes[robot] = i + 1
        return i

    def add_factor(self, factor, robot: int) -> None:
        """A factor on variables of `robot`'s cluster only."""
        c = self.cluster_of[robot]
        c.factors.add(factor)
        c.smoother.add_factor(factor)

    def has_landmark(self, robot: int, landmark_id: int) -> bool:
        return landmark_id in self.cluster_of[robot].landmark_origin

    def add_landmark(self, robot: int, landmark_id: int, xy) -> None:
        c = self.cluster_of[robot]
        c.smoother.insert(landmark_key(landmark_id), np.asarray(xy, dtype=float))
        c.landmark_origin[landmark_id] = robot

    # ------------------------------------------------------------ estimates

    def same_cluster(self, a: int, b: int) -> bool:
        return self.cluster_of[a] is self.cluster_of[b]

    def clusters(self) -> list[Cluster]:
        seen: dict[int, Cluster] = {}
        for c in self.cluster_of.values():
            seen[id(c)] = c
        return sorted(seen.values(), key=lambda c: c.lead)

    def pose(self, robot: int, i: int) -> gtsam.Pose2:
        return self.cluster_of[robot].smoother.pose(pose_key(robot, i))

    def pose_array(self, robot: int, i: int) -> np.ndarray:
        return as_array(self.pose(robot, i))

    def pose_arrays(self, robot: int, nodes) -> np.ndarray:
        return self.cluster_of[robot].smoother.poses([pose_key(robot, int(i)) for i in nodes])

    def optimize(self, robot: int | None = None, final: bool = False) -> None:
        for c in [self.cluster_of[robot]] if robot is not None else self.clusters():
            c.smoother.optimize(final=final)
            c.solved = c.smoother.size

    def optimize_grown(self, growth: float, min_new: int = 20) -> None:
        """Solve the clusters that have grown `growth` times since their last solve."""
        for c in self.clusters():
            if c.smoother.size >= max(growth * c.solved, c.solved + min_new):
                self.optimize(c.lead)

    # ------------------------------------------------------------ merging

    def merge(self, a: int, b: int, b_in_a, links: list, t: float) -> MergeEvent:
        """Join the clusters of robots a and b, given the pose of b's cluster
        frame in a's (x, y, theta), adding the factors `links` that connect
        them; returns who joined whom."""
        ca, cb = self.cluster_of[a], self.cluster_of[b]
        if ca is cb:
            raise ValueError(f"robots {a} and {b} already share a frame")
        T = pose2(b_in_a)
        if cb.lead < ca.lead:
            ca, cb, T = cb, ca, T.inverse()
        values = ca.smoother.estimate()
        moved = cb.smoother.estimate()
        for key in moved.keys():
            kind, _, lid = decode(key)
            if kind == "pose":
                values.insert(key, T.compose(moved.atPose2(key)))
            elif lid not in ca.landmark_origin:
                # the same landmark id seen by both is one landmark: the
                # receiving cluster's estimate stands
                values.insert(key, T.transformFrom(moved.atPoint2(key)))
        merged = Cluster(
            robots=ca.robots | cb.robots,
            smoother=Smoother(self.solver, self.settings),
            anchor=ca.anchor,
            landmark_origin=cb.landmark_origin | ca.landmark_origin,
        )
        merged.factors.push_back(ca.factors)
        merged.factors.push_back(cb.factors)
        for f in links:
            merged.factors.add(f)
        merged.smoother.add(merged.anchor)
        merged.smoother.add(merged.factors, values)
        merged.smoother.optimize()
        merged.solved = merged.smoother.size
        for r in merged.robots:
            self.cluster_of[r] = merged
        event = MergeEvent(t=t, joined=sorted(cb.robots), into=ca.lead)
        self.merges.append(event)
        return event
