"""UTIAS MRCLAM data format: reader and writer.

A MRCLAM folder (Leung et al., IJRR 2011) holds `Barcodes.dat` (subject ->
barcode), `Landmark_Groundtruth.dat` (subject, x, y, sd_x, sd_y) and, per
robot N, `RobotN_Odometry.dat` (time, v, omega), `RobotN_Measurement.dat`
(time, barcode, range, bearing) and `RobotN_Groundtruth.dat` (time, x, y,
theta). Lines starting with `#` are comments; columns are separated by tabs
and/or spaces.

Conventions of `read_mrclam`:

* Robots and landmarks: the landmark subjects are those listed in
  `Landmark_Groundtruth.dat`; every other subject of `Barcodes.dat` is a
  robot (subjects 1-5 in the real data) and must have its three files.
  Robot N becomes `robotN`, landmark subject S keeps the id S.
* Time axis: every stream is shifted by one origin t0, the earliest stamp in
  any `RobotN_*.dat` file of the folder, including robots not selected with
  `robots=`, so that the time axis does not depend on the selection.
  `metadata["time_origin_unix"]` holds `repr(t0)`.
* Equal consecutive stamps are legitimate in Measurement files (one camera
  image can show several barcodes). The real Odometry files also have a few
  (23 in MRCLAM_Dataset6, 18 of them exact copies of the previous line) and
  the Groundtruth files none; in both kinds the first record of equal stamps
  is kept and the others are counted in `skipped.duplicate_time`.
* Barcodes that map to no subject (6 measurements in MRCLAM_Dataset6:
  barcodes 34, 43 and 50) are dropped and counted in
  `skipped.unknown_barcode`; their values are in
  `skipped.unknown_barcode.values`.
* Robot detections have heading NaN: the MRCLAM camera does not measure the
  other robot's heading.
* Odometry poses start at (0, 0, 0) at the robot's first odometry record, in
  its odom frame; the command of record k applies from t_k to t_{k+1}.
* Numbers are ASCII decimals (`text_lines.parse_number`); subjects and
  barcodes are integers up to 2**31 - 1 (the canonical messages store ids
  as int32); stamps and velocities lie within +-1e12 (s, m/s, rad/s): a
  field beyond that is corrupt, and it would overflow the time axis or the
  integrated odometry into a non-finite number.
* Bad lines (`on_error="skip"`) are dropped and counted in
  `skipped.bad_line`. A Landmark_Groundtruth line dropped for a bad value
  still marks its subject as a landmark: it is left out of the map, but its
  observations are kept. Files of robots not selected with `robots=` are
  only checked for existence and their first stamp.
"""

from __future__ import annotations

import io
import logging
import math
import os
import re
import warnings
from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mrslam.core.se2 import wrap
from mrslam.core.streams import (
    Dataset,
    LandmarkMap,
    LandmarkObservations,
    Odometry,
    Poses,
    RobotDetections,
    RobotStreams,
    robot_name,
)
from mrslam.datasets.text_lines import ON_ERROR, LineErrors, parse_number
from mrslam.records.errors import ConfigError, FormatError, MissingFileError

__all__ = ["read_mrclam", "read_barcodes", "integrate_odometry", "robot_file_kinds"]

log = logging.getLogger(__name__)

BARCODES_FILE = "Barcodes.dat"
LANDMARKS_FILE = "Landmark_Groundtruth.dat"
_KINDS = ("Odometry", "Measurement", "Groundtruth")
ROBOT_FILE_KINDS = _KINDS
_ROBOT_FILE = re.compile(r"Robot([1-9][0-9]*)_(Odometry|Measurement|Groundtruth)\.dat")

# A row check: which rows are bad, and the problem text for one bad row.
Check = tuple[np.ndarray, Callable[[int], str]]
MAX_ID = 2**31 - 1
MAX_MAGNITUDE = 1e12


@dataclass(frozen=True)
class _Layout:
    """One file kind: its columns, its header and how the writer prints it."""

    title: str
    columns: tuple[str, ...]
    header: str
    fmt: str
    timed: bool = False
    unique_time: bool = False
    bounded: tuple[int, ...] = ()  # columns within +-MAX_MAGNITUDE


# The writer prints more digits than the originals (ms stamps, mm ranges) so
# that simulated data survive a round trip; the reader accepts any precision.
_BARCODES = _Layout("Barcode", ("subject", "barcode"), "Subject #    Barcode #", "%3d \t %3d")
_LANDMARKS = _Layout(
    "Landmark Groundtruth",
    ("subject", "x", "y", "sd_x", "sd_y"),
    "Subject #    x [m]    y [m]    x std-dev [m]    y std-dev [m]",
    "%3d \t %.8f \t %.8f \t %.8f \t %.8f",
)
_ODOMETRY = _Layout(
    "Odometry",
    ("time", "v", "omega"),
    "Time [s]    forward velocity [m/s]    angular velocity[rad/s]",
    "%.6f \t %.6f \t %.6f",
    timed=True,
    unique_time=True,
    bounded=(0, 1, 2),
)
# The original header calls the second column "Subject #" but it holds barcodes.
_MEASUREMENT = _Layout(
    "Measurement",
    ("time", "barcode", "range", "bearing"),
    "Time [s]    Barcode #    range [m]    bearing [rad]",
    "%.6f \t %3d \t %.6f \t %.6f",
    timed=True,
    bounded=(0,),
)
_GROUNDTRUTH = _Layout(
    "Robot Groundtruth",
    ("time", "x", "y", "theta"),
    "Time [s]    x [m]    y [m]    orientation [rad]",
    "%.6f \t %.8f \t %.8f \t %.8f",
    timed=True,
    unique_time=True,
    bounded=(0,),
)


# --------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------


def integrate_odometry(t: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """Poses (N, 3) from unicycle commands, starting at (0, 0, 0) at t[0].

    The command (v_k, omega_k) is held from t_k to t_{k+1} and integrated
    exactly (motion along a circular arc). The chord form
    v*dt*sinc(omega*dt/2) at heading theta_k + omega*dt/2 equals the usual
    v/omega (sin - sin) closed form and has no 0/0 as omega -> 0.
    """
    t = np.asarray(t, dtype=np.float64)
    twist = np.asarray(twist, dtype=np.float64).reshape(-1, 2)
    pose = np.zeros((len(t), 3))
    if len(t) < 2:
        return pose
    dt = np.diff(t)
    v, omega = twist[:-1, 0], twist[:-1, 1]
    turn = omega * dt
    heading = np.concatenate(([0.0], np.cumsum(turn)))
    chord = v * dt * np.sinc(turn / (2.0 * np.pi))
    mid = heading[:-1] + 0.5 * turn
    pose[1:, 0] = np.cumsum(chord * np.cos(mid))
    pose[1:, 1] = np.cumsum(chord * np.sin(mid))
    pose[:, 2] = wrap(heading)
    return pose


# --------------------------------------------------------------------------
# Parsing and line validation
# --------------------------------------------------------------------------


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise MissingFileError(path, "required file is missing")
    # Undecodable bytes become U+FFFD so that they are reported as a bad value
    # on their line instead of as a decoding error without a line.
    return path.read_text(encoding="utf-8", errors="replace")


def _parse_fast(text: str, ncols: int) -> np.ndarray | None:
    """All data rows, or None when some line does not parse (the slow parse
    then finds which)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
            values = np.loadtxt(io.StringIO(text), comments="#", ndmin=2, dtype=np.float64)
    except ValueError:
        return None
    if values.size == 0:
        return np.empty((0, ncols))
    return values if values.shape[1] == ncols else None


def _token_problem(tokens: list[str], columns: tuple[str, ...]) -> str | None:
    if len(tokens) != len(columns):
        return f"malformed or truncated line: expected {len(columns)} columns ({', '.join(columns)}), got {len(tokens)}"
    for token, column in zip(tokens, columns, strict=True):
        # the syntax numpy.loadtxt (the fast path) takes, not float()'s
        if parse_number(token) is None:
            return f"non-numeric value {token!r} in column '{column}'"
    return None


def _parse_slow(text: str, columns: tuple[str, ...]):
    """Rows (NaN where a line does not parse), their 1-based line numbers and
    the syntax problem of each row (None where it parsed)."""
    rows, lines, problems = [], [], []
    blank = [math.nan] * len(columns)
    for number, raw in enumerate(text.split("\n"), 1):
        tokens = raw.split("#", 1)[0].split()
        if not tokens:
            continue
        problem = _token_problem(tokens, columns)
        rows.append(blank if problem else [float(x) for x in tokens])
        lines.append(number)
        problems.append(problem)
    values = np.array(rows, dtype=np.float64).reshape(-1, len(columns))
    return values, np.array(lines, dtype=np.int64), np.array(problems, dtype=object)


def _finite_check(values: np.ndarray, columns: tuple[str, ...]) -> Check:
    finite = np.isfinite(values)

    def describe(i: int) -> str:
        j = int(np.argmin(finite[i]))
        return f"non-finite value {float(values[i, j])!r} in column '{columns[j]}'"

    return ~finite.all(axis=1), describe


def _integer_check(values: np.ndarray, col: int, name: str, minimum: int) -> Check:
    x = values[:, col]
    with np.errstate(invalid="ignore"):
        bad = (x != np.floor(x)) | (x < minimum) | (x > MAX_ID)
    return bad, lambda i: f"{name} must be an integer in {minimum}..{MAX_ID}, got {float(x[i])!r}"


def _magnitude_check(values: np.ndarray, layout: _Layout) -> Check:
    cols = list(layout.bounded)
    with np.errstate(invalid="ignore"):
        big = np.abs(values[:, cols]) > MAX_MAGNITUDE

    def describe(i: int) -> str:
        j = cols[int(np.argmax(big[i]))]
        return f"value {float(values[i, j])!r} in column '{layout.columns[j]}' is beyond +-{MAX_MAGNITUDE:g}"

    return big.any(axis=1), describe


def _repeat_check(values: np.ndarray, col: int, name: str) -> Check:
    x = values[:, col]
    repeated = np.ones(len(x), dtype=bool)
    repeated[np.unique(x, return_index=True)[1]] = False
    return repeated, lambda i: f"{name} {int(x[i])} is listed twice"


def _backwards_check(t: np.ndarray, ok: np.ndarray) -> Check:
    """Stamps earlier than the latest stamp of the good rows before them.

    Comparing with the running maximum (not just the previous line) means
    that, in skip mode, the rows that remain are non-decreasing in time.
    """
    idx = np.flatnonzero(ok)
    latest = np.full(len(t), np.nan)
    bad = np.zeros(len(t), dtype=bool)
    if len(idx) > 1:
        before = np.maximum.accumulate(t[idx])[:-1]
        latest[idx[1:]] = before
        bad[idx[1:]] = t[idx[1:]] < before
    return (
        bad,
        lambda i: f"time goes backwards: {float(t[i])!r} is earlier than {float(latest[i])!r} on a previous line",
    )


def _row_faults(values, layout: _Layout, checks, syntax=None):
    """Bad-row mask and a describer giving the highest-priority problem."""
    found: list[Check] = []
    if syntax is not None:
        found.append((np.array([p is not None for p in syntax], dtype=bool), lambda i: syntax[i]))
    found.append(_finite_check(values, layout.columns))
    if layout.bounded:
        found.append(_magnitude_check(values, layout))
    found += checks(values)
    bad = np.logical_or.reduce([mask for mask, _ in found])
    if layout.timed:
        found.append(_backwards_check(values[:, 0], ~bad))
        bad = bad | found[-1][0]

    def describe(i: int) -> str:
        return next(text(i) for mask, text in found if mask[i])

    return bad, describe


def _drop_duplicate_stamps(values: np.ndarray, layout: _Layout, tally: Counter) -> np.ndarray:
    if not layout.unique_time or len(values) < 2:
        return values
    t = values[:, 0]
    duplicate = np.concatenate(([False], t[1:] == t[:-1]))
    tally["skipped.duplicate_time"] += int(duplicate.sum())
    return values[~duplicate]


def _no_checks(values: np.ndarray) -> list[Check]:
    return []


def _load_table(
    path: Path,
    layout: _Layout,
    policy: str,
    tally: Counter,
    checks: Callable[[np.ndarray], list[Check]] = _no_checks,
    rejected: list[np.ndarray] | None = None,
) -> np.ndarray:
    """The valid rows of one file, as floats (N, len(layout.columns)).

    numpy parses the file; only when that fails or a check flags a row is
    the file parsed again line by line, to know the line numbers. Rows
    skipped as bad are appended to `rejected` (NaN where unparsable).
    """
    text = _read_text(path)
    values = _parse_fast(text, len(layout.columns))
    if values is not None and not _row_faults(values, layout, checks)[0].any():
        return _drop_duplicate_stamps(values, layout, tally)
    values, lines, syntax = _parse_slow(text, layout.columns)
    bad, describe = _row_faults(values, layout, checks, syntax)
    if bad.any():
        errors = LineErrors(path, policy, tally=tally, key="skipped.bad_line")
        for i in np.flatnonzero(bad):
            errors.add(int(lines[i]), describe(int(i)))
        if rejected is not None:
            rejected.append(values[bad])
        first_line, first_problem = errors.bad_lines[0]
        log.warning("%s: skipped %d bad line(s), first at line %d: %s", path, len(errors), first_line, first_problem)
        values = values[~bad]
    return _drop_duplicate_stamps(values, layout, tally)


# --------------------------------------------------------------------------
# Reader
# --------------------------------------------------------------------------


def _barcode_checks(values: np.ndarray) -> list[Check]:
    return [
        _integer_check(values, 0, "subject", 1),
        _integer_check(values, 1, "barcode", 0),
        _repeat_check(values, 0, "subject"),
        _repeat_check(values, 1, "barcode"),
    ]


def _landmark_checks(subjects: Iterable[int]):
    known = np.array(sorted(subjects), dtype=np.float64)

    def checks(values: np.ndarray) -> list[Check]:
        subject, sd = values[:, 0], values[:, 3:5]
        return [
            _integer_check(values, 0, "subject", 1),
            _repeat_check(values, 0, "subject"),
            (~np.isin(subject, known), lambda i: f"subject {int(subject[i])} has no barcode in {BARCODES_FILE}"),
            (np.asarray((sd < 0).any(axis=1)), lambda i: f"negative standard deviation {float(sd[i].min())!r}"),
        ]

    return checks


def _measurement_checks(robot: int, own_barcode: int):
    def checks(values: np.ndarray) -> list[Check]:
        rng = values[:, 2]
        return [
            _integer_check(values, 1, "barcode", 0),
            (rng < 0, lambda i: f"negative range {float(rng[i])!r}"),
            (values[:, 1] == own_barcode, lambda i: f"robot {robot} observes its own barcode {own_barcode}"),
        ]

    return checks


def _barcodes(folder: Path, policy: str, tally: Counter) -> dict[int, int]:
    rows = _load_table(folder / BARCODES_FILE, _BARCODES, policy, tally, _barcode_checks)
    return {int(s): int(b) for s, b in rows}


def read_barcodes(folder: str | Path) -> dict[int, int]:
    """Subject -> barcode of a MRCLAM folder (strict), e.g. to write data
    with the real barcodes."""
    return _barcodes(Path(folder), "strict", Counter())


def _landmarks(folder: Path, barcodes: Mapping[int, int], policy: str, tally: Counter) -> tuple[LandmarkMap, set[int]]:
    """The map, and the landmark subjects. A line skipped for a bad value
    still names a landmark; without it, its subject would pass for a robot."""
    rejected: list[np.ndarray] = []
    rows = _load_table(folder / LANDMARKS_FILE, _LANDMARKS, policy, tally, _landmark_checks(barcodes), rejected)
    named = np.concatenate([rows[:, 0]] + [r[:, 0] for r in rejected])
    subjects = {int(s) for s in named if np.isfinite(s) and s == np.floor(s)}
    lmap = LandmarkMap(landmark_id=rows[:, 0].astype(np.int64), xy=rows[:, 1:3], sd=rows[:, 3:5])
    return lmap, subjects


def robot_file_kinds(names: Iterable[str]) -> dict[int, set[str]]:
    """Robot number -> the kinds ("Odometry", "Measurement", "Groundtruth")
    of the `RobotN_<kind>.dat` files among the file `names`."""
    kinds: dict[int, set[str]] = {}
    for name in names:
        match = _ROBOT_FILE.fullmatch(name)
        if match:
            kinds.setdefault(int(match.group(1)), set()).add(match.group(2))
    return kinds


def _check_robot_files(folder: Path, barcodes: Mapping[int, int], landmarks: set[int], robots: list[int]) -> None:
    """Every robot has its three files, and every robot file has a robot."""
    for name in sorted(os.listdir(folder)):
        match = _ROBOT_FILE.fullmatch(name)
        if not match:
            continue
        n = int(match.group(1))
        if n not in barcodes:
            raise FormatError(
                folder / name,
                f"robot {n} has files but subject {n} is not in {BARCODES_FILE} (subjects: {sorted(barcodes)})",
            )
        if n in landmarks:
            raise FormatError(folder / name, f"subject {n} is a landmark in {LANDMARKS_FILE}, not a robot")
    for n in robots:
        paths = [folder / f"Robot{n}_{kind}.dat" for kind in _KINDS]
        present = [p.is_file() for p in paths]
        if not any(present):
            raise MissingFileError(
                folder,
                f"robot {n} is listed in {BARCODES_FILE} "
                f"(subject {n}, barcode {barcodes[n]}, not a landmark in "
                f"{LANDMARKS_FILE}) but has no Robot{n}_*.dat files",
            )
        for path, ok in zip(paths, present, strict=True):
            if not ok:
                raise MissingFileError(path, f"required file of robot {n} is missing")


def _selected(robots: Iterable[int | str] | None, available: list[int], folder: Path) -> list[int]:
    if robots is None:
        return available
    if isinstance(robots, (str, int)):
        robots = [robots]
    chosen = set()
    for r in robots:
        try:
            n = int(str(r).removeprefix("robot"))
        except ValueError:
            n = None
        if n not in available:
            raise ConfigError(folder, f"robots: {r!r} is not a robot of this folder (robots: {available})")
        chosen.add(n)
    return sorted(chosen)


def _check_policy(on_error: str) -> None:
    if on_error not in ON_ERROR:
        raise ConfigError(None, f"on_error: expected one of {ON_ERROR}, got {on_error!r}")


@dataclass
class _RawRobot:
    """One robot's validated rows, still in unix time."""

    odometry: np.ndarray
    measurement: np.ndarray
    groundtruth: np.ndarray

    def first_stamps(self) -> list[float]:
        return [float(a[0, 0]) for a in (self.odometry, self.measurement, self.groundtruth) if len(a)]


def _read_raw_robot(folder: Path, n: int, barcodes: Mapping[int, int], policy: str, tally: Counter) -> _RawRobot:
    def path(kind: str) -> Path:
        return folder / f"Robot{n}_{kind}.dat"

    return _RawRobot(
        odometry=_load_table(path("Odometry"), _ODOMETRY, policy, tally),
        measurement=_load_table(path("Measurement"), _MEASUREMENT, policy, tally, _measurement_checks(n, barcodes[n])),
        groundtruth=_load_table(path("Groundtruth"), _GROUNDTRUTH, policy, tally),
    )


def _first_stamp(path: Path) -> float | None:
    """First readable stamp of a file not otherwise loaded: the earliest one,
    since valid files do not go back in time."""
    with path.open(encoding="utf-8", errors="replace") as f:
        for line in f:
            tokens = line.split("#", 1)[0].split()
            t = parse_number(tokens[0]) if tokens else None
            if t is not None and abs(t) <= MAX_MAGNITUDE:
                return t
    return None


def _time_origin(folder: Path, raw: Mapping[int, _RawRobot], others: Iterable[int]) -> float:
    stamps = [t for r in raw.values() for t in r.first_stamps()]
    for n in others:
        for kind in _KINDS:
            t = _first_stamp(folder / f"Robot{n}_{kind}.dat")
            if t is not None:
                stamps.append(t)
    return min(stamps) if stamps else 0.0


def _subjects_of(barcode: np.ndarray, barcodes: Mapping[int, int]) -> np.ndarray:
    """Subject of each barcode, -1 where the barcode maps to no subject."""
    codes = np.array(sorted(barcodes.values()), dtype=np.int64)
    by_code = {b: s for s, b in barcodes.items()}
    subjects = np.array([by_code[b] for b in codes], dtype=np.int64)
    barcode = barcode.astype(np.int64)
    if len(codes) == 0:
        return np.full(len(barcode), -1, dtype=np.int64)
    pos = np.clip(np.searchsorted(codes, barcode), 0, len(codes) - 1)
    return np.where(codes[pos] == barcode, subjects[pos], -1)


def _robot_streams(
    n: int, raw: _RawRobot, t0: float, barcodes: Mapping[int, int], robots: list[int], tally: Counter, unknown: set[int]
) -> RobotStreams:
    odo = raw.odometry
    t_odo = odo[:, 0] - t0
    twist = odo[:, 1:3]
    odom = Odometry(t=t_odo, pose=integrate_odometry(t_odo, twist), twist=twist)

    meas = raw.measurement
    subject = _subjects_of(meas[:, 1], barcodes)
    is_unknown = subject < 0
    tally["skipped.unknown_barcode"] += int(is_unknown.sum())
    unknown.update(int(b) for b in meas[is_unknown, 1])
    is_robot = np.isin(subject, robots)
    is_landmark = ~is_unknown & ~is_robot
    t_meas = meas[:, 0] - t0
    landmarks = LandmarkObservations(
        t=t_meas[is_landmark],
        landmark_id=subject[is_landmark],
        range=meas[is_landmark, 2],
        bearing=meas[is_landmark, 3],
    )
    detections = RobotDetections(
        t=t_meas[is_robot],
        robot=subject[is_robot],
        range=meas[is_robot, 2],
        bearing=meas[is_robot, 3],
        heading=np.full(int(is_robot.sum()), np.nan),
    )

    gt = raw.groundtruth
    truth = None
    if len(gt):
        truth = Poses(t=gt[:, 0] - t0, pose=np.column_stack([gt[:, 1], gt[:, 2], wrap(gt[:, 3])]))
    return RobotStreams(name=robot_name(n), odom=odom, ground_truth=truth, landmarks=landmarks, detections=detections)


def _metadata(t0: float, tally: Counter, unknown: set[int]) -> dict[str, str]:
    return {
        "format": "mrclam",
        "time_origin_unix": repr(float(t0)),
        "time_origin": "earliest stamp in any RobotN_*.dat file of the folder",
        "skipped.unknown_barcode": str(tally["skipped.unknown_barcode"]),
        "skipped.unknown_barcode.values": ",".join(str(b) for b in sorted(unknown)),
        "skipped.duplicate_time": str(tally["skipped.duplicate_time"]),
        "skipped.bad_line": str(tally["skipped.bad_line"]),
    }


def read_mrclam(
    folder: str | Path, *, name: str = "mrclam", robots: Iterable[int | str] | None = None, on_error: str = "strict"
) -> Dataset:
    """Read a MRCLAM folder into a `Dataset` (conventions: module docstring).

    robots: robot numbers or names (`3`, `"robot3"`) to load; default all.
    on_error: "strict" raises FormatError at the first bad line; "skip"
    drops bad lines and counts them in `metadata["skipped.bad_line"]`.
    Folder-level problems (missing files, robots without files) always raise.
    """
    _check_policy(on_error)
    folder = Path(folder)
    if not folder.is_dir():
        raise MissingFileError(folder, "MRCLAM folder does not exist")
    tally: Counter = Counter()
    barcodes = _barcodes(folder, on_error, tally)
    landmark_map, landmark_ids = _landmarks(folder, barcodes, on_error, tally)
    all_robots = sorted(set(barcodes) - landmark_ids)
    _check_robot_files(folder, barcodes, landmark_ids, all_robots)
    chosen = _selected(robots, all_robots, folder)

    raw = {n: _read_raw_robot(folder, n, barcodes, on_error, tally) for n in chosen}
    t0 = _time_origin(folder, raw, [n for n in all_robots if n not in raw])
    unknown: set[int] = set()
    streams = {robot_name(n): _robot_streams(n, r, t0, barcodes, all_robots, tally, unknown) for n, r in raw.items()}
    return Dataset(name=name, robots=streams, landmark_map=landmark_map, metadata=_metadata(t0, tally, unknown))
