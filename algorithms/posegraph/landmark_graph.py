"""Pose graph of a landmark data set: odometry, range-bearing observations
of landmarks with known ids (BearingRangeFactor2D), robot detections.

Nodes are odometry keyframes, at least one every `keyframe.period`
seconds, plus the observation times (see `timeline`), so a 900 s MRCLAM
run of five robots at 67 Hz odometry becomes a few thousand poses per
robot rather than sixty thousand. An observation made between nodes is
re-expressed from its node by odometry. A landmark enters a cluster's
graph at its first observation there, at the position that observation
gives.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from mrslam.core.se2 import compose
from mrslam.core.streams import LandmarkMap

from .backend import diagonal, robust
from .frontend import CommonParams, FrontEnd
from .keys import landmark_key, pose_key
from .timeline import keyframes


@dataclass(frozen=True)
class LandmarkParams:
    bearing_sigma: float = 0.05
    range_sigma: float = 0.15
    kernel: str | None = "huber"
    k: float = 1.345


class LandmarkGraph(FrontEnd):
    def __init__(self, dataset, params: CommonParams, landmark: LandmarkParams, timer):
        super().__init__(dataset, params, timer)
        self.lm = landmark
        self.history: list[tuple[float, LandmarkMap]] = []
        self._noise = robust(diagonal([landmark.bearing_sigma, landmark.range_sigma]), landmark.kernel, landmark.k)

    def key_times(self, robot: int) -> np.ndarray:
        odom = self.streams[robot].odom
        return odom.t[keyframes(odom.t, odom.pose, self.p.keyframe)]

    def own_event_times(self, robot: int) -> np.ndarray:
        obs = self.streams[robot].landmarks
        return np.zeros(0) if obs is None else obs.t

    def measurement_events(self) -> list[tuple]:
        out = []
        for r in self.robots:
            obs = self.streams[r].landmarks
            if obs is None or len(obs) == 0:
                continue
            tr = self.tracks[r]
            inside, node, delta = tr.attach(obs.t)
            self.counters.drop("landmark observations outside the odometry", int(np.sum(~inside)))
            t, node, delta = obs.t[inside], node[inside], delta[inside]
            b, rng = obs.bearing[inside], obs.range[inside]
            seen = compose(delta, np.column_stack([rng * np.cos(b), rng * np.sin(b), np.zeros(len(t))]))
            for k in range(len(t)):
                out.append(
                    (
                        tr.t[node[k]],
                        r,
                        self.on_landmark,
                        (r, int(node[k]), int(obs.landmark_id[inside][k]), seen[k, :2]),
                    )
                )
        return out

    def on_landmark(self, robot: int, node: int, landmark_id: int, xy) -> None:
        if not self.graph.has_landmark(robot, landmark_id):
            pose = self.graph.pose_array(robot, node)
            self.graph.add_landmark(robot, landmark_id, compose(pose, np.array([xy[0], xy[1], 0.0]))[:2])
        bearing = float(np.arctan2(xy[1], xy[0]))
        self.graph.add_factor(
            gtsam.BearingRangeFactor2D(
                pose_key(robot, node), landmark_key(landmark_id), gtsam.Rot2(bearing), float(np.hypot(*xy)), self._noise
            ),
            robot,
        )

    def landmark_map(self, robot: int = 1) -> tuple[LandmarkMap, dict[int, int]]:
        """Landmarks of `robot`'s cluster (its frame) and who placed each."""
        c = self.graph.cluster_of[robot]
        ids = np.array(sorted(c.landmark_origin), dtype=np.int64)
        xy = np.array([c.smoother.point(landmark_key(i)) for i in ids]).reshape(-1, 2)
        origins = {int(i): c.landmark_origin[int(i)] for i in ids}
        return LandmarkMap(landmark_id=ids, xy=xy, sd=np.zeros_like(xy)), origins

    def after_merge(self, t: float, joined: list[int], into: int) -> None:
        super().after_merge(t, joined, into)
        if into == self.robots[0]:
            self.history.append((t, self.landmark_map(into)[0]))
