"""DP-SLAM raw logs (Duke DP-SLAM distribution, e.g. ``loop5.log``).

The file alternates ``Odometry x y theta`` (metres, radians) and
``Laser 181 r_1 .. r_181`` (metres) lines; each pair is one time step. Lines
end with a trailing space in the real file, which the reader ignores.

Conventions
-----------
Beams
    181 beams from -90 deg to +90 deg in 1 deg steps (what DP-SLAM assumes).
Time
    The format has no timestamps. Pair ``i`` gets ``t = i / rate_hz``, where
    ``i`` counts Laser lines from 0, so a skipped bad pair keeps its slot and
    the clock does not shift after it. The default of 5 Hz is a typical scan
    rate of a SICK LMS on a serial line in that era; it is an assumption, not
    a measurement.
Maximum range
    ``loop5.log`` comes from a SICK LMS in mm mode: genuine returns reach
    8.178 m, and 8.183..8.191 m are the sensor's "no valid return" codes
    (8183..8191 mm). The default ``range_max`` is therefore 8.183 m; readings
    at or above it mean "no return" and are kept as they are. (DP-SLAM itself
    ignores readings beyond 7.95 m.)
Bad input
    `FormatError` naming file, 1-based line and problem; with
    ``on_error="skip"`` the line (and the pair it belongs to) is left out and
    listed in `DpslamLog.bad_lines`. A truncated gzip stream and a missing
    file are errors in both modes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from mrslam.datasets.text_lines import (
    LineError,
    LineErrors,
    check_on_error,
    integer_token,
    iter_lines,
    number_tokens,
    range_tokens,
    too_few_or_many,
)

N_BEAMS = 181
DEFAULT_RATE_HZ = 5.0
DEFAULT_RANGE_MAX = 8.183
ANGLE_MIN = -math.pi / 2
ANGLE_INCREMENT = math.pi / 180


@dataclass(frozen=True)
class DpslamLog:
    """Odometry/laser pairs of a DP-SLAM log.

    ``t`` (N,) synthesized seconds, ``odometry`` (N, 3) poses x, y, theta,
    ``ranges`` (N, 181) float32 metres, the beam geometry, and the source
    lines of each pair; ``bad_lines`` holds ``(line, problem)`` (skip mode).
    """

    path: Path
    t: np.ndarray
    odometry: np.ndarray
    ranges: np.ndarray
    rate_hz: float
    angle_min: float
    angle_increment: float
    range_max: float
    odom_line: np.ndarray
    laser_line: np.ndarray
    bad_lines: list[tuple[int, str]] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.t)


def _parse_odometry(tok: list[str]) -> np.ndarray:
    if len(tok) != 4:
        raise LineError(
            f"Odometry needs x y theta (4 tokens) but the line has {len(tok)} ({too_few_or_many(len(tok), 4)})"
        )
    pose = number_tokens(tok, 1, 4)
    if not np.all(np.isfinite(pose)):
        raise LineError(f"Odometry: pose {tok[1:]} is not finite")
    return pose


def _parse_laser(tok: list[str]) -> np.ndarray:
    n = integer_token(tok, 1, "beam count")
    if n != N_BEAMS:
        raise LineError(f"Laser declares {n} beams; DP-SLAM logs have {N_BEAMS} (wrong beam count)")
    found = len(tok) - 2
    if found != n:
        raise LineError(f"Laser declares {n} beams but {found} values follow ({too_few_or_many(found, n)})")
    return range_tokens(tok, 2, n)


class _Pairs:
    """Collects Odometry/Laser pairs; bad lines go to `errors`."""

    def __init__(self, errors: LineErrors):
        self.errors = errors
        self.pending: tuple[np.ndarray, int] | None = None
        self.slot = 0
        self.rows: list[tuple[int, np.ndarray, np.ndarray, int, int]] = []

    def odometry(self, pose: np.ndarray, lineno: int) -> None:
        self.pending = (pose, lineno)

    def laser(self, ranges: np.ndarray, lineno: int, slot: int) -> None:
        if self.pending is None:
            raise LineError("Laser line without a preceding Odometry line")
        pose, odom_line = self.pending
        self.pending = None
        self.rows.append((slot, pose, ranges, odom_line, lineno))

    def drop_pending(self) -> str:
        """Forget the Odometry line waiting for its Laser; the note saying so."""
        if self.pending is None:
            return ""
        line = self.pending[1]
        self.pending = None
        return f"; the pair with the Odometry line {line} is dropped"

    def unpaired_odometry(self, why: str) -> None:
        if self.pending is not None:
            line = self.pending[1]
            self.pending = None
            self.errors.add(line, f"Odometry line is not followed by a Laser line ({why})")


def read_dpslam(
    path: str | Path,
    *,
    rate_hz: float = DEFAULT_RATE_HZ,
    range_max: float = DEFAULT_RANGE_MAX,
    on_error: Literal["strict", "skip"] = "strict",
) -> DpslamLog:
    """Read a DP-SLAM raw log.

    Parameters
    ----------
    path : str or Path
        The log (plain text or gzip).
    rate_hz : float
        Assumed scan rate used to synthesize timestamps (default 5 Hz).
    range_max : float
        Readings at or above this (metres) mean "no return" (default 8.183).
    on_error : {"strict", "skip"}
        Raise `FormatError` at the first bad line, or leave it out and list it.

    Returns
    -------
    DpslamLog
    """
    check_on_error(on_error)
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be a positive number, got {rate_hz!r}")
    if not (math.isfinite(range_max) and range_max > 0):
        raise ValueError(f"range_max must be a positive number, got {range_max!r}")
    path = Path(path)
    errors = LineErrors(path, on_error)
    pairs = _Pairs(errors)
    for lineno, text in iter_lines(path):
        tok = text.split()
        if tok:
            with errors.on_line(lineno, text):
                _read_line(pairs, tok, lineno)
    pairs.unpaired_odometry("the file ends after it; truncated?")
    return _assemble(path, pairs, rate_hz, range_max)


def _read_line(pairs: _Pairs, tok: list[str], lineno: int) -> None:
    kind = tok[0]
    if kind == "Odometry":
        pairs.unpaired_odometry("two Odometry lines in a row")
        pairs.odometry(_parse_odometry(tok), lineno)
    elif kind == "Laser":
        slot = pairs.slot
        pairs.slot += 1
        try:
            ranges = _parse_laser(tok)
        except LineError as exc:
            raise LineError(f"{exc}{pairs.drop_pending()}") from None
        pairs.laser(ranges, lineno, slot)
    else:
        raise LineError(f"unknown record {kind!r}; expected 'Odometry' or 'Laser'")


def _assemble(path: Path, pairs: _Pairs, rate_hz: float, range_max: float) -> DpslamLog:
    n = len(pairs.rows)
    slots = np.array([r[0] for r in pairs.rows], dtype=np.float64)
    odometry = np.array([r[1] for r in pairs.rows], dtype=np.float64).reshape(n, 3)
    ranges = np.array([r[2] for r in pairs.rows], dtype=np.float32).reshape(n, N_BEAMS)
    return DpslamLog(
        path=path,
        t=slots / rate_hz,
        odometry=odometry,
        ranges=ranges,
        rate_hz=float(rate_hz),
        angle_min=ANGLE_MIN,
        angle_increment=ANGLE_INCREMENT,
        range_max=float(range_max),
        odom_line=np.array([r[3] for r in pairs.rows], dtype=np.int64),
        laser_line=np.array([r[4] for r in pairs.rows], dtype=np.int64),
        bad_lines=pairs.errors.bad_lines,
    )
