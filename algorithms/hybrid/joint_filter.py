"""The hybrid method's mode switch (the seed's Algorithm 3), for any number
of robots.

singleRobotSLAM: every robot runs its own grid RBPF in its own start
frame. Every `merge_interval_s` of data time, relativePose (Hough map
merging) is tried on the current best maps: while there is no joint
filter, on every pair of robots; afterwards, between the joint filter and
each robot still alone.

A success is committed as the seed's Algorithm 3 does, at once, with
`merge_rule: literal`; by default unless another placement explains the
walls nearly as well (`map_merging/wall_evidence.py`), or with `merge_rule:
confirmed` once a later attempt on grown maps agrees with it
(`map_merging/confirmation.py`; docs/methods.md, "Merge safeguard"). On a
committed success for robots a (the one whose frame is kept) and b:
particleRegeneration carries b's particles into a's frame through the
uncertain transform, batchUpdate pairs them with a's particles into one
set whose particles hold both poses and the fused map (Algorithm 1, 2;
together the phase `integration`), and from then on that joint filter is
updated by both robots' data (multipleRobotSLAM: the engine's filter with
one robot slot per merged robot, each reading updating its own slot, the
shared weights and the shared map). A robot that merges later joins the
same joint filter in the same way, with the joint filter as S^a.

The frame of the first robot of the first successful pair (the lower
index) is the common frame.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass, field, replace
from itertools import combinations

import numpy as np

from mrslam.algorithms.interface import PhaseTimer
from mrslam.algorithms.map_merging import MergeParams, MergeResult, carried_forward, recheck, relative_pose
from mrslam.algorithms.map_merging.confirmation import CHI2_3_999, MergeGate
from mrslam.algorithms.map_merging.wall_evidence import unaliased
from mrslam.algorithms.rbpf import DenseGrid, LaserGeometry, RBPFParams, ScanPiece
from mrslam.algorithms.rbpf.lineage import Lineage
from mrslam.algorithms.rbpf.pool_transfer import warm_up
from mrslam.core.se2 import compose, inverse

from .batch_update import FUSION_OPTIONS, PAIRING_OPTIONS, batch_update
from .regeneration import LUP_OPTIONS, regenerate
from .sightings import NONE, ScanLog, SightingLog, SightingRule, Sightings, Track, check
from .tracked import TrackedFilter

MERGE_RULES = ("evidence", "confirmed", "literal")
JOINT = "joint"  # the joint filter, where a pair of frames is named


@dataclass(frozen=True)
class HybridParams:
    """The hybrid method's parameters, built from its flat `params` by
    `hybrid.method.parse_params` (which also reads `acceptance_threshold`)."""

    merge_interval_s: float = 10.0  # data time between relativePose attempts
    min_scans: int = 5  # processed scans a robot needs before it is tried
    lup: str = "mean"  # how a particle's map follows the uncertain transform
    pairing: str = "permutation"  # how batchUpdate draws pairs
    fusion: str = "lazy"  # fused tiles written in the batch update, or on first use
    lazy_scans: int = 10  # lazy: joint-filter scans after a join before the rest is filled
    # which successful relativePose merges (docs/methods.md, "Merge safeguard"): "literal", the
    # first, as Algorithm 3; "evidence", the first whose best hypothesis is not aliased by wall
    # evidence; "confirmed", one that later agreeing successes confirm
    merge_rule: str = "evidence"
    merge_alias_share: float = 0.7  # evidence: wall evidence a distinct hypothesis may reach, of the best's
    merge_sightings: bool = True  # evidence: also refuse a placement the robots' sightings refute (`sightings.py`)
    # the best hypotheses of a pair's last attempt scored again at its next (`map_merging.carried_forward`)
    merge_carry: int = 0
    merge_confirmations: int = 1  # confirmed: later agreeing successes a merge waits for
    merge_gate_chi2: float = CHI2_3_999  # their agreement gate (squared Mahalanobis distance) ...
    merge_gate_floor_m: float = 0.3  # ... with these sd added to each attempt's (maps change between attempts)
    merge_gate_floor_deg: float = 3.0
    merge_gate_wall: float = 0.6  # wall agreement each of them needs (relativePose's own check: 0.45)
    merge_gate_growth: float = 0.1  # a confirmation needs this many more agreeing walls than the candidate
    # an attempt without a success of its own also rechecks the pending
    # candidate on the grown maps (`map_merging.recheck`)
    merge_gate_recheck: bool = False
    rbpf: RBPFParams = field(default_factory=RBPFParams)
    merge: MergeParams = field(default_factory=MergeParams)

    def __post_init__(self):
        if self.merge_rule not in MERGE_RULES:
            raise ValueError(f"merge_rule must be one of {MERGE_RULES}, got {self.merge_rule!r}")
        if not 0.0 < self.merge_alias_share <= 1.0:
            raise ValueError(f"merge_alias_share must be in (0, 1], got {self.merge_alias_share}")
        if self.lup not in LUP_OPTIONS:
            raise ValueError(f"lup must be one of {LUP_OPTIONS}, got {self.lup!r}")
        if self.pairing not in PAIRING_OPTIONS:
            raise ValueError(f"pairing must be one of {PAIRING_OPTIONS}, got {self.pairing!r}")
        if self.fusion not in FUSION_OPTIONS:
            raise ValueError(f"fusion must be one of {FUSION_OPTIONS}, got {self.fusion!r}")
        if self.merge_carry < 0:
            raise ValueError(f"merge_carry must be >= 0, got {self.merge_carry}")
        if self.lazy_scans < 0:
            raise ValueError(f"lazy_scans must be >= 0, got {self.lazy_scans}")
        if not self.merge_interval_s > 0:
            raise ValueError(f"merge_interval_s must be > 0, got {self.merge_interval_s}")
        if self.merge_confirmations < 0:
            raise ValueError(f"merge_confirmations must be >= 0, got {self.merge_confirmations}")
        if not self.merge_gate_chi2 > 0:
            raise ValueError(f"merge_gate_chi2 must be > 0, got {self.merge_gate_chi2}")
        if min(self.merge_gate_floor_m, self.merge_gate_floor_deg) < 0:
            raise ValueError("merge_gate_floor_m and merge_gate_floor_deg must be >= 0")
        if not 0.0 <= self.merge_gate_wall <= 1.0:
            raise ValueError(f"merge_gate_wall must be in [0, 1], got {self.merge_gate_wall}")
        if self.merge_gate_growth < 0:
            raise ValueError(f"merge_gate_growth must be >= 0, got {self.merge_gate_growth}")


@dataclass
class Robot:
    name: str
    laser: LaserGeometry
    filter: TrackedFilter | None  # its own filter while alone
    slot: int | None = None  # its slot in the joint filter once merged
    lineage: Lineage | None = None  # its own filter's lineage, kept after it joined


@dataclass
class MergeEvent:
    robot: str
    into: str  # the robot whose frame it joined (the common one)
    t: float
    transform: np.ndarray  # mu: robot's start frame in the common frame
    covariance: np.ndarray
    acceptance: float
    integration_s: float  # wall
    integration_cpu_s: float  # this process's CPU (the machine may be shared)
    attempts: int
    tiles_computed: int = 0  # distinct fused tiles the batch update wrote


class HybridSLAM:
    """State of the hybrid method over a run: feed readings with `step`,
    call `try_merges` when merging is due, read the results at the end."""

    def __init__(
        self,
        lasers: dict[str, LaserGeometry],
        params: HybridParams,
        seed: int,
        timer: PhaseTimer | None = None,
        sightings: SightingLog | None = None,
    ):
        self.params = params
        # robot sightings, when the rule reads them and the dataset states its detector
        use = sightings is not None and params.merge_rule == "evidence" and params.merge_sightings
        self.sightings = sightings if use else None
        self.sighting_rule = SightingRule()
        self.scan_logs = {name: ScanLog() for name in lasers} if use else {}
        self.unseen = 0  # successes the sightings refused
        self.timer = timer
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 0, 7]))
        self.robots: dict[str, Robot] = {}
        for k, (name, laser) in enumerate(lasers.items()):
            index = int(name[5:]) if name.startswith("robot") and name[5:].isdigit() else k + 1
            rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
            self.robots[name] = Robot(name, laser, TrackedFilter(params.rbpf, laser, seed=rng, timer=timer))
        self.joint: TrackedFilter | None = None
        self.anchor: str | None = None
        self.events: list[MergeEvent] = []
        self.attempts = 0
        self.failures: dict[str, int] = {}  # attempts of a robot that did not merge it
        self.aliased = 0  # successes the evidence rule refused as aliased
        self.gate = MergeGate(
            params.merge_confirmations if params.merge_rule == "confirmed" else 0,
            params.merge_gate_chi2,
            (params.merge_gate_floor_m, np.radians(params.merge_gate_floor_deg)),
            params.merge_gate_wall,
            params.merge_gate_growth,
        )
        self.tried: dict[tuple[str, str], tuple[int, int]] = {}
        # per pair of frames, the hypotheses its last attempt carries into the next
        self.carried: dict[tuple[str, str], list[np.ndarray]] = {}
        self.lazy_left = 0  # joint scans until the pending fused tiles are all filled
        self.retired_cast = 0  # scans cast for full maps by filters that joined since
        warm_up()

    # ------------------------------------------------------------ feeding

    def _phase(self, name: str):
        return self.timer.phase(name) if self.timer is not None else nullcontext()

    def step(self, name: str, t: float, odom_pose, ranges) -> bool:
        r = self.robots[name]
        if r.slot is None:
            assert r.filter is not None  # alone: its own filter
            processed = r.filter.step(odom_pose, ranges, t=t)
            if processed and self.scan_logs:
                self.scan_logs[name].add(t, ranges)
            return processed
        assert self.joint is not None  # merged: a joint filter
        processed = self.joint.step(odom_pose, ranges, t=t, robot=r.slot)
        if processed and self.scan_logs:
            self.scan_logs[name].add(t, ranges)
        if processed and self.lazy_left > 0:
            self.lazy_left -= 1
            if self.lazy_left == 0:
                # Most fused tiles nobody reads belong to particles that die in
                # the first resamplings after a join; past those, filling what
                # is left at once costs less than checking for it scan by scan.
                self.joint.maps.materialise_all()
        return processed

    def merged(self) -> list[str]:
        return [n for n, r in self.robots.items() if r.slot is not None]

    def alone(self) -> list[str]:
        return [n for n, r in self.robots.items() if r.slot is None]

    def _processed(self, r: Robot) -> int:
        if r.slot is not None:
            assert self.joint is not None
            return self.joint.robots[r.slot].processed
        assert r.filter is not None
        return r.filter.robots[0].processed

    # ------------------------------------------------------------ merging

    def try_merges(self, t: float) -> None:
        """relativePose on the current best maps, and the switch to (or the
        growth of) the joint filter where it succeeds. A pair is tried again
        only once one of its maps has taken in a new scan."""
        p = self.params
        ready = [r for r in self.robots.values() if r.slot is None and self._processed(r) >= p.min_scans]
        if self.joint is None:
            for a, b in combinations(ready, 2):
                if not self._due((a.name, b.name), (self._processed(a), self._processed(b))):
                    continue
                assert a.filter is not None and b.filter is not None  # ready: alone
                attempt = self._relative_pose(a.filter, b.filter, (a.name, b.name))
                result = self._commit(f"{a.name}+{b.name}", *attempt, t, b.name, [a.name])
                if result is not None:
                    self.merge(
                        b.name, result.transform, result.covariance, t, into=a.name, acceptance=result.acceptance
                    )
                    break
            if self.joint is None:
                return
        for b in ready:
            if b.slot is not None or not self._due((JOINT, b.name), (self._joint_processed(), self._processed(b))):
                continue
            assert b.filter is not None
            result = self._commit(
                b.name, *self._relative_pose(self.joint, b.filter, (JOINT, b.name)), t, b.name, self.merged()
            )
            if result is not None:
                self.merge(b.name, result.transform, result.covariance, t, acceptance=result.acceptance)

    def _due(self, key: tuple[str, str], stamp: tuple[int, int]) -> bool:
        if self.tried.get(key) == stamp:
            return False
        self.tried[key] = stamp
        return True

    def _joint_processed(self) -> int:
        assert self.joint is not None
        return sum(s.processed for s in self.joint.robots)

    def _relative_pose(
        self, fa: TrackedFilter, fb: TrackedFilter, frames: tuple[str, str]
    ) -> tuple[MergeResult, tuple[DenseGrid, DenseGrid]]:
        """relativePose's result, and the two maps it was run on; `frames`
        names map a's and map b's frames (`JOINT`: the joint filter's)."""
        with self._phase("map_merging"):
            self.attempts += 1
            map_a = self.joint_map(endpoints=False) if fa is self.joint else fa.map_of(endpoints=False)
            map_b = fb.map_of(endpoints=False)
            carried = self._carried(frames)
            result = relative_pose(map_a, map_b, self.params.merge, carried)
            if self.params.merge_carry:
                # an attempt without hypotheses (too little map yet) keeps the earlier ones
                self.carried[frames] = carried_forward(result, self.params.merge_carry) or carried
        return result, (map_a, map_b)

    def _carried(self, frames: tuple[str, str]) -> list[np.ndarray]:
        """What earlier attempts carry into this one. The joint filter's
        frame is its anchor's, so its first attempt with robot b starts
        from the anchor's own attempts with b."""
        if not self.params.merge_carry:
            return []
        if frames in self.carried or frames[0] != JOINT:
            return self.carried.get(frames, [])
        anchor, b = self.anchor, frames[1]
        assert anchor is not None  # the joint filter has one
        if (anchor, b) in self.carried:
            return self.carried[anchor, b]
        return [inverse(c) for c in self.carried.get((b, anchor), [])]

    def _commit(
        self,
        key: str,
        result: MergeResult,
        maps: tuple[DenseGrid, DenseGrid],
        t: float,
        name_b: str,
        side_a: list[str],
    ) -> MergeResult | None:
        """The relativePose outcome to merge with now (`MergeGate`), or None;
        `side_a` the robots of map a (b's is `name_b`)."""
        score = result.best.score if result.best is not None else None
        wall, agreeing = (score.wall_agreement, score.agreeing_occupied) if score is not None else (0.0, 0)
        success = result.success
        if success and self.params.merge_rule == "evidence":
            success = unaliased(result.hypotheses, self.params.merge_alias_share, self.params.merge)[0]
            self.aliased += not success
            if success and self.sightings is not None:
                with self._phase("map_merging"):
                    seen = self.sighted(result.transform, side_a, name_b)
                success = not seen.refutes(self.sighting_rule)
                self.unseen += not success
        if self.gate.offer(key, success, result.transform, result.covariance, t, wall, agreeing):
            return result
        cand = self.gate.pending(key)
        if self.params.merge_gate_recheck and not result.success and cand is not None:
            with self._phase("map_merging"):
                ev = recheck(maps[0], maps[1], cand.transform, result, self.params.merge)
            if ev is not None and self.gate.reverify(key, ev.transform, ev.wall_agreement, ev.agreeing_occupied):
                assert cand.stated is not None  # every candidate the gate makes keeps it
                return replace(result, transform=ev.transform, covariance=cand.stated, acceptance=ev.acceptance)
        self.failures[name_b] = self.failures.get(name_b, 0) + 1
        return None

    def sighted(self, transform, side_a: list[str], name_b: str) -> Sightings:
        """What the robots' sightings say of placing `name_b`'s frame at
        `transform` in side a's (`sightings.check`)."""
        if self.sightings is None:
            return NONE
        tracks = {n: self._track(n) for n in [*side_a, name_b]}
        a = {n: tracks[n] for n in side_a}
        return check(
            transform,
            a,
            {name_b: tracks[name_b]},
            self.sightings.detections,
            self.sightings.detector,
            self.sighting_rule,
        )

    def _track(self, name: str) -> Track:
        t, pose = self.trajectory(name)
        return self.scan_logs[name].track(np.asarray(t, float), np.asarray(pose, float), self.robots[name].laser)

    def merge(
        self, name: str, transform, covariance, t: float, into: str | None = None, acceptance: float = float("nan")
    ) -> MergeEvent:
        """Algorithms 1 and 2: robot `name`'s particles into the joint
        filter, through the uncertain transform N(transform, covariance) of
        its start frame in the joint filter's frame (robot `into`'s, which
        starts the joint filter if there is none yet). The method calls it
        with relativePose's result; the benchmark also with a known one."""
        if self.joint is None:
            assert into is not None, "the first merge names the robot whose frame it joins"
            a = self.robots[into]
            self.joint, self.anchor = a.filter, a.name
            a.slot, a.lineage, a.filter = 0, None, None
        assert self.joint is not None and self.anchor is not None
        b = self.robots[name]
        fb = b.filter
        assert fb is not None, f"{name} has merged already"
        clock = PhaseTimer()
        with self._phase("integration"), clock.phase("integration"):
            regen = regenerate(
                fb.poses(0),
                fb.log_weights,
                fb.cumulative,
                self.joint.n,
                transform,
                covariance,
                self.rng,
                lup=self.params.lup,
                pool=fb.maps,
                map_groups=None if self.params.lup == "mean" else _map_groups(fb),
            )
            out = batch_update(
                self.joint,
                regen,
                b.laser,
                b.name,
                self.rng,
                self.params.pairing,
                defer=self.params.fusion == "lazy",
                last_odom_b=fb.robots[0].last_odom,
            )
        if self.joint.maps.deferred is not None:
            self.joint.maps.deferred.timer = self.timer
            self.lazy_left = self.params.lazy_scans
        b.slot, b.lineage, b.filter = out.slot, fb.lineage, None
        self.retired_cast += fb.scans_cast_for_maps
        event = MergeEvent(
            robot=name,
            into=self.anchor,
            t=float(t),
            transform=np.array(transform, float),
            covariance=np.array(covariance, float),
            acceptance=float(acceptance),
            integration_s=clock.totals["integration"],
            integration_cpu_s=clock.cpu["integration"],
            attempts=self.failures.get(name, 0) + 1,
            tiles_computed=out.tiles_computed,
        )
        self.events.append(event)
        return event

    # ------------------------------------------------------------ results

    def best(self) -> int:
        assert self.joint is not None
        return self.joint.best_particle()

    def scans_cast_for_maps(self) -> int:
        """Scans cast to build full maps over the run (endpoint-only particle maps)."""
        filters = [r.filter for r in self.robots.values() if r.filter is not None]
        return self.retired_cast + sum(f.scans_cast_for_maps for f in filters + [self.joint] if f is not None)

    def joint_map(self, particle: int | None = None, **dense) -> DenseGrid:
        """The joint filter's full map of `particle` (default: the best).
        With endpoint-only particle maps it is cast from the joint lineage's
        scans and, for each robot that joined, the scans of its own filter
        before it joined, along the ancestry of the particle it was paired
        from and moved by that particle's transform (as `trajectory` reads
        its path)."""
        assert self.joint is not None
        i = self.best() if particle is None else int(particle)
        extra = []
        if self.joint.endpoint_maps:
            for r in self.robots.values():
                if r.slot is None or r.lineage is None:
                    continue
                parent = int(self.joint.carried[f"{r.name}.parent"][i])
                delta = self.joint.carried[f"{r.name}.delta"][i]
                pre = r.lineage.inserts(parent)
                if pre:
                    poses = compose(delta, np.array([x.pose for x in pre]))
                    extra.append(ScanPiece(r.laser, poses, np.array([x.ranges for x in pre])))
        return self.joint.map_of(i, extra=extra, **dense)

    def trajectory(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Best particle's path of robot `name` at its processed scans: in
        its own frame if it never merged, else in the common frame, its
        pre-merge part carried by the transform its particle was
        regenerated with."""
        r = self.robots[name]
        if r.slot is None:
            assert r.filter is not None
            return r.filter.trajectory(0)
        assert self.joint is not None
        best = self.best()
        t_post, post = self.joint.trajectory(r.slot, best)
        if r.lineage is None:
            return t_post, post
        parent = int(self.joint.carried[f"{name}.parent"][best])
        delta = self.joint.carried[f"{name}.delta"][best]
        t_pre, pre = r.lineage.path(parent, 0)
        pre = compose(delta, pre) if len(pre) else pre
        keep = t_post > (t_pre[-1] if len(t_pre) else -np.inf)
        return np.concatenate([t_pre, t_post[keep]]), np.concatenate([pre, post[keep]])


def _map_groups(f: TrackedFilter) -> np.ndarray:
    """Label per particle: equal labels, equal maps (identical tile tables)."""
    rows = f.maps.tables.reshape(f.n, -1)
    _, labels = np.unique(rows, axis=0, return_inverse=True)
    return labels.ravel()
