"""The DP-SLAM raw log (`format: dpslam`): one robot, timestamps
synthesised at `protocol.time_rate_hz`; read by `dpslam.read_dpslam`. The
simulator does not write it."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from mrslam.core.se2 import between
from mrslam.core.streams import Odometry, RobotStreams, Scans
from mrslam.records.errors import FormatError

from ..dataset_entry import DatasetEntry
from .declaration import FormatDeclaration, OnError, Sources, counted, entry_error

if TYPE_CHECKING:
    pass

PROTOCOL = yaml.safe_load(
    """
    time_rate_hz:
      type: number
      exclusiveMinimum: 0
      description: dpslam only; the rate at which timestamps are synthesised
"""
)


def _check_dpslam_entry(entry: DatasetEntry) -> None:
    if entry.robots != 1:
        raise entry_error(entry, ["robots"], f"key 'robots': {entry.robots}, but a DP-SLAM log records one robot")
    if len(entry.files) != 1:
        raise entry_error(entry, ["files"], f"key 'files': {len(entry.files)} files, but a DP-SLAM dataset is one log")


def _dpslam(entry: DatasetEntry, paths: list[Path], on_error: OnError) -> tuple[dict, dict, Sources]:
    from ..dpslam import read_dpslam

    rate = entry.protocol.get("time_rate_hz", 5.0)
    log = read_dpslam(paths[0], rate_hz=rate, on_error=on_error)
    if len(log) < 2:
        skipped = f" ({counted(len(log.bad_lines), 'bad line')} skipped)" if log.bad_lines else ""
        raise FormatError(paths[0], f"{counted(len(log), 'Odometry/Laser pair')}{skipped}; the robot needs at least 2")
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


FORMAT = FormatDeclaration("dpslam", _check_dpslam_entry, _dpslam, protocol=PROTOCOL)
