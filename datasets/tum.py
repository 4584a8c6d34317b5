"""TUM trajectory files: one pose per line, ``t x y z qx qy qz qw``.

The format evo and the TUM RGB-D benchmark tools read (docs/external.md, "Evaluating
your own SLAM system"). Lines starting with ``#`` and blank lines are
comments. Poses here are planar: the writer puts z = 0 and the heading
about z into the quaternion; the reader keeps x, y and the quaternion's
yaw (a tilted pose's roll and pitch are dropped, its z ignored). Times must
increase strictly; every problem is a `FormatError` naming the file and
line.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mrslam.core.streams import Poses
from mrslam.records.atomic import atomic_file
from mrslam.records.errors import FormatError
from mrslam.records.mcap_types import quat_to_yaw

from .text_lines import LineError, LineErrors, finite_number_tokens, iter_lines, need_tokens

LAYOUT = "a TUM pose is 't x y z qx qy qz qw'"


def _pose_row(tok: list[str]) -> tuple[float, float, float, float]:
    need_tokens(tok, 8, LAYOUT)
    t, x, y, _z, qx, qy, qz, qw = (float(v) for v in finite_number_tokens(tok, 0, 8, record="TUM pose"))
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if not 0.5 < norm < 1.5:
        raise LineError(f"quaternion ({qx}, {qy}, {qz}, {qw}) has norm {norm:.3g}, not a rotation")
    return t, x, y, float(quat_to_yaw(qx / norm, qy / norm, qz / norm, qw / norm))


def read_tum(path: str | Path) -> Poses:
    """The poses of a TUM file (FormatError or MissingFileError naming it)."""
    errors = LineErrors(path)
    rows: list[tuple[float, float, float, float]] = []
    last_t, last_line = -math.inf, 0
    for lineno, text in iter_lines(path):
        body = text.strip()
        if not body or body.startswith("#"):
            continue
        with errors.on_line(lineno, text):
            row = _pose_row(body.split())
            if row[0] <= last_t:
                raise LineError(f"time {row[0]!r} does not follow line {last_line}'s {last_t!r}: times must increase")
            rows.append(row)
            last_t, last_line = row[0], lineno
    if not rows:
        raise FormatError(path, "no poses (a TUM file has one 't x y z qx qy qz qw' line per pose)")
    a = np.array(rows, dtype=np.float64)
    return Poses(t=a[:, 0], pose=a[:, 1:4])


def write_tum(path: str | Path, poses: Poses, comment: str | None = None) -> Path:
    """Write `poses` atomically; times with nanosecond digits, positions to
    0.1 um, so that reading them back gives the poses to rounding."""
    path = Path(path)
    lines = [] if comment is None else [f"# {line}\n" for line in comment.splitlines()]
    half = 0.5 * poses.pose[:, 2]
    for t, (x, y, _), qz, qw in zip(poses.t, poses.pose, np.sin(half), np.cos(half), strict=True):
        lines.append(f"{t:.9f} {x:.7f} {y:.7f} 0 0 0 {qz:.12f} {qw:.12f}\n")
    with atomic_file(path) as tmp:
        tmp.write_text("".join(lines), encoding="ascii")
    return path
