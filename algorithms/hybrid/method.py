"""Method `hybrid`: Saeedi, Trentini and Li's hybrid multi-robot particle
filter (see the package): single-robot grid RBPFs until Hough map merging
finds a relative pose, then particle regeneration and batch update into
one joint filter updated by every merged robot.

Params (flat): `particles` (30) and any other RBPFParams field;
`merge_interval_s` (10: data seconds between relativePose attempts),
`min_scans`, `lup` ("mean" | "blur" | "sample"), `pairing`
("permutation" | "independent"), `fusion` ("lazy" | "eager": the batch
update's fused tiles computed when first read, or all at once),
`acceptance_threshold` (map merging's omega threshold), `merge` (a
mapping of any other MergeParams field), `merge_rule` (which successful
relativePose merges, docs/methods.md, "Merge safeguard": "evidence", the
default, the first whose best hypothesis no distinct one aliases by wall
evidence, `merge_alias_share`, `map_merging/wall_evidence.py`; "literal",
the first, as the seed's Algorithm 3 does; "confirmed", once
`merge_confirmations` later attempts on grown maps agree with it,
`merge_gate_chi2`, `merge_gate_floor_m`, `merge_gate_floor_deg`,
`merge_gate_wall`, `merge_gate_growth`, `merge_gate_recheck`,
`map_merging/confirmation.py`); `merge_carry` (0: the best hypotheses of
a pair's last attempt scored again at its next, docs/methods.md).

Result: frame "common" (the first merged robot's start frame; robot1's
whenever robot1 merged) with every merged robot's trajectory, pre-merge
part included; robots that never merged are left out and named in the
notes; "per_robot" with every robot's own trajectory if none merged. One
Merge per joined robot (via "map_merging"), grid_map the best particle's
fused map. Phases: the engine's, `map_merging` (relativePose attempts),
`integration` (regeneration + batch update, what the claims compare) and,
with lazy fusion, `deferred_fusion` (the fused tiles computed on first
read, taken out of the phases that read them).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from mrslam.algorithms.interface import Merge, MethodDeclaration, MethodInputError, MethodResult, PhaseTimer
from mrslam.algorithms.params import ParamError, coerce, load_flat, settings
from mrslam.algorithms.rbpf import LaserGeometry, odometry_at
from mrslam.core.se2 import compose, inverse
from mrslam.core.streams import Dataset, Poses, Scans

from . import HybridParams, HybridSLAM, warp_grid
from .sightings import Detector, SightingLog


def _scans(dataset: Dataset, name: str) -> Scans:
    scans = dataset.robots[name].scans
    assert scans is not None  # the declaration requires scans of every robot
    return scans


def readings(dataset: Dataset):
    """(t, robot name, odometry pose, ranges) of every scan of every robot,
    in time order (ties: robot order)."""
    names = dataset.robot_names()
    streams = [(n, _scans(dataset, n), odometry_at(dataset.robots[n].odom, _scans(dataset, n).t)) for n in names]
    t = np.concatenate([s.t for _, s, _ in streams])
    who = np.concatenate([np.full(len(s.t), i) for i, (_, s, _) in enumerate(streams)])
    k = np.concatenate([np.arange(len(s.t)) for _, s, _ in streams])
    for j in np.lexsort((who, t)):
        name, scans, odom = streams[who[j]]
        yield float(t[j]), name, odom[k[j]], scans.ranges[k[j]]


def parse_params(params: Mapping[str, Any] | None) -> HybridParams:
    """From the flat `params`: HybridParams' own keys (`merge` a mapping of
    MergeParams fields, `acceptance_threshold` a shortcut for the one most
    often set); every other key is an RBPFParams field."""
    params = settings(params)
    if "acceptance_threshold" in params:
        merge = params.get("merge") or {}
        if not isinstance(merge, Mapping):
            raise ParamError("merge", "must be a mapping of map merging parameters")
        if "acceptance_threshold" in merge:
            raise ParamError("acceptance_threshold", "given twice, here and as merge.acceptance_threshold")
        value = coerce(float, params.pop("acceptance_threshold"), "acceptance_threshold")
        if not 0.0 < value <= 1.0:
            raise ParamError("acceptance_threshold", f"must be in (0, 1], got {value}")
        params["merge"] = dict(merge) | {"acceptance_threshold": value}
    rule = params.get("merge_rule", HybridParams.merge_rule)
    for key in params:
        owner = _RULE_KEYS.get(key) or ("confirmed" if key.startswith("merge_gate_") else None)
        if owner is not None and owner != rule:
            raise ParamError(key, f"applies to merge_rule: {owner}, and merge_rule is {rule!r}")
    return load_flat(HybridParams, params, rest="rbpf")


# keys that only one merge rule reads (and every `merge_gate_*`: "confirmed")
_RULE_KEYS = {"merge_confirmations": "confirmed", "merge_alias_share": "evidence", "merge_sightings": "evidence"}


def sighting_log(dataset: Dataset) -> SightingLog | None:
    """The detector the dataset states (metadata `protocol.detector`, which
    the converters write where they synthesise line-of-sight detections)
    and the times of every detection of one robot by another, or None
    without one."""
    raw = dataset.metadata.get("protocol.detector")
    if not raw:
        return None
    try:
        cfg = json.loads(raw)
        detector = Detector(float(cfg["max_range"]), float(cfg["clearance"]), int(cfg.get("beam_window", 2)))
    except (ValueError, KeyError, TypeError) as e:
        raise MethodInputError(f"metadata protocol.detector is not a detector ({e})") from None
    names = {rs.index: name for name, rs in dataset.robots.items()}
    rows = {}
    for name, rs in dataset.robots.items():
        det = rs.detections
        if det is None:
            continue
        for j in np.unique(det.robot):
            target = names.get(int(j))
            m = (det.robot == j) & np.isfinite(det.t)
            if target is None or target == name or not m.any():
                continue
            rows[name, target] = det.t[m]
    return SightingLog(detector, rows)


def run(dataset: Dataset, params: dict, seed: int) -> MethodResult:
    hp = parse_params(params)
    timer = PhaseTimer()
    lasers = {n: LaserGeometry.from_scans(_scans(dataset, n)) for n in dataset.robot_names()}
    slam = HybridSLAM(lasers, hp, seed, timer, sightings=sighting_log(dataset))
    due = hp.merge_interval_s
    for t, name, odom, ranges in readings(dataset):
        slam.step(name, t, odom, ranges)
        if t >= due and slam.alone():
            slam.try_merges(t)
            due = t + hp.merge_interval_s
    with timer.phase("map_export"):
        return _result(slam, timer, hp)


def _map_note(slam: HybridSLAM, hp: HybridParams) -> list[str]:
    if hp.rbpf.particle_maps != "endpoints":
        return []
    return [f"endpoint-only particle maps: {slam.scans_cast_for_maps()} scans cast for full maps"]


def _result(slam: HybridSLAM, timer: PhaseTimer, hp: HybridParams) -> MethodResult:
    merged, alone = slam.merged(), slam.alone()
    notes = [
        f"{slam.attempts} relativePose attempts; particles {hp.rbpf.particles}, lup {hp.lup}, "
        f"pairing {hp.pairing}, fusion {hp.fusion}, usable_range {hp.rbpf.usable_range:g} m"
    ]
    labels = []
    if hp.merge_rule == "evidence":
        seen = " and robot sightings" if hp.merge_sightings else ""
        labels.append(f"merges checked for aliasing by wall evidence{seen} (not in Algorithm 3)")
        notes.append(
            f"merge rule: a success merges unless a distinct hypothesis has more than "
            f"{hp.merge_alias_share:.0%} of its wall evidence (or more than it); "
            f"{slam.aliased} success(es) refused as aliased"
        )
        if slam.sightings is not None:
            notes.append(
                f"robot sightings: {slam.unseen} success(es) refused, sightings the placement predicted failing"
            )
        elif hp.merge_sightings:
            notes.append("robot sightings not checked: the dataset states no line-of-sight detector")
    if hp.merge_carry:
        carry = f"the {hp.merge_carry} best hypotheses of each attempt carried into the next"
        labels.append(f"{carry} (not in Algorithm 3)")
    if hp.merge_rule == "confirmed":
        labels.append(f"merges confirmed x{hp.merge_confirmations} (not in Algorithm 3)")
        notes.append(
            f"merge safeguard: a success merges once {hp.merge_confirmations} later attempt(s) agree "
            f"(d^2 <= {hp.merge_gate_chi2:.3g}, sd floors {hp.merge_gate_floor_m:g} m and "
            f"{hp.merge_gate_floor_deg:g} deg; wall agreement >= {hp.merge_gate_wall:g}; agreeing walls "
            f"+{hp.merge_gate_growth:.0%} over the candidate's"
            f"{'; refusals recheck the candidate' if hp.merge_gate_recheck else ''}); "
            f"{slam.gate.rejected} candidate(s) replaced by a disagreeing success, "
            f"{len(slam.gate.candidates)} unconfirmed at the end"
        )
    if not merged:
        trajectories = {n: Poses(*slam.trajectory(n)) for n in slam.robots}
        notes.append("no merge: every robot in its own start frame")
        notes += _map_note(slam, hp)
        return MethodResult(
            trajectories=trajectories,
            frame="per_robot",
            phases=timer.totals,
            phases_cpu=timer.cpu,
            deferred=timer.deferred,
            labels=labels,
            notes=notes,
        )
    assert slam.joint is not None and slam.anchor is not None  # a robot merged
    # Starts of the merged robots in the anchor's frame, as estimated when each joined.
    start = {slam.anchor: np.zeros(3)} | {e.robot: e.transform for e in slam.events}
    common = "robot1" if "robot1" in merged else slam.anchor
    to_common = inverse(start[common])
    trajectories = {}
    for n in merged:
        t, pose = slam.trajectory(n)
        trajectories[n] = Poses(t=t, pose=compose(to_common, pose) if len(pose) else pose)
    # Robot1's frame is the common one whenever it merged (as for the other
    # methods, so that merge errors compare across them): a robot that joined
    # the joint filter before robot1 did is related to robot1 only from then on.
    t_common = next((e.t for e in slam.events if e.robot == common), -np.inf)
    merges = []
    for e in slam.events:
        notes.append(
            f"{e.robot} joined {e.into} at t={e.t:.1f} s after {e.attempts} attempt(s): acceptance "
            f"{e.acceptance:.3f}, transform {np.round(e.transform, 3).tolist()}, sd "
            f"{np.round(np.sqrt(np.diag(e.covariance)), 4).tolist()}, integration {e.integration_s:.3f} s "
            f"({e.integration_cpu_s:.3f} s CPU)"
        )
        if e.robot != common:
            merges.append(
                Merge(
                    robot=e.robot,
                    t=max(e.t, t_common),
                    start_in_common=compose(to_common, e.transform),
                    via="map_merging",
                )
            )
    if common != slam.anchor:
        # ... and the first robot of the joint filter is the one robot1 met.
        merges.append(Merge(robot=slam.anchor, t=t_common, start_in_common=to_common.copy(), via="map_merging"))
    elif common != "robot1":
        notes.append(
            f"robot1 never merged: the common frame is {common}'s start frame, and the merges are "
            f"relative to {common}, not robot1"
        )
    if alone:
        notes.append(f"never merged (left out): {', '.join(alone)}")
    grid = slam.joint_map()
    notes += _map_note(slam, hp)
    deferred = slam.joint.maps.deferred
    if deferred is not None:
        notes.append(
            f"lazy fusion: {sum(e.tiles_computed for e in slam.events)} fused tiles planned, "
            f"{deferred.filled} computed on first read ({deferred.seconds:.3f} s), "
            f"{deferred.dropped} never read (their particles died), {deferred.open} still pending"
        )
    if common != slam.anchor:
        grid = warp_grid(grid, to_common)
    p = hp.rbpf
    return MethodResult(
        trajectories=trajectories,
        frame="common",
        merges=merges,
        frame_origin=common,
        grid_map=grid.to_grid_map(occupied=p.occupied_threshold, free=0.0),
        phases=timer.totals,
        phases_cpu=timer.cpu,
        deferred=timer.deferred,
        labels=labels,
        notes=notes,
    )


METHOD = MethodDeclaration("hybrid", parse_params, run, requires=("scan",))
