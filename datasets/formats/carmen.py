"""The CARMEN format (`format: carmen`): one log per robot, or one log
split into robots (`protocol.split`); read by `carmen.read_carmen`,
written for the simulator by `carmen_writer.write_carmen`."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from mrslam.core.se2 import between, wrap
from mrslam.core.streams import Odometry, Poses, RobotStreams, Scans, robot_name
from mrslam.records.errors import FormatError
from mrslam.records.mcap_types import metadata_json

from ..dataset_entry import DatasetEntry
from ..log_split import add_detections, scan_times, split_log
from .declaration import (
    FormatDeclaration,
    OnError,
    Sources,
    counted,
    dataset_yaml,
    entry_error,
    noise_seed,
    per_robot,
    whole,
)

if TYPE_CHECKING:
    from ..simulator.simulation import SimulationResult

# the simulator's raw clock starts here: 2004-01-01, the RADISH Fort AP Hill logs
EPOCH = 1_072_915_200.0

PROTOCOL = yaml.safe_load(
    """
    scan_times:
      enum: [log, repair, synthesize]
      description: >-
        carmen splits: use the logged scan times as they are (an error if
        they do not increase), repair the ones that do not increase by
        interpolating between neighbours, or synthesise them at
        scan_rate_hz (for logs whose stamps are unusable)
    scan_rate_hz:
      type: number
      exclusiveMinimum: 0
    laser:
      type: object
      additionalProperties: false
      properties:
        angle_min_deg: {type: number}
        fov_deg: {type: number, exclusiveMinimum: 0, maximum: 360}
        range_max: {type: number, exclusiveMinimum: 0}
    split:
      type: object
      additionalProperties: false
      required: [segments]
      properties:
        segments: {type: integer, minimum: 2, maximum: 16}
        boundaries:
          type: array
          items: {type: number, minimum: 0, maximum: 1}
        concurrent: {type: boolean}
    odometry:
      type: object
      additionalProperties: false
      properties:
        source: {enum: [recorded, simulated]}
        noise:
          type: object
          additionalProperties: false
          properties:
            a1: {type: number, minimum: 0}
            a2: {type: number, minimum: 0}
            a3: {type: number, minimum: 0}
            a4: {type: number, minimum: 0}
            min_trans: {type: number, minimum: 0}
    detections:
      type: object
      additionalProperties: false
      properties:
        enabled: {type: boolean}
        max_range: {type: number, exclusiveMinimum: 0}
        range_sigma: {type: number, minimum: 0}
        bearing_sigma: {type: number, minimum: 0}
        heading_sigma: {type: number, minimum: 0}
        clearance: {type: number, minimum: 0}
"""
)


def _check_carmen_entry(entry: DatasetEntry) -> None:
    n = len(entry.files)
    split = entry.protocol.get("split")
    if split is not None:
        if n != 1:
            raise entry_error(
                entry, ["files"], f"key 'files': protocol.split splits exactly one log, but {n} files are listed"
            )
        segments = split.get("segments", 2)
        if segments != entry.robots:
            raise entry_error(
                entry,
                ["robots"],
                f"key 'robots': {entry.robots}, but protocol.split.segments "
                f"is {segments}, and the split makes one robot per segment",
            )
    elif n != entry.robots:
        raise entry_error(
            entry,
            ["files"],
            f"key 'files': {n} logs for {entry.robots} robots (one log per robot, or protocol.split to split one log)",
        )


def _carmen_scans(entry: DatasetEntry, log, path: Path) -> tuple[Scans, str]:
    from ..carmen import flaser_geometry

    fl = log.flaser
    if len(fl.t) == 0:
        raise FormatError(path, "no FLASER scans in the log")
    if fl.n_beams < 2:
        raise FormatError(
            path, f"FLASER scans have {fl.n_beams} beams; a laser scan needs at least 2", line=int(fl.line[0]) or None
        )
    laser = entry.protocol.get("laser", {})
    try:
        angle_min, inc, range_max = flaser_geometry(fl.n_beams, log.params)
    except FormatError as err:  # a bad PARAM value: the reader cannot name the log
        raise FormatError(path, err.problem) from None
    if "fov_deg" in laser:
        n = fl.n_beams
        fov = np.radians(laser["fov_deg"])
        inc = fov / (n - 1) if n % 2 else fov / n
    if "angle_min_deg" in laser:
        angle_min = np.radians(laser["angle_min_deg"])
    range_max, note = _carmen_range_max(laser, log.params, fl.ranges, range_max)
    scans = Scans(
        t=fl.t,
        ranges=fl.ranges,
        angle_min=float(angle_min),
        angle_increment=float(inc),
        range_min=0.0,
        range_max=float(range_max),
    )
    return scans, note


MARKER_SHARE = 0.01  # share of all readings at one value that makes it the no-return marker


def _carmen_range_max(laser: dict, params: dict, ranges: np.ndarray, from_log: float) -> tuple[float, str]:
    """The laser's maximum range and where it came from (docs/datasets.md, "Adding a
    dataset: maximum range"): `protocol.laser.range_max`, else the log's
    PARAM, else a no-return marker the readings show (one value, the
    largest, in at least 1 % of all readings, e.g. 50 m), else CARMEN's
    default. Readings at or above it mean "no return"."""
    from ..carmen import RANGE_MAX_PARAMS

    if "range_max" in laser:
        return float(laser["range_max"]), f"{float(laser['range_max']):g} m (protocol.laser.range_max)"
    key = next((k for k in RANGE_MAX_PARAMS["front"] if k in params), None)
    if key is not None:
        return from_log, f"{from_log:g} m (PARAM {key})"
    finite = ranges[np.isfinite(ranges)]
    if finite.size:
        top = float(finite.max())
        share = float(np.mean(finite == top))
        if share >= MARKER_SHARE and top < from_log:
            return top, (
                f"{top:g} m: no PARAM line, and {share:.1%} of the readings are exactly {top:g} m, the "
                "largest value, taken as the no-return marker (set protocol.laser.range_max to override)"
            )
        if share >= MARKER_SHARE:
            return from_log, (
                f"{from_log:g} m (no PARAM line: CARMEN's default; the {share:.1%} of the readings "
                f"at {top:g} m are its no-return code)"
            )
    return from_log, f"{from_log:g} m (no PARAM line and no marker value: CARMEN's default)"


def _carmen(entry: DatasetEntry, paths: list[Path], on_error: OnError) -> tuple[dict, dict, Sources]:
    from ..carmen import read_carmen

    split = "split" in entry.protocol
    config = dataset_yaml(entry)
    # A split uses only the FLASER records, whose times get their own policy
    # below; the corrected logs' ODOM lines have unusable stamps.
    logs = [read_carmen(p, on_error=on_error, time_order="keep" if split else "strict") for p in paths]
    meta = {"skipped": metadata_json({p.name: dict(log.skipped) for p, log in zip(paths, logs, strict=True)})}
    if split:
        log = logs[0]
        scans, meta["laser.range_max"] = _carmen_scans(entry, log, paths[0])
        t_fixed, note = scan_times(
            scans.t, entry.protocol.get("scan_times", "log"), entry.protocol.get("scan_rate_hz"), paths[0], config
        )
        scans = replace(scans, t=t_fixed)
        meta["protocol.scan_times"] = note
        t0 = float(scans.t[0])
        recorded = log.flaser.odom_pose if entry.protocol.get("odometry", {}).get("source") == "recorded" else None
        robots, split_meta = split_log(
            scans.t,
            log.flaser.laser_pose,
            scans,
            entry.protocol,
            noise_seed(entry, "the split robots' odometry and detections"),
            recorded_odometry=recorded,
            log=paths[0],
            config=config,
        )
        meta |= split_meta | {
            "time_origin": f"first FLASER ipc_timestamp of the log: {t0:.6f} s",
            "ground_truth": "the corrected log trajectory (reference, not motion capture)",
        }
        return robots, meta, Sources(paths[0])
    # every log is checked before the time origin is taken over their scans
    read = [_carmen_scans(entry, log, path) for path, log in zip(paths, logs, strict=True)]
    all_scans = [scans for scans, _ in read]
    notes = {path.name: note for path, (_, note) in zip(paths, read, strict=True)}
    meta["laser.range_max"] = next(iter(notes.values())) if len(set(notes.values())) == 1 else metadata_json(notes)
    for path, log in zip(paths, logs, strict=True):
        if len(log.odom.t) < 2:
            raise FormatError(
                path,
                f"{counted(len(log.odom.t), 'ODOM line')}: this protocol uses the recorded "
                "odometry, and a robot needs at least 2 records",
            )
    with_truth = [path for path, log in zip(paths, logs, strict=True) if len(log.truepos.t)]
    if with_truth and len(with_truth) != len(paths):
        lacking = next(path for path in paths if path not in with_truth)
        raise FormatError(
            lacking,
            f"no TRUEPOS lines, but {with_truth[0].name} has them: detections are "
            "synthesised only with every robot's ground truth, so give TRUEPOS in every log or "
            "in none",
        )
    # the origin precedes every record, so that no time is negative
    t0 = min(float(rec.t[0]) for log in logs for rec in (log.flaser, log.odom, log.truepos) if len(rec))
    robots = {}
    for k, (log, scans) in enumerate(zip(logs, all_scans, strict=True), start=1):
        scans = replace(scans, t=scans.t - t0)
        od = log.odom
        assert od.tv is not None and od.rv is not None  # zeros where the log has none
        odom = Odometry(t=od.t - t0, pose=between(od.pose[0], od.pose), twist=np.column_stack([od.tv, od.rv]))
        gt = None
        if len(log.truepos.t):
            gt = Poses(t=log.truepos.t - t0, pose=log.truepos.true_pose)
        robots[robot_name(k)] = RobotStreams(name=robot_name(k), odom=odom, scans=scans, ground_truth=gt)
    meta["time_origin"] = f"earliest FLASER, ODOM or TRUEPOS ipc_timestamp over the logs: {t0:.6f} s"
    meta["protocol.odometry"] = "recorded (ODOM lines, relative to each log's first ODOM pose)"
    if with_truth:
        add_detections(robots, entry.protocol, noise_seed(entry, "robot detections"), meta)
        meta["ground_truth"] = "TRUEPOS lines"
    sources = per_robot(whole(paths), {robot_name(k): p for k, p in enumerate(paths, start=1)})
    return robots, meta, sources


def _interp_pose(t_src: np.ndarray, pose: np.ndarray, t: np.ndarray) -> np.ndarray:
    theta = np.unwrap(pose[:, 2])
    return np.column_stack(
        [np.interp(t, t_src, pose[:, 0]), np.interp(t, t_src, pose[:, 1]), wrap(np.interp(t, t_src, theta))]
    )


def write_carmen_files(result: SimulationResult, folder: Path) -> list[str]:
    from ..carmen import CarmenLaser, CarmenOdometry, CarmenTruePos
    from ..carmen_writer import write_carmen

    epoch = EPOCH
    names = []
    for r in result.robot_names():
        run = result.robots[r]
        od = run.odom
        kwargs: dict[str, Any] = {
            "odom": CarmenOdometry(t=epoch + od.t, pose=od.pose, tv=od.twist[:, 0], rv=od.twist[:, 1])
        }
        params = {}
        if run.scans is not None:
            sc = run.scans
            # CARMEN has no "no return" value of its own: the maximum range is it.
            ranges = np.where(np.isfinite(sc.ranges), sc.ranges, np.float32(sc.range_max))
            at_scan = _interp_pose(od.t, od.pose, sc.t)
            kwargs["flaser"] = CarmenLaser(t=epoch + sc.t, ranges=ranges, laser_pose=at_scan, odom_pose=at_scan)
            params["robot_front_laser_max"] = repr(float(sc.range_max))
        if run.ground_truth is not None:
            gt = run.ground_truth
            kwargs["truepos"] = CarmenTruePos(
                t=epoch + gt.t, true_pose=gt.pose, odom_pose=_interp_pose(od.t, od.pose, gt.t)
            )
        name = f"{r}.log"
        write_carmen(
            folder / name,
            params=params,
            host=r,
            comments=[f"simulated by mrslam.datasets.simulator: scenario {result.scenario.name}, seed {result.seed}"],
            **kwargs,
        )
        names.append(name)
    return names


FORMAT = FormatDeclaration(
    "carmen", _check_carmen_entry, _carmen, protocol=PROTOCOL, write_simulation=write_carmen_files
)
