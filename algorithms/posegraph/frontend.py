"""The event loop both graph builders share: nodes with odometry factors,
robot detections with merging, replayed in time order.

Every robot's nodes (see `timeline`) and every measurement become events;
a measurement is handled once the nodes it attaches to exist. Subclasses
add their sensor: `landmark_graph` the landmark observations, `laser_graph`
scan matching and loop closures.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gtsam
import numpy as np

from mrslam.algorithms.interface import PhaseTimer
from mrslam.core.motion_model import OdometryNoise
from mrslam.core.se2 import compose, inverse
from mrslam.core.streams import Dataset

from .backend import SolverParams, gaussian, pose2
from .encounters import Encounter, EncounterNoise, MergeRule, encounter, relative_pose
from .keys import pose_key, robot_index
from .multirobot import MultiRobotGraph
from .timeline import KeyframeRule, Track, build_track

NODE, MEASUREMENT = 0, 1


@dataclass(frozen=True)
class CommonParams:
    solver: str = "batch"
    keyframe: KeyframeRule = KeyframeRule()
    odom_noise: OdometryNoise = OdometryNoise()
    odom_floor: tuple[float, float, float] = (0.002, 0.002, 0.002)
    encounter: EncounterNoise = EncounterNoise()
    merge: MergeRule = MergeRule()
    # While the data come in, the estimate new nodes and landmarks are
    # initialised from (and merges and loop-closure searches see) is
    # refreshed: by iSAM2 every `period` data seconds (0: at every event
    # time); in batch mode whenever a cluster has grown `batch_growth`
    # times since its last solve, which keeps the total cost a small
    # multiple of one final solve while the dead-reckoned part that
    # a solve starts from stays short.
    period: float = 0.0
    batch_growth: float = 1.5
    # data seconds between attempts to place one cluster in another's frame
    merge_retry: float = 1.0
    solver_params: SolverParams = SolverParams()


@dataclass
class Counters:
    dropped: dict[str, int] = field(default_factory=dict)

    def drop(self, what: str, n: int = 1) -> None:
        self.dropped[what] = self.dropped.get(what, 0) + n


class FrontEnd:
    def __init__(self, dataset: Dataset, params: CommonParams, timer: PhaseTimer):
        self.ds = dataset
        self.p = params
        self.timer = timer
        self.graph = MultiRobotGraph(params.solver, params.solver_params)
        self.robots = [robot_index(r) for r in dataset.robot_names()]
        self.streams = {robot_index(r): dataset.robots[r] for r in dataset.robot_names()}
        self.tracks: dict[int, Track] = {}
        self.pending: list[Encounter] = []
        self.counters = Counters()
        self._last_try: dict[tuple[int, int], float] = {}
        self.rng = np.random.default_rng(0)
        # robot -> (time it joined robot 1's frame, its start frame there)
        self.joined: dict[int, tuple[float, np.ndarray]] = {}

    # ------------------------------------------------------------ hooks

    def key_times(self, robot: int) -> np.ndarray:
        raise NotImplementedError

    def own_event_times(self, robot: int) -> np.ndarray:
        return np.zeros(0)

    def measurement_events(self) -> list[tuple]:
        """(ready time, robot, handler, payload) of the sensor's measurements."""
        return []

    def initial_guess(self, robot: int, i: int) -> np.ndarray:
        """Pose of node i in the frame of node i - 1, before any matching."""
        steps = self.tracks[robot].steps
        assert steps is not None  # build_tracks gave every track its steps
        return steps[i - 1]

    def after_node(self, robot: int, i: int, guess: np.ndarray) -> np.ndarray:
        """Add the sensor's factors for a new node; returns the (possibly
        refined) pose of node i in node i - 1's frame for its initial value."""
        return guess

    def after_insert(self, robot: int, i: int) -> None:
        """Factors that need node i's estimate (loop closures)."""

    def after_merge(self, t: float, joined: list[int], into: int) -> None:
        """Record when robots reached robot 1's frame, and their start
        frames there as estimated right after the merge."""
        if into != self.robots[0]:
            return
        for r in self.graph.cluster_of[into].robots:
            if r not in self.joined:
                start = compose(self.graph.pose_array(r, 0), inverse(self.tracks[r].odom[0]))
                self.joined[r] = (t, start)

    # ------------------------------------------------------------ set-up

    def _detections(self):
        """(t, observer, target, range, bearing, heading) of every detection
        of a robot that is in the data set."""
        out = []
        for i, rs in self.streams.items():
            d = rs.detections
            if d is None:
                continue
            ok = np.isin(d.robot, self.robots) & (d.robot != i)
            self.counters.drop("detections of robots not in the data set", int(np.sum(~ok)))
            for k in np.flatnonzero(ok):
                out.append(
                    (float(d.t[k]), i, int(d.robot[k]), float(d.range[k]), float(d.bearing[k]), float(d.heading[k]))
                )
        return out

    def build_tracks(self) -> None:
        self.detections = self._detections()
        for r in self.robots:
            odom = self.streams[r].odom
            ev = [self.own_event_times(r)]
            ev.append(np.array([d[0] for d in self.detections if r in (d[1], d[2])]))
            self.tracks[r] = build_track(
                r, odom, self.key_times(r), np.concatenate(ev), self.p.keyframe.merge_dt, self.scan_times(r)
            ).with_steps(self.p.odom_noise, self.p.odom_floor)

    def scan_times(self, robot: int):
        return None

    # ------------------------------------------------------------ loop

    def events(self) -> list[tuple]:
        ev: list[tuple] = []
        for r, tr in self.tracks.items():
            ev += [(float(t), NODE, r, i) for i, t in enumerate(tr.t)]
        if self.detections:
            t = np.array([d[0] for d in self.detections])
            ends = np.array([(d[1], d[2]) for d in self.detections])
            at: dict[tuple[int, int], tuple[bool, int, np.ndarray]] = {}
            for r, tr in self.tracks.items():
                rows = np.flatnonzero((ends[:, 0] == r) | (ends[:, 1] == r))
                inside, node, delta = tr.attach(t[rows])
                at |= {
                    (int(k), r): (bool(a), int(n), dl) for k, a, n, dl in zip(rows, inside, node, delta, strict=True)
                }
            for k, d in enumerate(self.detections):
                a, b = at[(k, d[1])], at[(k, d[2])]
                if not (a[0] and b[0]):
                    self.counters.drop("detections outside a robot's odometry")
                    continue
                ready = max(self.tracks[d[1]].t[a[1]], self.tracks[d[2]].t[b[1]])
                ev.append((float(ready), MEASUREMENT, d[1], (self.on_detection, (d, a[1:], b[1:]))))
        for ready, robot, handler, payload in self.measurement_events():
            ev.append((float(ready), MEASUREMENT, robot, (handler, payload)))
        ev.sort(key=lambda e: (e[0], e[1], e[2]))
        return ev

    def run(self) -> None:
        with self.timer.phase("build"):
            self.build_tracks()
            events = self.events()
        next_update = -np.inf
        for t, kind, robot, payload in events:
            if self.p.solver == "isam2":
                if t >= next_update:
                    with self.timer.phase("optimize"):
                        self.graph.optimize()
                    next_update = t + self.p.period
            else:
                with self.timer.phase("optimize"):
                    self.graph.optimize_grown(self.p.batch_growth)
            if kind == NODE:
                self.on_node(robot, payload)
            else:
                handler, args = payload
                handler(*args)
        # detections that came too soon after the last attempt get one more
        last = events[-1][0] if events else 0.0
        pairs = {(e.observer, e.target) for e in self.pending}
        for i, j in sorted(pairs):
            if not self.graph.same_cluster(i, j):
                self.try_merge(i, j, last, force=True)
        with self.timer.phase("optimize"):
            self.graph.optimize(final=True)

    def on_node(self, robot: int, i: int) -> None:
        tr = self.tracks[robot]
        if i == 0:
            self.graph.start(robot, tr.odom[0])
            if robot == self.robots[0]:
                self.joined[robot] = (float(tr.t[0]), np.zeros(3))
            self.after_node(robot, 0, np.zeros(3))
            self.after_insert(robot, 0)
            return
        assert tr.steps is not None and tr.step_cov is not None  # build_tracks set them
        with self.timer.phase("build"):
            self.graph.add_factor(
                gtsam.BetweenFactorPose2(
                    pose_key(robot, i - 1),
                    pose_key(robot, i),
                    pose2(tr.steps[i - 1]),
                    gaussian(covariance=tr.step_cov[i - 1]),
                ),
                robot,
            )
        rel = self.after_node(robot, i, self.initial_guess(robot, i))
        prev = self.graph.pose_array(robot, i - 1)
        j = self.graph.add_node(robot, pose2(compose(prev, rel)))
        assert j == i, (robot, i, j)
        self.after_insert(robot, i)

    # ------------------------------------------------------------ detections

    def on_detection(self, d, a, b) -> None:
        t, i, j, r, bearing, heading = d
        e = encounter(t, i, a[0], j, b[0], a[1], b[1], r, bearing, heading, self.p.encounter)
        if self.graph.same_cluster(i, j):
            self.graph.add_factor(e.factor, i)
            return
        self.pending.append(e)
        self.try_merge(i, j, t)

    def try_merge(self, i: int, j: int, t: float, force: bool = False) -> None:
        ci, cj = self.graph.cluster_of[i], self.graph.cluster_of[j]
        lo, hi = sorted((ci.lead, cj.lead))
        pair = (lo, hi)
        if not force and t - self._last_try.get(pair, -np.inf) < self.p.merge_retry:
            return
        self._last_try[pair] = t
        between_them = [
            e
            for e in self.pending
            if {self.graph.cluster_of[e.observer].lead, self.graph.cluster_of[e.target].lead} == set(pair)
        ]
        if not between_them:
            return
        # the clusters' estimates as they stand: the registration needs
        # them consistent over `merge.window` seconds, not globally
        T = relative_pose(between_them, ci.robots, self.graph.pose_array, self.p.merge, self.rng)
        if T is None:
            return
        # every pending detection inside the merged cluster becomes a factor
        members = ci.robots | cj.robots
        links = [e for e in self.pending if e.observer in members and e.target in members]
        self.pending = [e for e in self.pending if not (e.observer in members and e.target in members)]
        with self.timer.phase("merge"):
            ev = self.graph.merge(i, j, T, [e.factor for e in links], t)
        self.after_merge(t, ev.joined, ev.into)
