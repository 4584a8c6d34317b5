"""CARMEN logger files (``.log``, ``.clf``, optionally gzip): reader and writer.

One message per line, ``TYPE field ... ipc_timestamp hostname logger_timestamp``:

- ``PARAM name value ...``
- ``ODOM x y theta tv rv accel ...``
- ``FLASER n r_1..r_n x y theta odom_x odom_y odom_theta ...`` (``RLASER`` alike,
  rear laser); ``x y theta`` is the laser pose, ``odom_*`` the robot's.
- ``ROBOTLASER1 laser_type start_angle fov angular_resolution max_range accuracy
  remission_mode n r_1..r_n k rem_1..rem_k laser_x laser_y laser_theta
  robot_x robot_y robot_theta tv rv forward_safety_dist side_safety_dist
  turn_axis ...``
- ``TRUEPOS true_x true_y true_theta odom_x odom_y odom_theta ...``

``#`` lines and blank lines are ignored; other message types (``NEFF``, ``SYNC``,
...) are skipped and counted in `CarmenLog.skipped`.

Conventions
-----------
Time
    The data time of a record is its ``ipc_timestamp``: the sending module
    stamps it when the reading is taken, whereas ``logger_timestamp`` is when
    the logger received it (transport delay included) and counts from the
    logger's start. CARMEN's own log reader uses the same field.
Time order
    Within one message type, time must increase strictly; a record whose time
    is earlier than or equal to the previous one is a bad line
    (``time_order="strict"``). ``time_order="keep"`` accepts such records as
    they are and lists each one in `CarmenLog.time_issues`; the RADISH
    "corrected" logs need it (see below).
FLASER / RLASER geometry
    The old format carries no angles. As in CARMEN
    (``carmen_laser_guess_angle_increment``) the scan spans 180 deg from
    -90 deg; an odd beam count ends at +90 deg (181 beams: 1 deg steps, 361:
    0.5 deg), an even one leaves out the last beam (180 beams: 1 deg steps,
    last beam at +89 deg). See `flaser_geometry`.
Maximum range
    From ``robot_front_laser_max`` (``robot_rear_laser_max`` for RLASER) or
    ``laser_front_laser_max_range``-style params when the log has them, else
    81.83 m. A SICK LMS in cm mode reports 8183..8191 (81.83..81.91 m) as
    "no valid return" codes; the Intel log uses 81.83 m for no return, the
    CSAIL and Freiburg logs 81.91 m, so a limit of 81.9 m would turn Intel's
    no-returns into walls. Readings at or above the maximum mean "no return";
    the reader keeps the values as they are in the file.
Bad input
    Numbers are ASCII decimals (`text_lines.parse_number`: no ``1_000``, no
    other scripts' digits), counts ASCII digits; NaN and infinity are bad
    values. `FormatError` naming the file, the 1-based line and the problem; with
    ``on_error="skip"`` the line is left out and listed in `CarmenLog.bad_lines`
    and counted in ``skipped["<bad>"]``. A truncated or corrupt gzip stream is
    an error in both modes: what follows the cut is unknowable, and a quietly
    shortened log would pass every later check.

Real files
----------
The RADISH "corrected" logs in the data mirror (Intel, CSAIL, Freiburg 079)
follow each FLASER with an ``ODOM`` line whose timestamps are 0; Intel's ODOM
times also jitter backwards by up to ~0.2 s and all times are printed with 6
significant digits, which in the CSAIL log (epoch times) leaves only two
distinct values. Read them with ``time_order="keep"`` to get every line, or
with ``on_error="skip"`` to get strictly increasing streams. Stamps that do
not increase, per stream: intel ODOM 3783 of 14541, FLASER 4 of 910; csail
ODOM 1986 of 2394, FLASER 404 of 406; fr079 ODOM 4791 of 9725, FLASER none
(no RLASER, ROBOTLASER1 or TRUEPOS lines). A split uses only the FLASER
stream, and its stamps get the dataset's ``protocol.scan_times`` policy
(`log_split.scan_times`: as logged, repaired and counted, or synthesised).

Writer precision
----------------
`write_carmen` writes poses, velocities and times with Python's shortest
round-trip repr (a bit-exact round trip of float64) and ranges with 4 decimals
(within 5e-5 m; values that came from a CARMEN file, which has at most 3
decimals, come back bit-exact as float32).
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from mrslam.core.streams import _as, _same_length
from mrslam.datasets.text_lines import (
    LineError,
    LineErrors,
    check_on_error,
    count_token,
    finite_number_tokens,
    iter_lines,
    need_tokens,
    parse_number,
    range_tokens,
)
from mrslam.records.errors import FormatError

# SICK LMS "no valid return" codes start at 8183 in the sensor's unit (cm here).
DEFAULT_RANGE_MAX = 81.83
BAD_LINE_KEY = "<bad>"
DEFAULT_HOST = "mrslam"

_TYPE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
RANGE_MAX_PARAMS = {
    "front": ("robot_front_laser_max", "laser_front_laser_max_range"),
    "rear": ("robot_rear_laser_max", "laser_rear_laser_max_range"),
}


# ---------------------------------------------------------------- records


def _lines_col(line, n: int) -> np.ndarray:
    # 0 marks a record that did not come from a file (line numbers are 1-based).
    return np.zeros(n, np.int64) if line is None else _as(line, np.int64, 1, "line")


def _zeros_if_none(a, n: int) -> np.ndarray:
    return np.zeros(n) if a is None else a


@dataclass(frozen=True)
class CarmenOdometry:
    """``ODOM`` records: time (s), pose (N, 3), velocities and source lines."""

    t: np.ndarray
    pose: np.ndarray
    tv: np.ndarray | None = None
    rv: np.ndarray | None = None
    accel: np.ndarray | None = None
    line: np.ndarray | None = None

    def __post_init__(self):
        t = _as(self.t, np.float64, 1, "odom.t")
        n = len(t)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "pose", _as(self.pose, np.float64, 2, "odom.pose", 3))
        for name in ("tv", "rv", "accel"):
            col = _zeros_if_none(getattr(self, name), n)
            object.__setattr__(self, name, _as(col, np.float64, 1, f"odom.{name}"))
        object.__setattr__(self, "line", _lines_col(self.line, n))
        _same_length("odom", t=t, pose=self.pose, tv=self.tv, rv=self.rv, accel=self.accel, line=self.line)

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class CarmenLaser:
    """``FLASER`` / ``RLASER`` records: ranges (N, B) float32 metres, laser and
    robot odometry poses (N, 3)."""

    t: np.ndarray
    ranges: np.ndarray
    laser_pose: np.ndarray
    odom_pose: np.ndarray
    line: np.ndarray | None = None

    def __post_init__(self):
        t = _as(self.t, np.float64, 1, "laser.t")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "ranges", _as(self.ranges, np.float32, 2, "laser.ranges"))
        object.__setattr__(self, "laser_pose", _as(self.laser_pose, np.float64, 2, "laser.laser_pose", 3))
        object.__setattr__(self, "odom_pose", _as(self.odom_pose, np.float64, 2, "laser.odom_pose", 3))
        object.__setattr__(self, "line", _lines_col(self.line, len(t)))
        _same_length(
            "laser", t=t, ranges=self.ranges, laser_pose=self.laser_pose, odom_pose=self.odom_pose, line=self.line
        )

    @property
    def n_beams(self) -> int:
        return int(self.ranges.shape[1])

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class CarmenRobotLaser:
    """``ROBOTLASER1`` records: per-record beam geometry (rad, m), ranges
    (N, B) float32, laser and robot poses (N, 3). Remissions are not kept."""

    t: np.ndarray
    start_angle: np.ndarray
    fov: np.ndarray
    resolution: np.ndarray
    max_range: np.ndarray
    ranges: np.ndarray
    laser_pose: np.ndarray
    robot_pose: np.ndarray
    line: np.ndarray | None = None

    def __post_init__(self):
        t = _as(self.t, np.float64, 1, "robotlaser.t")
        object.__setattr__(self, "t", t)
        for name in ("start_angle", "fov", "resolution", "max_range"):
            object.__setattr__(self, name, _as(getattr(self, name), np.float64, 1, f"robotlaser.{name}"))
        object.__setattr__(self, "ranges", _as(self.ranges, np.float32, 2, "robotlaser.ranges"))
        object.__setattr__(self, "laser_pose", _as(self.laser_pose, np.float64, 2, "robotlaser.laser_pose", 3))
        object.__setattr__(self, "robot_pose", _as(self.robot_pose, np.float64, 2, "robotlaser.robot_pose", 3))
        object.__setattr__(self, "line", _lines_col(self.line, len(t)))
        _same_length(
            "robotlaser",
            t=t,
            start_angle=self.start_angle,
            fov=self.fov,
            resolution=self.resolution,
            max_range=self.max_range,
            ranges=self.ranges,
            laser_pose=self.laser_pose,
            robot_pose=self.robot_pose,
            line=self.line,
        )

    @property
    def n_beams(self) -> int:
        return int(self.ranges.shape[1])

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class CarmenTruePos:
    """``TRUEPOS`` records (simulator ground truth): true and odometry poses."""

    t: np.ndarray
    true_pose: np.ndarray
    odom_pose: np.ndarray
    line: np.ndarray | None = None

    def __post_init__(self):
        t = _as(self.t, np.float64, 1, "truepos.t")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "true_pose", _as(self.true_pose, np.float64, 2, "truepos.true_pose", 3))
        object.__setattr__(self, "odom_pose", _as(self.odom_pose, np.float64, 2, "truepos.odom_pose", 3))
        object.__setattr__(self, "line", _lines_col(self.line, len(t)))
        _same_length("truepos", t=t, true_pose=self.true_pose, odom_pose=self.odom_pose, line=self.line)

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class CarmenLog:
    """Everything `read_carmen` found in one file.

    ``skipped`` counts lines of unparsed message types per type, and bad lines
    under ``"<bad>"`` (skip mode); ``bad_lines`` and ``time_issues`` hold
    ``(line, problem)`` pairs.
    """

    path: Path
    params: dict[str, str]
    odom: CarmenOdometry
    flaser: CarmenLaser
    rlaser: CarmenLaser
    robotlaser: CarmenRobotLaser
    truepos: CarmenTruePos
    skipped: dict[str, int] = field(default_factory=dict)
    bad_lines: list[tuple[int, str]] = field(default_factory=list)
    time_issues: list[tuple[int, str]] = field(default_factory=list)


# ---------------------------------------------------------------- geometry


def flaser_geometry(
    n_beams: int, params: Mapping[str, str] | None = None, *, laser: Literal["front", "rear"] = "front"
) -> tuple[float, float, float]:
    """Beam geometry of an old-format FLASER / RLASER scan.

    Parameters
    ----------
    n_beams : int
        Beams per scan (at least 2).
    params : mapping, optional
        The log's PARAM values; the maximum range is taken from them if present.
    laser : {"front", "rear"}
        Which laser's range parameter applies.

    Returns
    -------
    angle_min, angle_increment, range_max : float
        Radians, radians, metres (see the module docstring).
    """
    if n_beams < 2:
        raise ValueError(f"a scan needs at least 2 beams to have a geometry, got {n_beams}")
    increment = math.pi / (n_beams - 1) if n_beams % 2 else math.pi / n_beams
    return -math.pi / 2, increment, _range_max(params or {}, laser)


def _range_max(params: Mapping[str, str], laser: str) -> float:
    for key in RANGE_MAX_PARAMS[laser]:
        if key in params:
            value = parse_number(params[key])
            if value is None or not (math.isfinite(value) and value > 0):
                raise FormatError(None, f"PARAM {key} = {params[key]!r} is not a positive range")
            return value
    return DEFAULT_RANGE_MAX


# ---------------------------------------------------------------- reading


def _parse_odom(tok):
    need_tokens(tok, 10, "ODOM has x y theta tv rv accel and 3 trailer fields")
    v = finite_number_tokens(tok, 1, 8)
    finite_number_tokens(tok, 9, 10)
    return v[6], None, v[:6]


def _parse_truepos(tok):
    need_tokens(tok, 10, "TRUEPOS has 6 pose fields and 3 trailer fields")
    v = finite_number_tokens(tok, 1, 8)
    finite_number_tokens(tok, 9, 10)
    return v[6], None, v[:6]


def _parse_laser(tok):
    n = count_token(tok, 1, "beam count")
    need_tokens(tok, n + 11, f"{tok[0]} declares {n} beams")
    ranges = range_tokens(tok, 2, n)
    v = finite_number_tokens(tok, n + 2, n + 9)
    finite_number_tokens(tok, n + 10, n + 11)
    return v[6], n, (ranges, v[:6])


def _parse_robotlaser(tok):
    if len(tok) < 9:
        raise LineError(
            f"ROBOTLASER1 needs 8 fields before its ranges but the line has {len(tok)} tokens (truncated line)"
        )
    head = finite_number_tokens(tok, 1, 8)
    n = count_token(tok, 8, "beam count")
    k = count_token(tok, 9 + n, "remission count")
    need_tokens(tok, n + k + 24, f"ROBOTLASER1 declares {n} beams and {k} remissions")
    ranges = range_tokens(tok, 9, n)
    rest = finite_number_tokens(tok, 10 + n, n + k + 22)
    finite_number_tokens(tok, n + k + 23, n + k + 24)
    poses = rest[k : k + 6]
    # start_angle, fov, angular_resolution, maximum_range
    return rest[-1], n, (head[1:5], ranges, poses)


# Each parser returns (ipc_timestamp, beam count or None, row of values).
_PARSERS: dict[str, Callable] = {
    "ODOM": _parse_odom,
    "TRUEPOS": _parse_truepos,
    "FLASER": _parse_laser,
    "RLASER": _parse_laser,
    "ROBOTLASER1": _parse_robotlaser,
}


class _Stream:
    """Rows of one message type, checked for beam count and time order."""

    def __init__(self, kind: str, keep_time_issues: list | None):
        self.kind = kind
        self.keep_time_issues = keep_time_issues
        self.t: list[float] = []
        self.rows: list = []
        self.lines: list[int] = []
        self.n_beams: int | None = None
        self.first_line = 0

    def add(self, t: float, n_beams: int | None, row, lineno: int) -> None:
        self._check_beams(n_beams)
        self._check_time(t, lineno)
        if self.n_beams is None:
            self.n_beams, self.first_line = n_beams, lineno
        self.t.append(t)
        self.rows.append(row)
        self.lines.append(lineno)

    def _check_beams(self, n_beams: int | None) -> None:
        if self.n_beams is not None and n_beams != self.n_beams:
            raise LineError(
                f"{self.kind} has {n_beams} beams but the earlier {self.kind} scans "
                f"have {self.n_beams} (first at line {self.first_line}); "
                "the beam count must not change"
            )

    def _check_time(self, t: float, lineno: int) -> None:
        if not self.t or t > self.t[-1]:
            return
        prev, prev_line = self.t[-1], self.lines[-1]
        if t == prev:
            problem = (
                f"duplicate timestamp: {self.kind} time {t!r} equals that of the "
                f"previous {self.kind} (line {prev_line})"
            )
        else:
            problem = (
                f"time goes backwards: {self.kind} time {t!r} is earlier than "
                f"{prev!r} of the previous {self.kind} (line {prev_line})"
            )
        if self.keep_time_issues is None:
            raise LineError(problem)
        self.keep_time_issues.append((lineno, problem))


def _parse_param(tok: list[str], params: dict[str, str]) -> None:
    if len(tok) < 3:
        raise LineError("PARAM needs a name and a value (truncated line)")
    # A later PARAM is a change made while logging, so the last value wins.
    params[tok[1]] = tok[2]


def read_carmen(
    path: str | Path,
    *,
    on_error: Literal["strict", "skip"] = "strict",
    time_order: Literal["strict", "keep"] = "strict",
) -> CarmenLog:
    """Read a CARMEN log (plain or gzip).

    Parameters
    ----------
    path : str or Path
        The log file.
    on_error : {"strict", "skip"}
        Raise `FormatError` at the first bad line, or leave bad lines out and
        list them in ``bad_lines``.
    time_order : {"strict", "keep"}
        Treat a time that does not increase within a message type as a bad
        line, or keep the record and list it in ``time_issues``.

    The first accepted scan of a laser type fixes its beam count; in skip
    mode, times are compared with the last accepted record of the type.

    Returns
    -------
    CarmenLog
    """
    check_on_error(on_error)
    if time_order not in ("strict", "keep"):
        raise ValueError(f"time_order must be 'strict' or 'keep', got {time_order!r}")
    path = Path(path)
    params: dict[str, str] = {}
    skipped: Counter[str] = Counter()
    bad = LineErrors(path, on_error, tally=skipped, key=BAD_LINE_KEY)
    time_issues: list[tuple[int, str]] = []
    keep = time_issues if time_order == "keep" else None
    streams = {kind: _Stream(kind, keep) for kind in _PARSERS}

    for lineno, text in iter_lines(path):
        tok = text.split()
        if not tok or tok[0].startswith("#"):
            continue
        with bad.on_line(lineno, text):
            _read_line(tok, lineno, params, streams, skipped)

    return CarmenLog(
        path=path,
        params=params,
        odom=_odometry(streams["ODOM"]),
        flaser=_laser(streams["FLASER"]),
        rlaser=_laser(streams["RLASER"]),
        robotlaser=_robotlaser(streams["ROBOTLASER1"]),
        truepos=_truepos(streams["TRUEPOS"]),
        skipped=dict(skipped),
        bad_lines=bad.bad_lines,
        time_issues=time_issues,
    )


def _read_line(tok: list[str], lineno: int, params: dict, streams: dict, skipped: Counter) -> None:
    kind = tok[0]
    parser = _PARSERS.get(kind)
    if parser is not None:
        t, n_beams, row = parser(tok)
        streams[kind].add(float(t), n_beams, row, lineno)
    elif kind == "PARAM":
        _parse_param(tok, params)
    elif _TYPE_NAME.match(kind):
        skipped[kind] += 1
    else:
        # A wrapped or spliced line would otherwise be counted as a "type".
        raise LineError(f"line does not start with a message type: {kind!r}")


def _table(stream: _Stream, width: int) -> np.ndarray:
    return np.array(stream.rows, dtype=np.float64).reshape(len(stream.rows), width)


def _stack_ranges(rows: list[np.ndarray], n_beams: int | None) -> np.ndarray:
    if not rows:
        return np.zeros((0, n_beams or 0), np.float32)
    return np.stack(rows)


def _odometry(s: _Stream) -> CarmenOdometry:
    v = _table(s, 6)
    return CarmenOdometry(
        t=np.asarray(s.t), pose=v[:, :3], tv=v[:, 3], rv=v[:, 4], accel=v[:, 5], line=np.asarray(s.lines)
    )


def _truepos(s: _Stream) -> CarmenTruePos:
    v = _table(s, 6)
    return CarmenTruePos(t=np.asarray(s.t), true_pose=v[:, :3], odom_pose=v[:, 3:], line=np.asarray(s.lines))


def _laser(s: _Stream) -> CarmenLaser:
    poses = np.array([p for _, p in s.rows]).reshape(len(s.rows), 6)
    return CarmenLaser(
        t=np.asarray(s.t),
        ranges=_stack_ranges([r for r, _ in s.rows], s.n_beams),
        laser_pose=poses[:, :3],
        odom_pose=poses[:, 3:],
        line=np.asarray(s.lines),
    )


def _robotlaser(s: _Stream) -> CarmenRobotLaser:
    n = len(s.rows)
    geometry = np.array([g for g, _, _ in s.rows]).reshape(n, 4)
    poses = np.array([p for _, _, p in s.rows]).reshape(n, 6)
    return CarmenRobotLaser(
        t=np.asarray(s.t),
        start_angle=geometry[:, 0],
        fov=geometry[:, 1],
        resolution=geometry[:, 2],
        max_range=geometry[:, 3],
        ranges=_stack_ranges([r for _, r, _ in s.rows], s.n_beams),
        laser_pose=poses[:, :3],
        robot_pose=poses[:, 3:],
        line=np.asarray(s.lines),
    )
