"""Raw dataset files -> `Dataset` -> canonical MCAP, through the declaration
of the entry's format (`formats`).

Each format's reader takes a validated `DatasetEntry` and the resolved
input paths and returns the robots (or a `Dataset`), metadata and the
`Sources` of the streams; `convert` adds the provenance metadata and
writes the MCAP file atomically.

Nothing is written that a method could not run on. Before any file is
read, the entry is checked against what its format produces (a split makes
one robot per segment, a DP-SLAM log one robot, ...); the readers reject
inputs that would leave a robot without data, naming the file; and
`check_usable` checks the finished dataset (robot count and names,
non-empty odometry, scans and ground truth, finite values, time order),
again naming the input file each stream came from.
"""

from __future__ import annotations

from dataclasses import replace
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from mrslam.core.streams import Dataset, Scans, robot_names
from mrslam.records.errors import ConfigError, FormatError
from mrslam.records.mcap_types import metadata_json

from . import formats, registry
from .dataset_entry import DatasetEntry
from .formats.declaration import Sources, counted, entry_error
from .mcap_io import write_dataset


def converter_version() -> str:
    try:
        return f"mrslam-eval {version('mrslam-eval')}"
    except PackageNotFoundError:  # running from a source tree without install
        return "mrslam-eval (source tree)"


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
        raise entry_error(entry, ["robots"], f"key 'robots': {entry.robots}, but the input gives {len(names)} robot(s)")
    for r in names:
        rs = ds.robots[r]
        path = sources.of(r, "odom")
        if len(rs.odom) < MIN_ODOMETRY:
            raise FormatError(
                path, f"{r} has {counted(len(rs.odom), 'odometry record')}; a method needs at least {MIN_ODOMETRY}"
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
    fmt = formats.find(entry.format)
    if fmt is None:  # the schema names the declared formats: an entry made in code
        known = ", ".join(f.name for f in formats.FORMATS)
        raise entry_error(entry, ["format"], f"key 'format': {entry.format!r} is not a declared format ({known})")
    fmt.check_entry(entry)
    sums = registry.verify_files(entry, Path(base))
    paths = registry.input_paths(entry, Path(base))
    on_error = entry.protocol.get("on_error", "strict")
    result, meta, sources = fmt.read(entry, paths, on_error)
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
