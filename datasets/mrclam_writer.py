"""Writing a MRCLAM folder (`write_mrclam`): Barcodes.dat,
Landmark_Groundtruth.dat and RobotK_{Odometry,Measurement,Groundtruth}.dat
in the layouts `mrclam.read_mrclam` reads; the folder appears whole."""

from __future__ import annotations

import io
import math
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from mrslam.core.se2 import wrap
from mrslam.core.streams import (
    Dataset,
    LandmarkMap,
    RobotStreams,
)
from mrslam.records.atomic import atomic_dir

from .mrclam import _BARCODES, _GROUNDTRUTH, _LANDMARKS, _MEASUREMENT, _ODOMETRY, BARCODES_FILE, LANDMARKS_FILE, _Layout

# --------------------------------------------------------------------------
# Writer
# --------------------------------------------------------------------------


def _require(ok: bool, problem: str) -> None:
    if not ok:
        raise ValueError(f"write_mrclam: {problem}")


def _require_times(t: np.ndarray, what: str, strict: bool) -> None:
    _require(bool(np.isfinite(t).all()), f"{what}: times must be finite")
    steps = np.diff(t)
    ok = (steps > 0).all() if strict else (steps >= 0).all()
    # Equal stamps would be dropped as duplicates on reading.
    _require(bool(ok), f"{what}: times must be {'strictly ' if strict else ''}increasing")


def _table_text(layout: _Layout, columns: list[np.ndarray]) -> str:
    head = (
        "# UTIAS Multi-Robot Cooperative Localization and Mapping Dataset\n"
        "# produced by mrslam.datasets.mrclam.write_mrclam\n"
        f"# {layout.title} Data Format:\n"
        f"# {layout.header}\n"
    )
    rows = np.column_stack(columns) if columns and len(columns[0]) else np.empty((0, 0))
    if not len(rows):
        return head
    body = io.StringIO()
    np.savetxt(body, rows, fmt=layout.fmt)
    return head + body.getvalue()


def _robot_number(name: str) -> int:
    match = re.fullmatch(r"robot([1-9][0-9]*)", name)
    _require(match is not None, f"robot name {name!r} is not of the form robotN")
    assert match is not None
    return int(match.group(1))


def _barcode_table(subjects: list[int], barcodes: Mapping[int, int] | None) -> dict[int, int]:
    """Subject -> barcode for the subjects written; identity by default.
    Extra subjects of `barcodes` are left out, since a robot listed without
    files would make the folder unreadable."""
    if barcodes is None:
        return {s: s for s in subjects}
    missing = [s for s in subjects if s not in barcodes]
    _require(not missing, f"barcodes: no barcode for subject(s) {missing}")
    table = {s: int(barcodes[s]) for s in subjects}
    _require(all(b >= 0 for b in table.values()), "barcodes: barcodes must be >= 0")
    _require(len(set(table.values())) == len(table), "barcodes: barcodes must be distinct")
    return table


def _odometry_text(r: RobotStreams, origin: float) -> str:
    odom = r.odom
    _require(bool(np.isfinite(odom.twist).all()), f"{r.name}: odometry twist must be finite (MRCLAM stores v, omega)")
    _require_times(odom.t, f"{r.name} odometry", strict=True)
    return _table_text(_ODOMETRY, [odom.t + origin, odom.twist[:, 0], odom.twist[:, 1]])


def _check_range_bearing(name: str, obs) -> None:
    _require(bool(np.isfinite(obs.t).all()), f"{name}: times must be finite")
    _require(bool(np.isfinite(obs.range).all() and (obs.range >= 0).all()), f"{name}: ranges must be finite and >= 0")
    _require(bool(np.isfinite(obs.bearing).all()), f"{name}: bearings must be finite")


def _measurement_text(
    n: int, r: RobotStreams, origin: float, codes: Mapping[int, int], robots: set[int], landmark_ids: set[int]
) -> str:
    parts = []
    if r.landmarks is not None and len(r.landmarks):
        lm = r.landmarks
        _check_range_bearing(f"{r.name} landmarks", lm)
        stray = sorted(set(lm.landmark_id.tolist()) - landmark_ids)
        _require(not stray, f"{r.name}: landmark id(s) {stray} are not in the landmark map")
        parts.append((lm.t, lm.landmark_id, lm.range, lm.bearing))
    if r.detections is not None and len(r.detections):
        det = r.detections
        _check_range_bearing(f"{r.name} detections", det)
        stray = sorted(set(det.robot.tolist()) - (robots - {n}))
        _require(not stray, f"{r.name}: detections of robot(s) {stray}, which are not other robots of the dataset")
        parts.append((det.t, det.robot, det.range, det.bearing))
    if not parts:
        return _table_text(_MEASUREMENT, [])
    t, subject, rng, bearing = (np.concatenate(c) for c in zip(*parts, strict=True))
    order = np.argsort(t, kind="stable")
    barcode = np.array([codes[int(s)] for s in subject], dtype=np.float64)
    return _table_text(_MEASUREMENT, [t[order] + origin, barcode[order], rng[order], bearing[order]])


def _groundtruth_text(r: RobotStreams, origin: float) -> str:
    gt = r.ground_truth
    if gt is None or not len(gt):
        return _table_text(_GROUNDTRUTH, [])
    _require_times(gt.t, f"{r.name} ground truth", strict=True)
    _require(bool(np.isfinite(gt.pose).all()), f"{r.name}: ground-truth poses must be finite")
    return _table_text(_GROUNDTRUTH, [gt.t + origin, gt.pose[:, 0], gt.pose[:, 1], wrap(gt.pose[:, 2])])


def _landmark_text(lmap: LandmarkMap) -> str:
    _require(
        bool(np.isfinite(lmap.xy).all() and np.isfinite(lmap.sd).all() and (lmap.sd >= 0).all()),
        "landmark map: positions must be finite, sd finite and >= 0",
    )
    return _table_text(_LANDMARKS, [lmap.landmark_id, lmap.xy[:, 0], lmap.xy[:, 1], lmap.sd[:, 0], lmap.sd[:, 1]])


def _render(dataset: Dataset, origin: float, barcodes: Mapping[int, int] | None) -> dict[str, str]:
    """The text of every file; raises before anything is written."""
    _require(math.isfinite(origin), "time_origin_unix must be finite")
    robots = {_robot_number(name): r for name, r in dataset.robots.items()}
    lmap = dataset.landmark_map or LandmarkMap(np.empty(0), np.empty((0, 2)), np.empty((0, 2)))
    landmark_ids = [int(i) for i in lmap.landmark_id]
    _require(len(set(landmark_ids)) == len(landmark_ids), "landmark map: ids must be distinct")
    _require(all(i >= 1 for i in landmark_ids), "landmark map: ids must be >= 1")
    clash = sorted(set(robots) & set(landmark_ids))
    _require(not clash, f"subject(s) {clash} are both a robot and a landmark")
    codes = _barcode_table(sorted(robots) + sorted(landmark_ids), barcodes)

    files = {
        BARCODES_FILE: _table_text(_BARCODES, [np.array(list(codes)), np.array(list(codes.values()))]),
        LANDMARKS_FILE: _landmark_text(lmap),
    }
    for n, r in sorted(robots.items()):
        files[f"Robot{n}_Odometry.dat"] = _odometry_text(r, origin)
        files[f"Robot{n}_Measurement.dat"] = _measurement_text(n, r, origin, codes, set(robots), set(landmark_ids))
        files[f"Robot{n}_Groundtruth.dat"] = _groundtruth_text(r, origin)
    return files


def write_mrclam(
    folder: str | Path, dataset: Dataset, *, time_origin_unix: float = 0.0, barcodes: Mapping[int, int] | None = None
) -> Path:
    """Write `dataset` as a MRCLAM folder, replacing `folder` atomically.

    Stamps are written as `time_origin_unix + t`. Odometry is written as its
    twist (which must be finite); the poses are not stored, the reader
    integrates them again. Landmark observations and robot detections become
    barcode measurements (detection headings are not stored: MRCLAM has no
    such column). Every observed landmark must be in `dataset.landmark_map`.
    `barcodes` maps subject -> barcode (robot N is subject N, landmark id S
    is subject S); by default each barcode equals its subject.

    The files are written into a hidden sibling folder that is renamed into
    place once complete; on failure it is removed and an existing `folder`
    is left as it was.
    """
    dest = Path(folder)
    if dest.exists() and not dest.is_dir():
        raise NotADirectoryError(f"write_mrclam: {dest} exists and is not a folder")
    files = _render(dataset, float(time_origin_unix), barcodes)
    with atomic_dir(dest) as tmp:
        for name, text in files.items():
            (tmp / name).write_text(text, encoding="utf-8")
    return dest
