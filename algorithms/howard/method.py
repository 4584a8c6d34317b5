"""Method `howard`: A. Howard, "Multi-robot simultaneous localization and
mapping using particle filters", IJRR 25(12), 2006 - the baseline of the
hybrid paper's claims. See the package for the filter.

Params (besides any field of `RBPFParams`, e.g. ``particles``; the
engine's ``particle_maps`` defaults to "full" here, `howard.ENGINE_DEFAULTS`):
- ``init``: "encounter" (default; unknown initial poses, robots join at
  their first detection of / by a robot already in the filter) or "oracle"
  (known initial poses: the runner's true start poses, labelled
  oracle-initialised).
- ``encounter_noise``: false (default: the detection's relative pose is
  exact, as Howard) or true (one draw per particle from the detection noise).
- ``encounter_sigma``: [range m, bearing rad, heading rad] of that noise;
  default from the data set's protocol where it states it, else
  `howard.DEFAULT_SIGMA`.
- ``interleave``: "causal_first" (default) or "end"; ``acausal_per_step``:
  null (default) or a positive integer (see `howard.filter`).

Result: the best particle's trajectory of every robot in the filter at its
processed scans, in the common frame (robot 1's odometry start frame; a
newcomer's poses before its encounter come from the backward replay); one
`Merge` per newcomer (via "encounter", t = the detection's time,
start_in_common = its odometry start frame in the best particle after the
replay); the best particle's shared map. Robots that never meet the filter
are left out and named in `notes`. When nobody meets robot 1, there is no
common frame: every robot is then reported in its own frame
(frame="per_robot"), robot 1 from the filter, each other robot from its own
single-robot RBPF, and `notes` says so.

Phases (disjoint, so that they add up to the run): the engine's ("motion",
"scan_matching", "resampling", "map_update") for the causal readings and the
no-merge fallback, as `rbpf` and `hybrid` report them; "integration": ALL
work spent on the acausal queues (the backward replays, plus the backlog of
a robot brought in by a detection that a backward replay swept), with the
engine's timer off meanwhile: this is what the hybrid paper's "about 12 s"
refers to; "encounter" (placing newcomers); "map_export".

Fairness with `hybrid` (what the two share and where they differ): docs/methods.md,
"Fairness: hybrid and Howard".
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mrslam.algorithms.interface import Merge, MethodDeclaration, MethodResult, PhaseTimer
from mrslam.algorithms.params import load_flat
from mrslam.algorithms.rbpf import RBPFParams, run_robot
from mrslam.core.se2 import between, compose, inverse
from mrslam.core.streams import Dataset, Poses

from . import (
    DEFAULT_SIGMA,
    ENGINE_DEFAULTS,
    HowardFilter,
    HowardFilterParams,
    RobotLog,
    collect_detections,
    protocol_sigma,
)

INIT = ("encounter", "oracle")


@dataclass(frozen=True)
class HowardParams:
    """The method's parameters (see the module docstring); every key of the
    flat `params` that is not one of these is an RBPFParams field."""

    init: str = "encounter"
    encounter_noise: bool = False
    encounter_sigma: tuple[float, float, float] | None = None  # None: the protocol's, else DEFAULT_SIGMA
    interleave: str = "causal_first"
    acausal_per_step: int | None = None
    rbpf: RBPFParams = field(default_factory=lambda: RBPFParams(**ENGINE_DEFAULTS))

    def __post_init__(self):
        if self.init not in INIT:
            raise ValueError(f"init must be one of {INIT}, got {self.init!r}")
        self.filter_params(None)  # HowardFilterParams checks the other settings

    def filter_params(self, dataset: Dataset | None) -> HowardFilterParams:
        """The filter's own parameters on `dataset` (None: not known yet)."""
        sigma = self.encounter_sigma
        if sigma is None and dataset is not None and self.init == "encounter" and self.encounter_noise:
            sigma = protocol_sigma(dataset)
        return HowardFilterParams(
            encounter_noise=self.encounter_noise,
            encounter_sigma=sigma or DEFAULT_SIGMA,
            interleave=self.interleave,
            acausal_per_step=self.acausal_per_step,
        )


def parse_params(params: Mapping[str, Any] | None) -> HowardParams:
    return load_flat(HowardParams, ENGINE_DEFAULTS | dict(params or {}), rest="rbpf")


def start_frames(dataset: Dataset, initial_poses: dict, root: str) -> dict[str, np.ndarray]:
    """Each robot's odometry start frame in the root's, from the true poses
    at the first odometry stamp (the runner's `initial_poses`)."""
    frame = {}
    for r in dataset.robot_names():
        if r not in initial_poses:
            raise ValueError(f"init: oracle needs initial_poses for every robot; {r} has none")
        first = dataset.robots[r].odom.pose[0]
        frame[r] = compose(np.asarray(initial_poses[r], dtype=float), inverse(first))
    return {r: between(frame[root], f) for r, f in frame.items()}


def run(dataset: Dataset, params: dict, seed: int) -> MethodResult:
    hp = parse_params(params)
    init, cfg, rbpf, initial_poses = hp.init, hp.filter_params(dataset), hp.rbpf, params.get("initial_poses")
    names = dataset.robot_names()
    root = names[0]
    timer = PhaseTimer()
    logs = {r: RobotLog.from_streams(dataset.robots[r]) for r in names}
    hf = HowardFilter(logs, rbpf, cfg, seed=np.random.SeedSequence([seed]), timer=timer)
    notes: list[str] = []
    labels: list[str] = []
    if init == "oracle":
        if initial_poses is None:
            raise ValueError("init: oracle needs params['initial_poses'] (the runner passes them)")
        hf.start_known(start_frames(dataset, initial_poses, root))
        labels.append("oracle-initialised")
        hf.run(None)
    else:
        hf.start_root(root)
        detections = collect_detections(dataset)
        if detections.rejected:
            notes.append("detections dropped: " + ", ".join(f"{n} {why}" for why, n in detections.rejected.items()))
        hf.run(detections)

    merged = [r for r in names if r in hf.members]
    unmerged = [r for r in names if r not in hf.members]
    trajectories: dict[str, Poses] = {}
    merges: list[Merge] = []
    grid_map = None
    if len(merged) == 1 and len(names) > 1:
        frame = "per_robot"
        notes.append(
            f"no encounter with {root}: no merge, every robot in its own frame "
            f"({root} from the filter, the others from their own single-robot RBPF)"
        )
        with timer.phase("map_export"):
            t, pose = hf.trajectory(root)
            trajectories[root] = Poses(t=t, pose=pose)
        for r in unmerged:
            rng = np.random.default_rng(np.random.SeedSequence([seed, dataset.robots[r].index]))
            rs = dataset.robots[r]
            pf = run_robot(rs.odom, rs.scans, rbpf, rng, timer)
            with timer.phase("map_export"):
                t, pose = pf.trajectory()
                trajectories[r] = Poses(t=t, pose=pose)
    else:
        frame = "common"
        with timer.phase("map_export"):
            for r in merged:
                t, pose = hf.trajectory(r)
                trajectories[r] = Poses(t=t, pose=pose)
            grid_map = hf.pf.grid_map()
        for r in merged:
            m = hf.members[r]
            if m.via == "encounter":
                merges.append(Merge(robot=r, t=float(m.t), start_in_common=hf.start_in_common(r), via="encounter"))
        if unmerged:
            notes.append(f"never met the filter, left out of the common-frame result: {', '.join(unmerged)}")
    notes += _describe(hf, merged, cfg, init)
    return MethodResult(
        trajectories=trajectories,
        frame=frame,
        merges=merges,
        grid_map=grid_map,
        frame_origin=root if frame == "common" else None,
        phases=dict(timer.totals),
        phases_cpu=dict(timer.cpu),
        deferred=dict(timer.deferred),
        labels=labels,
        notes=notes,
    )


def _describe(hf: HowardFilter, merged: list[str], cfg: HowardFilterParams, init: str) -> list[str]:
    out = []
    for r in merged:
        m = hf.members[r]
        causal, acausal = hf.processed(r)
        if m.via == "encounter":
            d = m.detection
            assert d is not None and m.backward is not None  # joined by an encounter
            how = "backward replay's detection" if m.acausal else "detection"
            placed = "noisy, one draw per particle" if cfg.encounter_noise else "exact"
            out.append(
                f"{r} joined at {m.t:.2f} s by {how}: {d.observer} saw {d.target} at {d.range:.2f} m, "
                f"bearing {np.degrees(d.bearing):.1f} deg, heading {np.degrees(d.heading):.1f} deg; "
                f"placed from {m.anchor} ({placed}); "
                f"{len(m.backward.order)} earlier readings replayed backwards ({acausal} scans processed, "
                f"{m.backward_s:.2f} s), {causal} scans processed after"
            )
        else:
            out.append(f"{r}: {causal} scans processed")
    if init == "encounter":
        out.append(
            f"interleave {cfg.interleave}, acausal_per_step {cfg.acausal_per_step}; "
            f"{len(hf.unused_detections)} later detections between robots already in the filter not used"
        )
    pf = hf.pf
    out.append(
        f"{pf.n} particles, {pf.resamplings} resamplings, {pf.maps.unique_bytes() / 1e6:.1f} MB of map tiles"
        f"{pf.map_note()}"
    )
    return out


METHOD = MethodDeclaration("howard", parse_params, run, requires=("scan",), oracle_inputs=("initial_poses",))
