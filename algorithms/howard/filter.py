"""Howard's multi-robot particle filter (IJRR 2006) on the grid RBPF engine.

One `ParticleFilter` whose particles hold a pose of every robot in the
filter and ONE shared map. Each robot reading moves its robot's pose by the
proposal (odometry sample refined by scan matching), multiplies the
particle's weight by the scan likelihood and is ray cast into the shared
map; resampling is the engine's selective one.

Known initial poses: every robot is in the filter from its first reading.

Unknown initial poses: the filter starts with the root robot (robot 1) in
its own odometry frame (the common frame). At the first detection between a
robot in the filter and one outside it, every particle places the newcomer
at x_anchor (+) Delta (Delta exact, as Howard; `encounter_noise` draws one
per particle from the detection noise instead). The newcomer gets two robot
slots: a causal queue for its data after the encounter and an acausal queue
for its data before it, replayed backwards in time by a virtual robot (see
`queues`). Later detections between robots already in the filter are not
used (Howard uses the first one only and has no recovery from a wrong one).
A detection swept by a virtual robot can also bring in a third robot (an
"acausal" encounter); that robot's data from the encounter up to the
present are then a backlog, processed at once (counted as integration).

Interleaving of the queues (`interleave`):
- "causal_first" (default, the paper's scheme as this package reads it: the
  filter stays current with the causal data and spends its spare capacity on
  the acausal queues): after each causal reading, up to `acausal_per_step`
  acausal readings (None: all of them, i.e. offline, with no real-time
  clock, the acausal queue is drained right after the encounter reading);
  `acausal_per_step: 1` is a strict round-robin.
- "end": every acausal queue is replayed after the last causal reading.
The interleaving is a *reconstruction*: Howard's paper was not at hand. The
default also matches how the hybrid paper reports Howard's cost: one block
("about 12 s") spent updating the maps at the merge.

Phases, which do not overlap (a stacked bar of them adds up to the run):
the engine's own ("motion", "scan_matching", "resampling", "map_update") for
the causal readings, as in `rbpf` and `hybrid`; "integration" for ALL work
on the acausal queues (backward replays, and the backlogs of robots brought
in by them), with the engine's timer off meanwhile; "encounter" for placing
the newcomers.
"""

from __future__ import annotations

import time
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrslam.algorithms.interface import PhaseTimer
from mrslam.algorithms.rbpf import ParticleFilter, RBPFParams
from mrslam.core.se2 import compose

from .encounter import DEFAULT_SIGMA, Detection, DetectionLog
from .queues import AcausalQueue, CausalQueue, RobotLog

INTERLEAVE = ("causal_first", "end")

# The engine's settings that differ for Howard's joint filter: full particle
# maps, where the free space the filter's robots saw keeps a newcomer's
# misplaced walls out of the shared map (docs/methods.md, "The RBPF engine's particle
# maps").
ENGINE_DEFAULTS: dict[str, Any] = {"particle_maps": "full"}


@dataclass(frozen=True)
class HowardFilterParams:
    """The filter's own parameters, beside the engine's RBPFParams."""

    encounter_noise: bool = False
    encounter_sigma: tuple[float, float, float] = DEFAULT_SIGMA  # range [m], bearing, heading [rad]
    interleave: str = "causal_first"
    acausal_per_step: int | None = None

    def __post_init__(self):
        if self.interleave not in INTERLEAVE:
            raise ValueError(f"interleave must be one of {INTERLEAVE}, got {self.interleave!r}")
        if self.acausal_per_step is not None and (
            int(self.acausal_per_step) != self.acausal_per_step or self.acausal_per_step < 1
        ):
            raise ValueError(f"acausal_per_step must be a positive integer or null, got {self.acausal_per_step!r}")
        s = tuple(float(v) for v in self.encounter_sigma)
        if len(s) != 3 or not all(np.isfinite(v) and v >= 0 for v in s):
            raise ValueError(f"encounter_sigma must be three non-negative numbers, got {self.encounter_sigma!r}")
        object.__setattr__(self, "encounter_sigma", s)


@dataclass
class Member:
    """A robot in the filter."""

    name: str
    t: float  # when it joined
    via: str  # "root", "oracle" or "encounter"
    forward: CausalQueue
    backward: AcausalQueue | None = None
    detection: Detection | None = None  # the detection it joined by
    anchor: str | None = None  # the robot it was placed from
    acausal: bool = False  # joined through a virtual robot's detection
    backward_s: float = 0.0  # wall time of its backward replay and backlog


@dataclass
class _Join:
    detection: Detection
    anchor: str
    queue: CausalQueue | AcausalQueue


class HowardFilter:
    def __init__(
        self,
        logs: dict[str, RobotLog],
        params: RBPFParams | None = None,
        filter_params: HowardFilterParams | None = None,
        seed=0,
        timer: PhaseTimer | None = None,
    ):
        self.logs = logs
        self.params = params or RBPFParams(**ENGINE_DEFAULTS)
        self.filter_params = filter_params or HowardFilterParams()
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        filter_ss, noise_ss = ss.spawn(2)
        self.pf = ParticleFilter(self.params, seed=np.random.default_rng(filter_ss), timer=timer)
        self.noise_rng = np.random.default_rng(noise_ss)
        self.timer = timer
        self.members: dict[str, Member] = {}
        self.detections: DetectionLog = DetectionLog([], {})
        self.unused_detections: set = set()  # between robots already in the filter
        self.now = -np.inf

    # ------------------------------------------------------------ set-up

    def start_root(self, name: str) -> None:
        """`name` alone in the filter; its odometry frame is the common frame."""
        self._add_from_start(name, np.zeros(3), "root")

    def start_known(self, frames: dict[str, np.ndarray]) -> None:
        """Every robot in the filter from its first reading; `frames[r]` is
        the pose of r's odometry start frame in the common frame."""
        for name, frame in frames.items():
            self._add_from_start(name, frame, "oracle")

    def _add_from_start(self, name: str, frame, via: str) -> None:
        log = self.logs[name]
        t0 = float(log.t[0]) if len(log) else 0.0
        q = CausalQueue(self.pf, log, compose(np.asarray(frame, float), log.odom_at(t0)), t0, include_t0=True)
        self.members[name] = Member(name=name, t=t0, via=via, forward=q)

    # ------------------------------------------------------------ running

    def run(self, detections: DetectionLog | None = None) -> None:
        """Feed every reading in time order (ties: in the order of `logs`), joining
        robots at their encounters, then finish every queue."""
        self.detections = detections or DetectionLog([], {})
        self._by_robot = {}
        for r in self.logs:
            dets = self.detections.involving(r)
            self._by_robot[r] = (np.array([d.t for d in dets], dtype=float), dets)
        rank = {name: k for k, name in enumerate(self.logs)}
        events = sorted((float(t), rank[name], name) for name, log in self.logs.items() for t in log.t)
        for t, _, name in events:
            self.now = t
            m = self.members.get(name)
            if m is None:
                continue  # not in the filter yet: its data wait
            joins: list[_Join] = []
            while m.forward.pending(self.now):
                joins += self._sweep(m.forward, name)
            self._handle(joins)
            if self.filter_params.interleave == "causal_first":
                self._serve_acausal(self.filter_params.acausal_per_step)
        self.now = np.inf
        while True:
            self._serve_acausal(None)
            late = [m for m in self.members.values() if m.forward.pending(self.now)]
            if not late:
                return
            for m in late:
                joins = []
                while m.forward.pending(self.now):
                    joins += self._sweep(m.forward, m.name)
                self._handle(joins)

    def _phase(self, name: str):
        return self.timer.phase(name) if self.timer is not None else nullcontext()

    @contextmanager
    def _integration(self, member: Member):
        """Time acausal work as "integration" alone: the engine's phases
        would count it a second time."""
        self.pf.timer = None
        t0 = time.perf_counter()
        try:
            with self._phase("integration"):
                yield
        finally:
            member.backward_s += time.perf_counter() - t0
            self.pf.timer = self.timer

    def _sweep(self, queue, name: str) -> list[_Join]:
        """Advance `queue` by one reading; the detections in the time it
        swept that could bring a robot outside the filter in."""
        lo, hi = queue.advance()
        times, dets = self._by_robot[name]
        if queue.direction > 0:  # (lo, hi]
            a, b = np.searchsorted(times, lo, "right"), np.searchsorted(times, hi, "right")
        else:  # [lo, hi)
            a, b = np.searchsorted(times, lo, "left"), np.searchsorted(times, hi, "left")
        out = []
        own = self.members[name].detection
        for d in dets[a:b]:
            if d is own:
                continue
            if d.other(name) in self.members:
                self.unused_detections.add((d.t, d.observer, d.target))
            else:
                out.append(_Join(d, name, queue))
        return out

    def _handle(self, joins: list[_Join]) -> None:
        """Join the newcomers of `joins` (the first detection of each), then
        bring the causal queues of robots that joined in the past up to now."""
        todo = list(joins)
        while todo:
            j = todo.pop(0)
            newcomer = j.detection.other(j.anchor)
            if newcomer in self.members:
                continue
            with self._phase("encounter"):
                m = self._join(j)
            if m.acausal:
                with self._integration(m):
                    while m.forward.pending(self.now):
                        todo += self._sweep(m.forward, newcomer)

    def _join(self, j: _Join) -> Member:
        d, anchor = j.detection, j.anchor
        newcomer = d.other(anchor)
        at = j.queue.pose_at(d.t)
        if self.filter_params.encounter_noise:
            delta = d.sample_deltas(anchor, self.filter_params.encounter_sigma, self.pf.n, self.noise_rng)
        else:
            delta = d.delta(anchor)
        poses = compose(at, delta)
        log = self.logs[newcomer]
        m = Member(
            name=newcomer,
            t=d.t,
            via="encounter",
            forward=CausalQueue(self.pf, log, poses, d.t),
            backward=AcausalQueue(self.pf, log, poses, d.t),
            detection=d,
            anchor=anchor,
            acausal=j.queue.direction < 0,
        )
        self.members[newcomer] = m
        return m

    def _serve_acausal(self, budget: int | None) -> None:
        """Up to `budget` acausal readings (None: until every acausal queue
        is empty), round-robin over the robots in the order they joined."""
        done = 0
        while budget is None or done < budget:
            waiting = [m for m in self.members.values() if m.backward is not None and m.backward.pending()]
            if not waiting:
                return
            for m in waiting:
                if budget is not None and done >= budget:
                    return
                with self._integration(m):
                    joins = self._sweep(m.backward, m.name)
                done += 1
                self._handle(joins)

    # ------------------------------------------------------------ results

    def best(self) -> int:
        return self.pf.best_particle()

    def trajectory(self, name: str, particle: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(t, poses) of `name` in the common frame at its processed scans:
        the virtual robot's poses before the encounter, the robot's after,
        along the ancestry of `particle` (default: the best one)."""
        m = self.members[name]
        p = self.best() if particle is None else particle
        parts = [self.pf.trajectory(m.forward.slot, p)]
        if m.backward is not None:
            parts.append(self.pf.trajectory(m.backward.slot, p))
        t = np.concatenate([a for a, _ in parts])
        pose = np.concatenate([b for _, b in parts]).reshape(-1, 3)
        order = np.argsort(t, kind="stable")
        t, pose = t[order], pose[order]
        keep = np.concatenate([[True], np.diff(t) > 0]) if len(t) else np.zeros(0, bool)
        return t[keep], pose[keep]

    def start_in_common(self, name: str, particle: int | None = None) -> np.ndarray:
        """The pose of `name`'s odometry start frame in the common frame, in
        `particle` (default: the best one): after its backward replay, where
        the virtual robot ended up."""
        m = self.members[name]
        p = self.best() if particle is None else particle
        q = m.backward if m.backward is not None else m.forward
        return q.start_frame()[p]

    def processed(self, name: str) -> tuple[int, int]:
        """Scans processed (causal, acausal) of `name`."""
        m = self.members[name]
        return m.forward.processed, (m.backward.processed if m.backward is not None else 0)
