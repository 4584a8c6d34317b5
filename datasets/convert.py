"""Raw dataset files -> `Dataset` -> canonical MCAP, one adapter per format.

Each adapter takes a validated `DatasetEntry` and the resolved input paths
and returns the robots (or a `Dataset`), metadata and the `Sources` of the
streams; `convert` adds the provenance metadata and writes the MCAP file
atomically.

Nothing is written that a method could not run on. Before any file is
read, the entry is checked against what its format produces (a split makes
one robot per segment, a DP-SLAM log one robot, ...); the adapters reject
inputs that would leave a robot without data, naming the file; and
`check_usable` checks the finished dataset (robot count and names,
non-empty odometry, scans and ground truth, finite values, time order),
again naming the input file each stream came from.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path, PurePosixPath
from typing import Literal

import numpy as np

from mrslam.core.se2 import between
from mrslam.core.streams import Dataset, Odometry, Poses, RobotStreams, Scans, robot_name, robot_names
from mrslam.records.errors import ConfigError, FormatError

from . import registry
from .log_split import add_detections, scan_times, split_log
from .mcap_io import metadata_json, write_dataset
from .registry import DatasetEntry

OnError = Literal["strict", "skip"]


def converter_version() -> str:
    try:
        return f"mrslam-eval {version('mrslam-eval')}"
    except PackageNotFoundError:  # running from a source tree without install
        return "mrslam-eval (source tree)"


# ---------------------------------------------------------------------------
# Where a problem lies: the dataset.yaml, or the input file a stream came from

STREAMS = ("odom", "scans", "ground_truth", "landmarks", "detections")


@dataclass(frozen=True)
class Sources:
    """The input file each robot's streams came from, so that an error about
    a stream names that file; `whole` is the input as a whole (the file, or
    the folder of the files)."""

    whole: Path
    files: Mapping[tuple[str, str], Path] = field(default_factory=dict)

    def of(self, robot: str, stream: str) -> Path:
        return self.files.get((robot, stream), self.whole)


def _whole(paths: list[Path]) -> Path:
    return paths[0] if len(paths) == 1 else Path(os.path.commonpath(paths))


def _per_robot(whole: Path, files: Mapping[str, Path]) -> Sources:
    """Sources of a format with one input file per robot."""
    return Sources(whole, {(r, s): p for r, p in files.items() for s in STREAMS})


def _dataset_yaml(entry: DatasetEntry) -> Path:
    return entry.folder / "dataset.yaml"


def _entry_error(entry: DatasetEntry, key_path: list, problem: str) -> ConfigError:
    """A ConfigError naming the dataset.yaml and the line of `key_path`."""
    path = _dataset_yaml(entry)
    try:
        line = registry.yaml_line(path.read_text(), key_path)
    except OSError:
        line = None
    return ConfigError(path, problem, line=line)


def _records(n: int, what: str) -> str:
    return f"{'no' if n == 0 else n} {what}{'' if n == 1 else 's'}"


# ---------------------------------------------------------------------------
# Entries: what a format can produce, checked before any file is read


def _check_carmen_entry(entry: DatasetEntry) -> None:
    n = len(entry.files)
    split = entry.protocol.get("split")
    if split is not None:
        if n != 1:
            raise _entry_error(
                entry, ["files"], f"key 'files': protocol.split splits exactly one log, but {n} files are listed"
            )
        segments = split.get("segments", 2)
        if segments != entry.robots:
            raise _entry_error(
                entry,
                ["robots"],
                f"key 'robots': {entry.robots}, but protocol.split.segments "
                f"is {segments}, and the split makes one robot per segment",
            )
    elif n != entry.robots:
        raise _entry_error(
            entry,
            ["files"],
            f"key 'files': {n} logs for {entry.robots} robots (one log per robot, or protocol.split to split one log)",
        )


def _check_mrclam_entry(entry: DatasetEntry) -> None:
    from .mrclam import BARCODES_FILE, LANDMARKS_FILE, ROBOT_FILE_KINDS, robot_file_kinds

    files = [PurePosixPath(f.path) for f in entry.files]
    if len({f.parent for f in files}) != 1:
        raise _entry_error(entry, ["files"], "key 'files': MRCLAM files must share one folder")
    names = [f.name for f in files]
    for need in (BARCODES_FILE, LANDMARKS_FILE):
        if need not in names:
            raise _entry_error(entry, ["files"], f"key 'files': {need} is not listed (a MRCLAM folder has one)")
    kinds = robot_file_kinds(names)
    if sorted(kinds) != list(range(1, entry.robots + 1)):
        listed = ", ".join(f"Robot{k}" for k in sorted(kinds)) or "none"
        raise _entry_error(
            entry,
            ["robots"],
            f"key 'robots': {entry.robots}, but the files listed are those "
            f"of {listed} (robots: K needs the files of Robot1..RobotK)",
        )
    for k in sorted(kinds):
        missing = [kind for kind in ROBOT_FILE_KINDS if kind not in kinds[k]]
        if missing:
            raise _entry_error(
                entry,
                ["files"],
                f"key 'files': Robot{k}_{missing[0]}.dat is not listed "
                f"(every robot has {', '.join(ROBOT_FILE_KINDS)} files)",
            )


def _check_dpslam_entry(entry: DatasetEntry) -> None:
    if entry.robots != 1:
        raise _entry_error(entry, ["robots"], f"key 'robots': {entry.robots}, but a DP-SLAM log records one robot")
    if len(entry.files) != 1:
        raise _entry_error(entry, ["files"], f"key 'files': {len(entry.files)} files, but a DP-SLAM dataset is one log")


_ROBOT_STEM = re.compile(r"robot([1-9][0-9]*)")


def _bag_order(bags: list) -> list:
    """Bags in robot order: by number when all are named robotK.bag (so that
    robot10 follows robot9), else by name."""
    numbers = [_ROBOT_STEM.fullmatch(PurePosixPath(b).stem) for b in bags]
    if all(numbers):
        return [b for _, b in sorted(zip((int(m.group(1)) for m in numbers if m is not None), bags, strict=True))]
    return sorted(bags)


def _check_rosbag_vicon_entry(entry: DatasetEntry) -> None:
    files = [PurePosixPath(f.path) for f in entry.files]
    bags = [f for f in files if f.suffix == ".bag"]
    csvs = [f for f in files if f.suffix == ".csv"]
    other = [f for f in files if f.suffix not in (".bag", ".csv")]
    if other:
        raise _entry_error(entry, ["files"], f"key 'files': {other[0]} is neither a .bag nor the Vicon .csv")
    if len(csvs) != 1 or len(bags) != entry.robots:
        raise _entry_error(
            entry,
            ["files"],
            f"key 'files': {len(bags)} .bag and {len(csvs)} .csv files; "
            f"robots: {entry.robots} needs {entry.robots} .bag files (one per robot) and one "
            "Vicon .csv",
        )
    stems = [b.stem for b in _bag_order(bags)]
    if all(_ROBOT_STEM.fullmatch(s) for s in stems) and stems != robot_names(len(bags)):
        raise _entry_error(
            entry,
            ["files"],
            f"key 'files': bags {', '.join(s + '.bag' for s in stems)}; "
            f"robots: {entry.robots} needs robot1.bag..robot{entry.robots}.bag",
        )


ENTRY_CHECKS = {
    "carmen": _check_carmen_entry,
    "mrclam": _check_mrclam_entry,
    "dpslam": _check_dpslam_entry,
    "rosbag_vicon": _check_rosbag_vicon_entry,
}


# ---------------------------------------------------------------------------
# CARMEN


def _carmen_scans(entry: DatasetEntry, log, path: Path) -> tuple[Scans, str]:
    from .carmen import flaser_geometry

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
    """The laser's maximum range and where it came from (README, "Adding a
    dataset: maximum range"): `protocol.laser.range_max`, else the log's
    PARAM, else a no-return marker the readings show (one value, the
    largest, in at least 1 % of all readings, e.g. 50 m), else CARMEN's
    default. Readings at or above it mean "no return"."""
    from .carmen import RANGE_MAX_PARAMS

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
    from .carmen import read_carmen

    split = "split" in entry.protocol
    config = _dataset_yaml(entry)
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
            _noise_seed(entry, "the split robots' odometry and detections"),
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
                f"{_records(len(log.odom.t), 'ODOM line')}: this protocol uses the recorded "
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
        add_detections(robots, entry.protocol, _noise_seed(entry, "robot detections"), meta)
        meta["ground_truth"] = "TRUEPOS lines"
    sources = _per_robot(_whole(paths), {robot_name(k): p for k, p in enumerate(paths, start=1)})
    return robots, meta, sources


# ---------------------------------------------------------------------------
# MRCLAM, DP-SLAM, ROS bag + Vicon CSV


def _mrclam(entry: DatasetEntry, paths: list[Path], on_error: OnError) -> tuple[Dataset, dict, Sources]:
    from .mrclam import BARCODES_FILE, LANDMARKS_FILE, read_mrclam

    folder = paths[0].parent
    ds = read_mrclam(folder, name=entry.name, on_error=on_error)
    numbers = sorted(rs.index for rs in ds.robots.values())
    if numbers != list(range(1, len(numbers) + 1)):
        raise FormatError(
            folder / BARCODES_FILE,
            f"the robots (subjects that are not landmarks in "
            f"{LANDMARKS_FILE}) are {', '.join(map(str, numbers))}; they must be 1..{len(numbers)}",
        )
    if len(ds.robots) != entry.robots:
        raise _entry_error(
            entry,
            ["robots"],
            f"key 'robots': {entry.robots}, but {BARCODES_FILE} of the data lists {len(ds.robots)} robots",
        )
    for n in numbers:
        rs = ds.robots[robot_name(n)]
        if len(rs.odom) < 2:
            # the reader keeps one record per stamp, so a count of 1 may hide repeated stamps
            what = "no odometry records" if not len(rs.odom) else "1 odometry record with a distinct stamp"
            raise FormatError(folder / f"Robot{n}_Odometry.dat", f"{what}; robot{n} needs at least 2")
        if rs.ground_truth is None:
            raise FormatError(
                folder / f"Robot{n}_Groundtruth.dat",
                f"no ground-truth records; a MRCLAM dataset has robot{n}'s motion-capture "
                "trajectory, which the evaluation and oracle-initialised methods need",
            )
    kind = {"odom": "Odometry", "ground_truth": "Groundtruth", "landmarks": "Measurement", "detections": "Measurement"}
    sources = Sources(
        folder, {(robot_name(n), s): folder / f"Robot{n}_{k}.dat" for n in numbers for s, k in kind.items()}
    )
    return ds, {"ground_truth": "Vicon motion capture"}, sources


def _dpslam(entry: DatasetEntry, paths: list[Path], on_error: OnError) -> tuple[dict, dict, Sources]:
    from .dpslam import read_dpslam

    rate = entry.protocol.get("time_rate_hz", 5.0)
    log = read_dpslam(paths[0], rate_hz=rate, on_error=on_error)
    if len(log) < 2:
        skipped = f" ({_records(len(log.bad_lines), 'bad line')} skipped)" if log.bad_lines else ""
        raise FormatError(paths[0], f"{_records(len(log), 'Odometry/Laser pair')}{skipped}; the robot needs at least 2")
    scans = Scans(
        t=log.t,
        ranges=log.ranges,
        angle_min=log.angle_min,
        angle_increment=log.angle_increment,
        range_min=0.0,
        range_max=log.range_max,
    )
    odom = Odometry(t=log.t, pose=between(log.odometry[0], log.odometry), twist=np.full((len(log.t), 2), np.nan))
    meta = {
        "time_origin": f"first record; timestamps synthesised at {rate} Hz (the log has none)",
        "protocol.odometry": "recorded (raw wheel odometry, relative to the first record)",
        "ground_truth": "none",
    }
    return {"robot1": RobotStreams(name="robot1", odom=odom, scans=scans)}, meta, Sources(paths[0])


def _rosbag_vicon(entry: DatasetEntry, paths: list[Path], on_error: OnError) -> tuple[Dataset, dict, Sources]:
    from .rosbag_vicon import read_rosbag_vicon

    bags = {robot_name(k): p for k, p in enumerate(_bag_order([p for p in paths if p.suffix == ".bag"]), start=1)}
    csv = next(p for p in paths if p.suffix == ".csv")
    ds = read_rosbag_vicon(bags, csv, name=entry.name)
    occluded = json.loads(ds.metadata.get("skipped.vicon_occluded", "{}"))
    for r, rs in ds.robots.items():
        if rs.ground_truth is not None and not len(rs.ground_truth):
            raise FormatError(
                csv,
                f"subject {r} has no frame with its markers visible "
                f"({_records(occluded.get(r, 0), 'occluded frame')}): {r} has no ground truth",
            )
    files = {(r, s): (csv if s == "ground_truth" else bag) for r, bag in bags.items() for s in STREAMS}
    return ds, {"ground_truth": "Vicon motion capture (CSV export)"}, Sources(_whole(paths), files)


ADAPTERS: dict[
    str, Callable[[DatasetEntry, list[Path], OnError], tuple[Dataset | dict[str, RobotStreams], dict, Sources]]
] = {"carmen": _carmen, "mrclam": _mrclam, "dpslam": _dpslam, "rosbag_vicon": _rosbag_vicon}


# ---------------------------------------------------------------------------
# The finished dataset: what every method relies on

# a start pose and at least one increment
MIN_ODOMETRY = 2


def _check_times(path: Path, robot: str, what: str, t: np.ndarray) -> None:
    """Finite, not before the time origin, never decreasing."""
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise FormatError(path, f"{robot}: {what} record {bad[0] + 1} has time {t[bad[0]]!r}; times must be finite")
    if len(t) and t[0] < 0:
        # stamps count from the dataset's time origin; an MCAP log time cannot be negative
        raise FormatError(path, f"{robot}: {what} record 1 has time {t[0]!r} s, before the dataset's time origin")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise FormatError(
            path,
            f"{robot}: {what} record {i + 1} at {t[i]!r} s is earlier than record {i} at "
            f"{t[i - 1]!r} s; times must not decrease",
        )


def _check_finite(path: Path, robot: str, what: str, values: np.ndarray) -> None:
    bad = np.flatnonzero(~np.isfinite(values.reshape(len(values), -1)).all(axis=1))
    if bad.size:
        raise FormatError(path, f"{robot}: {what} of record {bad[0] + 1} are not finite")


def _check_scans(path: Path, robot: str, scans: Scans) -> None:
    if not len(scans):
        raise FormatError(path, f"{robot} has a laser but no scans; the laser methods need every robot's scans")
    _check_times(path, robot, "scan", scans.t)
    if scans.n_beams < 2:
        raise FormatError(path, f"{robot}: scans have {scans.n_beams} beams; a laser scan needs at least 2")
    geometry = (scans.angle_min, scans.angle_increment, scans.range_min, scans.range_max)
    if not (all(np.isfinite(geometry)) and scans.angle_increment != 0 and 0 <= scans.range_min < scans.range_max):
        raise FormatError(
            path,
            f"{robot}: scan geometry angle_min={scans.angle_min!r}, "
            f"angle_increment={scans.angle_increment!r}, range_min={scans.range_min!r}, "
            f"range_max={scans.range_max!r}; it needs a finite non-zero increment and "
            "0 <= range_min < range_max",
        )
    bad = np.isnan(scans.ranges) | (scans.ranges < 0)
    if bad.any():
        k, b = map(int, np.argwhere(bad)[0])
        raise FormatError(
            path,
            f"{robot}: scan {k + 1}, beam {b}: range {float(scans.ranges[k, b])!r}; ranges "
            "must be >= 0 (+inf for no return)",
        )


def _check_observations(path: Path, robot: str, what: str, obs) -> None:
    _check_times(path, robot, what, obs.t)
    bad = np.flatnonzero(~(np.isfinite(obs.range) & (obs.range >= 0) & np.isfinite(obs.bearing)))
    if bad.size:
        i = int(bad[0])
        raise FormatError(
            path,
            f"{robot}: {what} {i + 1} has range {float(obs.range[i])!r}, bearing "
            f"{float(obs.bearing[i])!r}; they must be finite and the range >= 0",
        )


def check_usable(ds: Dataset, entry: DatasetEntry, sources: Sources) -> None:
    """Raise a `DataError` naming the input file (or the dataset.yaml) if a
    method could not run on `ds`: robots that are not robot1..robotK or not
    as many as `entry.robots`; a robot with fewer than `MIN_ODOMETRY`
    odometry records; times that are not finite, precede the time origin or
    go backwards; non-finite poses; a laser dataset in which a robot has no
    scans; scans without a usable geometry or with NaN or negative ranges;
    empty ground truth; observations with non-finite values or of robots
    that do not exist; or nothing to observe at all (no scans and no
    landmark observation).

    A robot that never sees a landmark or another robot is legitimate: its
    landmark and detection streams may be empty."""
    names = sorted(ds.robots, key=lambda r: (len(r), r))
    want = robot_names(len(names))
    if names != want or any(rs.name != r for r, rs in ds.robots.items()):
        raise FormatError(
            sources.whole, f"the robots are {', '.join(names) or 'none'}; they must be robot1..robot{len(names)}"
        )
    if len(names) != entry.robots:
        raise _entry_error(
            entry, ["robots"], f"key 'robots': {entry.robots}, but the input gives {len(names)} robot(s)"
        )
    for r in names:
        rs = ds.robots[r]
        path = sources.of(r, "odom")
        if len(rs.odom) < MIN_ODOMETRY:
            raise FormatError(
                path, f"{r} has {_records(len(rs.odom), 'odometry record')}; a method needs at least {MIN_ODOMETRY}"
            )
        _check_times(path, r, "odometry", rs.odom.t)
        _check_finite(path, r, "odometry poses", rs.odom.pose)
        if rs.scans is not None:
            _check_scans(sources.of(r, "scans"), r, rs.scans)
        if rs.ground_truth is not None:
            path = sources.of(r, "ground_truth")
            if not len(rs.ground_truth):
                raise FormatError(path, f"{r} has a ground-truth stream without records")
            _check_times(path, r, "ground-truth", rs.ground_truth.t)
            _check_finite(path, r, "ground-truth poses", rs.ground_truth.pose)
        if rs.landmarks is not None:
            _check_observations(sources.of(r, "landmarks"), r, "landmark observation", rs.landmarks)
        if rs.detections is not None:
            path = sources.of(r, "detections")
            _check_observations(path, r, "robot detection", rs.detections)
            others = set(range(1, len(names) + 1)) - {rs.index}
            stray = sorted(set(rs.detections.robot.tolist()) - others)
            if stray:
                raise FormatError(
                    path,
                    f"{r} detects robot {stray[0]}, which is not another robot of the dataset (robots 1..{len(names)})",
                )
    lasers = [r for r in names if ds.robots[r].scans is not None]
    if lasers and len(lasers) != len(names):
        lacking = next(r for r in names if r not in lasers)
        raise FormatError(
            sources.of(lacking, "scans"),
            f"{lacking} has no laser scans, but {lasers[0]} has: the laser methods need every robot's scans",
        )
    if not lasers and not any(rs.landmarks is not None and len(rs.landmarks) for rs in ds.robots.values()):
        raise FormatError(
            sources.whole, "no robot has laser scans or a landmark observation: a SLAM method has nothing to observe"
        )
    lmap = ds.landmark_map
    if lmap is not None and (len(np.unique(lmap.landmark_id)) != len(lmap) or not np.isfinite(lmap.xy).all()):
        raise FormatError(sources.whole, "the landmark map has repeated ids or non-finite positions")


def _noise_seed(entry: DatasetEntry, what: str) -> int:
    """The seed of the noise the conversion draws for `what`."""
    if entry.seed is None:
        raise _entry_error(
            entry,
            ["format"],
            f"missing key 'seed': the conversion synthesises {what}, and "
            "its noise needs a base seed (see schema/dataset.schema.yaml)",
        )
    return entry.seed


def build(entry: DatasetEntry, data_root: Path, raw_dir: Path | None = None, realisation: int = 1) -> Dataset:
    """Read, check and convert the raw files of `entry` into a `Dataset`:
    data realisation `realisation` of it (`DatasetEntry.data_seed`).

    Real data come from `data_root` and are verified against their recorded
    checksums; simulated data come from `raw_dir`, where the simulator wrote
    them (their checksums are recorded, not checked; the simulator must
    have drawn the same realisation). A dataset a method could not run on is
    an error (`check_usable`)."""
    seed = entry.data_seed(realisation)  # recorded data: only realisation 1
    if entry.has_realisations:
        entry = replace(entry, seed=seed)
    base = raw_dir if entry.simulated else data_root
    if base is None:
        raise ConfigError(None, f"dataset {entry.name!r} is simulated: give the folder of its generated files")
    ENTRY_CHECKS[entry.format](entry)
    sums = registry.verify_files(entry, Path(base))
    paths = registry.input_paths(entry, Path(base))
    on_error = entry.protocol.get("on_error", "strict")
    result, meta, sources = ADAPTERS[entry.format](entry, paths, on_error)
    if isinstance(result, Dataset):
        ds = result
        meta = ds.metadata | meta
    else:
        ds = Dataset(name=entry.name, robots=result)
    ds.name = entry.name
    check_usable(ds, entry, sources)
    if entry.simulated and ds.grid_map is None:
        from .simulator import scenario_grid

        # formats without a map record (CARMEN, MRCLAM): the evaluator's true
        # map comes straight from the scenario's world
        ds.grid_map = scenario_grid(entry.folder)
    ds.metadata = (
        meta
        | {
            "description": entry.description,
            "citation": entry.citation,
            "sources": metadata_json(list(entry.sources)),
            "format": entry.format,
            "protocol": metadata_json(entry.protocol),
            "seed": "" if entry.seed is None else str(entry.seed),
            "realisation": str(realisation),
            "realisations": (
                "synthetic: each realisation draws its own noise"
                if entry.has_realisations
                else "recorded: one realisation"
            ),
            "inputs.sha256": metadata_json(sums),
            "converter": converter_version(),
            "simulated": "yes" if entry.simulated else "no",
        }
        | ({"variant_of": entry.variant_of, "variation": metadata_json(entry.overrides)} if entry.variant_of else {})
    )
    return ds


def convert(
    entry: DatasetEntry, data_root: Path, out_path: Path, raw_dir: Path | None = None, realisation: int = 1
) -> Path:
    return write_dataset(out_path, build(entry, data_root, raw_dir, realisation))
