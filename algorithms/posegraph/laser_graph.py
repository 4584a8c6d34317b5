"""Pose graph of a laser data set: keyframes with scans, odometry,
scan-matching constraints, loop closures within and across robots, robot
detections; landmark observations too where the robots have them.

- Keyframes: scans after the robot moved `keyframe.distance` or turned
  `keyframe.angle` since the last one.
- Sequential constraint: each keyframe's scan matched (ICP from the
  odometry guess, a correlative search if ICP fails) against a local map of
  the robot's previous `local_map` keyframes.
- Loop closures: every `loop.every` keyframes, the scan keyframes of any
  robot in the same cluster whose estimate lies within `loop.radius` (the
  robot's own only if `loop.min_path` metres of travel back) are
  candidates, and the nearest few are matched against their local maps. A
  match is kept if it explains `loop.min_inliers` of the points, is well
  constrained in every direction (`loop.max_sigma`), and either ICP from
  the estimate confirms the estimate (moves it less than `loop.confirm`) or
  a correlative search over the window finds it without a close rival
  elsewhere (`loop.max_ambiguity`: corridors, repeated rooms). Loop
  closures carry a Cauchy noise model, so a wrong one that passes bends
  the graph little (tests/test_posegraph_backend.py shows ten on M3500).
- Detections seed cross-robot matching: once a detection puts two robots in
  one frame, the two scans taken nearest the detection are matched from
  the pose it implies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeGuard

import gtsam
import numpy as np

from mrslam.core.se2 import between, compose
from mrslam.core.streams import Scans

from .backend import gaussian, pose2, robust
from .keys import pose_key
from .landmark_graph import LandmarkGraph
from .scan_match import Match, Reference, ScanMatchParams, match, scan_points, transform
from .timeline import keyframes, odom_at


@dataclass(frozen=True)
class LoopParams:
    every: int = 2  # keyframes between loop-closure searches
    radius: float = 4.0  # m
    min_path: float = 5.0  # m of own travel before revisiting counts as a loop
    candidates: int = 2  # matched per search
    window_xy: float = 1.0  # m: correlative search window around the estimate
    window_theta: float = 0.35  # rad
    min_inliers: float = 0.6
    max_sigma: float = 0.1  # m: reject a match this poorly constrained in some direction
    max_ambiguity: float = 0.85  # reject a search whose runner-up (0.4 m away) scores this close
    # ICP from the estimate alone is trusted only as a confirmation: when
    # it moves the estimate less than this (m, rad)
    confirm: tuple[float, float] = (0.1, 0.03)
    # a closure that moves the estimate more than this (m, rad) is news:
    # batch mode re-solves at once, so the next searches look in the right place
    news: tuple[float, float] = (0.2, 0.05)
    kernel: str | None = "cauchy"
    k: float = 3.0
    # s: detection-seeded matches between two robots at most this often
    seeded_interval: float = 5.0


@dataclass(frozen=True)
class SequentialParams:
    local_map: int = 5  # previous keyframes in the local map
    window_xy: float = 0.3  # m: correlative fallback window
    window_theta: float = 0.2  # rad
    min_inliers: float = 0.4
    kernel: str | None = "huber"
    k: float = 1.345


class LaserGraph(LandmarkGraph):
    def __init__(
        self,
        dataset,
        params,
        landmark,
        timer,
        matcher: ScanMatchParams = ScanMatchParams(),  # noqa: B008 -- a frozen dataclass
        sequential: SequentialParams = SequentialParams(),
        loop: LoopParams = LoopParams(),
    ):
        super().__init__(dataset, params, landmark, timer)
        self.ms, self.seq, self.loop = matcher, sequential, loop
        self._points: dict[tuple[int, int], np.ndarray] = {}
        self._path: dict[int, np.ndarray] = {}
        self._since_loop: dict[int, int] = {}
        self._last_key: dict[int, int] = {}
        self._last_seeded: dict[tuple[int, int], float] = {}
        self.stats = {
            "sequential": 0,
            "sequential_failed": 0,
            "loop_tried": 0,
            "loop_accepted": 0,
            "seeded_tried": 0,
            "seeded_accepted": 0,
        }

    # ------------------------------------------------------------ set-up

    def _scans(self, robot: int) -> Scans:
        sc = self.streams[robot].scans
        assert sc is not None  # a laser graph's robots all have scans
        return sc

    def scan_times(self, robot: int):
        return self._scans(robot).t

    def key_times(self, robot: int) -> np.ndarray:
        sc, odom = self._scans(robot), self.streams[robot].odom
        inside = (sc.t >= odom.t[0]) & (sc.t <= odom.t[-1])
        t = sc.t[inside]
        if len(t) == 0:
            return odom.t[:1]
        return t[keyframes(t, odom_at(odom, t), self.p.keyframe)]

    def build_tracks(self) -> None:
        super().build_tracks()
        for r, tr in self.tracks.items():
            step = np.hypot(*np.diff(tr.odom[:, :2], axis=0).T)
            self._path[r] = np.concatenate([[0.0], np.cumsum(step)])

    def points(self, robot: int, node: int) -> np.ndarray:
        """Sensor-frame endpoints of node's scan (cached)."""
        key = (robot, node)
        if key not in self._points:
            sc = self._scans(robot)
            row = self.tracks[robot].scan_row[node]
            self._points[key] = scan_points(sc.ranges[row], sc.angles, sc.range_min, sc.range_max, self.ms.usable_range)
        return self._points[key]

    def scan_nodes(self, robot: int, upto: int | None = None) -> np.ndarray:
        tr = self.tracks[robot]
        idx = np.flatnonzero(tr.is_key & (tr.scan_row >= 0))
        return idx if upto is None else idx[idx <= upto]

    def local_map(self, robot: int, centre: int, before: int, after: int) -> Reference:
        """Points of robot's scan keyframes around `centre` (`before`
        earlier, `after` later, among those that exist), in centre's frame."""
        nodes = self.scan_nodes(robot, self.graph.nodes[robot] - 1)
        k = int(np.searchsorted(nodes, centre))
        chosen = nodes[max(k - before, 0) : k + after + 1]
        rel = between(self.graph.pose_array(robot, centre), self.graph.pose_arrays(robot, chosen))
        pts = [transform(self.points(robot, n), p) for n, p in zip(chosen, rel, strict=True)]
        return Reference(np.vstack(pts) if pts else np.zeros((0, 2)), self.ms)

    # ------------------------------------------------------------ hooks

    def after_node(self, robot: int, i: int, guess: np.ndarray) -> np.ndarray:
        tr = self.tracks[robot]
        if not (tr.is_key[i] and tr.scan_row[i] >= 0):
            return guess
        prev = self._last_key.get(robot)
        self._last_key[robot] = i
        if prev is None:
            return guess
        with self.timer.phase("scan_matching"):
            ref = self.local_map(robot, prev, self.seq.local_map - 1, 0)
            # the guess: node i - 1's estimate moved by odometry, seen from prev
            start = between(self.graph.pose_array(robot, prev), self.graph.pose_array(robot, i - 1))
            g = compose(start, guess)
            q = self.points(robot, i)
            m = match(ref, q, g, self.ms)
            if m is None or m.inlier_ratio < self.seq.min_inliers:
                m = match(ref, q, g, self.ms, self.seq.window_xy, self.seq.window_theta)
        if m is None or m.inlier_ratio < self.seq.min_inliers:
            self.stats["sequential_failed"] += 1
            return guess
        self.stats["sequential"] += 1
        self._add_match(robot, prev, robot, i, m, self.seq.kernel, self.seq.k)
        return between(start, m.pose)

    def after_insert(self, robot: int, i: int) -> None:
        tr = self.tracks[robot]
        if not (tr.is_key[i] and tr.scan_row[i] >= 0):
            return
        n = self._since_loop.get(robot, 0) + 1
        self._since_loop[robot] = n
        if n < self.loop.every:
            return
        self._since_loop[robot] = 0
        with self.timer.phase("scan_matching"):
            news = [self._close(robot, i, other, j) for other, j in self._candidates(robot, i)]
        if any(news) and self.p.solver == "batch":
            with self.timer.phase("optimize"):
                self.graph.optimize(robot)

    def _candidates(self, robot: int, i: int) -> list[tuple[int, int]]:
        here = self.graph.pose_array(robot, i)[:2]
        found = []
        for other in sorted(self.graph.cluster_of[robot].robots):
            nodes = self.scan_nodes(other, self.graph.nodes[other] - 1)
            if other == robot:
                nodes = nodes[self._path[robot][nodes] <= self._path[robot][i] - self.loop.min_path]
            if len(nodes) == 0:
                continue
            xy = self.graph.pose_arrays(other, nodes)[:, :2]
            d = np.hypot(*(xy - here).T)
            for j in np.argsort(d):
                if d[j] > self.loop.radius:
                    break
                found.append((d[j], other, int(nodes[j])))
        found.sort()
        chosen: list[tuple[int, int]] = []
        for _, other, j in found:
            # neighbours of a chosen candidate share its local map
            if any(o == other and abs(j - c) <= self.seq.local_map for o, c in chosen):
                continue
            chosen.append((other, j))
            if len(chosen) == self.loop.candidates:
                break
        return chosen

    def _close(self, robot: int, i: int, other: int, j: int, seeded: bool = False) -> bool:
        """Try a loop closure: robot's node i matched against other's node
        j; True if one was added that moves the estimate (see `news`)."""
        self.stats["seeded_tried" if seeded else "loop_tried"] += 1
        half = self.seq.local_map // 2
        ref = self.local_map(other, j, half, half)
        guess = between(self.graph.pose_array(other, j), self.graph.pose_array(robot, i))
        q = self.points(robot, i)
        # where the estimate is already consistent ICP alone confirms it;
        # anywhere else only the best of a window search, if unambiguous, counts
        m = match(ref, q, guess, self.ms)
        if not (self._good(m) and self._small(between(guess, m.pose), self.loop.confirm)):
            m = match(ref, q, guess, self.ms, self.loop.window_xy, self.loop.window_theta)
            if not (self._good(m) and m.ambiguity <= self.loop.max_ambiguity):
                return False
        self.stats["seeded_accepted" if seeded else "loop_accepted"] += 1
        self._add_match(other, j, robot, i, m, self.loop.kernel, self.loop.k)
        return not self._small(between(guess, m.pose), self.loop.news)

    @staticmethod
    def _small(delta, limits) -> bool:
        return bool(np.hypot(delta[0], delta[1]) <= limits[0] and abs(delta[2]) <= limits[1])

    def _good(self, m: Match | None) -> TypeGuard[Match]:
        return m is not None and m.inlier_ratio >= self.loop.min_inliers and m.worst_sigma() <= self.loop.max_sigma

    def _add_match(self, ra: int, a: int, rb: int, b: int, m: Match, kernel, k) -> None:
        model = robust(gaussian(covariance=m.covariance), kernel, k)
        self.graph.add_factor(gtsam.BetweenFactorPose2(pose_key(ra, a), pose_key(rb, b), pose2(m.pose), model), ra)

    def on_detection(self, d, a, b) -> None:
        super().on_detection(d, a, b)
        t, i, j = d[0], d[1], d[2]
        pair = (min(i, j), max(i, j))
        if not self.graph.same_cluster(i, j) or t - self._last_seeded.get(pair, -np.inf) < self.loop.seeded_interval:
            return
        self._last_seeded[pair] = t
        ni, nj = self._nearest_scan_node(i, a[0]), self._nearest_scan_node(j, b[0])
        if ni is None or nj is None:
            return
        with self.timer.phase("scan_matching"):
            self._close(j, nj, i, ni, seeded=True)

    def _nearest_scan_node(self, robot: int, node: int) -> int | None:
        nodes = self.scan_nodes(robot, self.graph.nodes[robot] - 1)
        if len(nodes) == 0:
            return None
        return int(nodes[np.argmin(np.abs(self.tracks[robot].t[nodes] - self.tracks[robot].t[node]))])
