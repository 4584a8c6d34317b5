"""The Vicon Tracker CSV of a VICON-lab recording (`read_vicon_csv`,
`write_vicon_csv`); the layout and its assumptions are described in
`rosbag_vicon`."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mrslam.records.atomic import write_text
from mrslam.records.errors import FormatError, MissingFileError

from .text_lines import parse_integer, parse_number

# Vicon CSV


@dataclass(frozen=True)
class ViconTrack:
    """One subject's valid frames: frame numbers, poses (x, y in metres,
    yaw) and the number of frames skipped because its markers were hidden."""

    frames: np.ndarray
    pose: np.ndarray
    occluded: int


@dataclass(frozen=True)
class ViconCsv:
    rate: float
    tracks: dict[str, ViconTrack]  # subject name (before the colon) -> track


_UNITS = {"mm": 1e-3, "m": 1.0, "rad": 1.0, "deg": math.pi / 180.0}


def _yaw_from_rotation(rot: np.ndarray, rotation: str) -> np.ndarray:
    if rotation == "helical":
        mats = Rotation.from_rotvec(rot).as_matrix()
    else:
        mats = Rotation.from_euler("XYZ", rot).as_matrix()
    return np.arctan2(mats[:, 1, 0], mats[:, 0, 0])


def read_vicon_csv(path: str | Path, *, rotation: str = "helical") -> ViconCsv:
    """Parse a Vicon Tracker object export (layout: module docstring)."""
    path = Path(path)
    if rotation not in ("helical", "euler_xyz"):
        raise ValueError(f"rotation must be 'helical' or 'euler_xyz', got {rotation!r}")
    if not path.is_file():
        raise MissingFileError(path, "no such Vicon CSV file")
    rows = _csv_rows(path)
    head = _csv_header(path, rows)
    track_rows = _csv_frames(path, rows[5:], head)
    tracks = {subject: _track(path, rows_, head.rate, rotation) for subject, rows_ in track_rows.items()}
    return ViconCsv(rate=head.rate, tracks=tracks)


def _csv_rows(path: Path) -> list[tuple[int, list[str]]]:
    """(line, stripped cells) of every record. Undecodable bytes become
    U+FFFD, so that the line that has them is named (a bad number, a bad
    label) instead of a decoding error without a line."""
    rows = []
    with path.open(newline="", encoding="utf-8-sig", errors="replace") as f:
        reader = csv.reader(f)
        start = 1
        try:
            for cells in reader:
                rows.append((start, [c.strip() for c in cells]))
                start = reader.line_num + 1
        except csv.Error as err:  # a NUL byte, an unterminated quote, a field over csv's size limit
            raise FormatError(path, f"not a CSV record: {err}", line=reader.line_num or 1) from None
    return rows


@dataclass(frozen=True)
class _CsvHeader:
    rate: float
    subjects: list[tuple[str, int]]  # name, first column
    width: int
    scale: np.ndarray  # unit of each column


def _header_row(path: Path, rows: list[tuple[int, list[str]]], n: int) -> tuple[int, list[str]]:
    if len(rows) < n:
        raise FormatError(path, "file ends inside the header (5 header lines expected)", line=len(rows) + 1)
    return rows[n - 1]


def _csv_header(path: Path, rows: list[tuple[int, list[str]]]) -> _CsvHeader:
    line, cells = _header_row(path, rows, 1)
    kind = cells[0] if cells else ""
    if kind not in ("Objects", "Segments"):
        raise FormatError(path, f"expected 'Objects' (a Vicon Tracker object export), got {kind!r}", line=line)
    line, cells = _header_row(path, rows, 2)
    rate = parse_number(cells[0]) if cells else None
    if rate is None:
        raise FormatError(path, f"expected the frame rate, got {','.join(cells)!r}", line=line)
    if not (math.isfinite(rate) and rate > 0):
        raise FormatError(path, f"frame rate must be > 0, got {rate}", line=line)
    subjects = _csv_subjects(path, *_header_row(path, rows, 3))
    width = max(c for _, c in subjects) + 6
    _csv_labels(path, *_header_row(path, rows, 4), width)
    scale = _csv_units(path, *_header_row(path, rows, 5), _header_row(path, rows, 4)[1], width)
    return _CsvHeader(rate=rate, subjects=subjects, width=width, scale=scale)


def _csv_subjects(path: Path, line: int, cells: list[str]) -> list[tuple[str, int]]:
    subjects: list[tuple[str, int]] = []
    for col, cell in enumerate(cells):
        if not cell:
            continue
        if col < 2 or (col - 2) % 6:
            raise FormatError(
                path,
                f"subject name {cell!r} in column {col + 1}: names must start a group of six columns from column 3",
                line=line,
            )
        subject = cell.removeprefix("Global Angle ").strip().split(":")[0]
        subjects.append((subject, col))
    if not subjects:
        raise FormatError(path, "no subject names", line=line)
    names = [s for s, _ in subjects]
    if len(set(names)) != len(names):
        raise FormatError(path, f"subject named twice: {names}", line=line)
    return subjects


def _csv_labels(path: Path, line: int, header: list[str], width: int) -> None:
    expected = ["Frame", "Sub Frame"] + ["RX", "RY", "RZ", "TX", "TY", "TZ"] * ((width - 2) // 6)
    if header[:width] != expected or any(header[width:]):
        raise FormatError(
            path, f"expected the column labels {','.join(expected[:8])},..., got {','.join(header)!r}", line=line
        )


def _csv_units(path: Path, line: int, units: list[str], header: list[str], width: int) -> np.ndarray:
    scale = np.ones(width)
    for col in range(2, width):
        unit = units[col] if col < len(units) else ""
        want = ("rad", "deg") if (col - 2) % 6 < 3 else ("mm", "m")
        if unit not in want:
            raise FormatError(
                path, f"column {col + 1} ({header[col]}): unit {unit!r}, expected {' or '.join(want)}", line=line
            )
        scale[col] = _UNITS[unit]
    return scale


# Frame numbers count from 1; below 2**53 every one is exact as a float64 time.
MAX_FRAME = 2**53


def _frame_number(path: Path, line: int, cells: list[str], rate: float) -> int:
    frame, sub = parse_integer(cells[0]), parse_integer(cells[1] or "0")
    if frame is None or sub is None:
        raise FormatError(
            path, f"frame number {cells[0]!r} / sub frame {cells[1]!r} is not an integer of at most 64 bits", line=line
        )
    if sub != 0:
        raise FormatError(path, f"sub frame {sub}: only whole frames are supported", line=line)
    if not 1 <= frame <= MAX_FRAME:
        raise FormatError(path, f"frame number {frame}: frame numbers count from 1 and stay below 2**53", line=line)
    if not math.isfinite((frame - 1) / rate):
        raise FormatError(path, f"frame {frame} at the frame rate of {rate} Hz is beyond any time", line=line)
    return frame


# subject -> (line, frame, six values in metres and radians) of its visible frames, and its occluded count
_TrackRows = tuple[list[tuple[int, int, list[float]]], int]


def _csv_frames(path: Path, rows: list[tuple[int, list[str]]], head: _CsvHeader) -> dict[str, _TrackRows]:
    found: dict[str, list[tuple[int, int, list[float]]]] = {s: [] for s, _ in head.subjects}
    occluded = {s: 0 for s, _ in head.subjects}
    last_frame = None
    for line, cells in rows:
        if not any(cells):
            continue
        if any(cells[head.width :]):
            raise FormatError(path, f"{len(cells)} columns, expected {head.width}", line=line)
        cells = cells + [""] * (head.width - len(cells))
        frame = _frame_number(path, line, cells, head.rate)
        if last_frame is not None and frame <= last_frame:
            raise FormatError(path, f"frame {frame} after frame {last_frame}: time going backwards", line=line)
        last_frame = frame
        for subject, col in head.subjects:
            group = cells[col : col + 6]
            if not any(group):
                occluded[subject] += 1
                continue
            nums = _group_values(path, line, frame, subject, group)
            found[subject].append((line, frame, [v * u for v, u in zip(nums, head.scale[col : col + 6], strict=True)]))
    return {s: (found[s], occluded[s]) for s in found}


def _group_values(path: Path, line: int, frame: int, subject: str, group: list[str]) -> list[float]:
    if not all(group):
        raise FormatError(
            path,
            f"frame {frame}, subject {subject}: some of RX..TZ are empty (a hidden frame has all six empty)",
            line=line,
        )
    nums = [parse_number(v) for v in group]
    if any(v is None for v in nums):
        raise FormatError(
            path, f"frame {frame}, subject {subject}: non-numeric value in {','.join(group)!r}", line=line
        )
    values = [float(v) for v in nums if v is not None]
    if not all(map(math.isfinite, values)):
        raise FormatError(path, f"frame {frame}, subject {subject}: non-finite value", line=line)
    return values


def _track(path: Path, rows: _TrackRows, rate: float, rotation: str) -> ViconTrack:
    found, occluded = rows
    v = np.asarray([r[2] for r in found], dtype=np.float64).reshape(-1, 6)
    with np.errstate(invalid="ignore", over="ignore"):
        yaw = _yaw_from_rotation(v[:, :3], rotation) if len(v) else np.zeros(0)
    bad = np.flatnonzero(~np.isfinite(yaw))
    if bad.size:
        # a rotation too large for its rotation matrix (e.g. RZ = 1e300 rad)
        line, frame, _ = found[int(bad[0])]
        raise FormatError(path, f"frame {frame}: rotation {v[bad[0], :3].tolist()} has no finite heading", line=line)
    return ViconTrack(
        frames=np.asarray([r[1] for r in found], dtype=np.int64),
        pose=np.column_stack([v[:, 3], v[:, 4], yaw]),
        occluded=occluded,
    )


def _csv_number(v: float, digits: int) -> str:
    text = f"{v:.{digits}f}"
    return "0" if float(text) == 0.0 else text.rstrip("0").rstrip(".")


def write_vicon_csv(
    path: str | Path, tracks: Mapping[str, tuple[np.ndarray, np.ndarray]], rate: float, *, height: float = 0.25
) -> Path:
    """Write subject -> (frame numbers, poses (N, 3) in m and rad) as a
    Tracker object export; frames a subject lacks get empty cells. The
    markers float at `height` metres; roll and pitch are zero."""
    path = Path(path)
    names = list(tracks)
    last = max((int(f[-1]) for f, _ in tracks.values() if len(f)), default=0)
    out = io.StringIO()
    out.write(f"Objects\n{_csv_number(rate, 6)}\n")
    out.write(",," + ",,,,,,".join(f"Global Angle {n}:{n}" for n in names) + ",,,,,\n")
    out.write("Frame,Sub Frame" + ",RX,RY,RZ,TX,TY,TZ" * len(names) + "\n")
    out.write(",," + ",".join(["rad,rad,rad,mm,mm,mm"] * len(names)) + "\n")
    by_frame = []
    for n in names:
        frames, pose = tracks[n]
        cells = np.full(last + 1, "", dtype=object)
        z = _csv_number(height * 1000.0, 4)
        for f, (x, y, th) in zip(frames, pose, strict=True):
            cells[int(f)] = f"0,0,{_csv_number(th, 7)},{_csv_number(x * 1000.0, 4)},{_csv_number(y * 1000.0, 4)},{z}"
        by_frame.append(cells)
    for f in range(1, last + 1):
        out.write(f"{f},0," + ",".join(c[f] or ",,,,," for c in by_frame) + "\n")
    return write_text(path, out.getvalue())
