"""A dataset as CARMEN logs and TUM ground truth, for tools outside this package.

`write_carmen_logs` writes one CARMEN log per robot, `<r>.log`, which
CARMEN, GMapping's `gfs` tools and MRPT read (datasets/carmen.py has the
format): PARAM lines for the laser, then ODOM and FLASER lines in time
order.

    PARAM robot_front_laser_max <range_max>       readings at or above it are no return
    PARAM laser_front_laser_resolution <deg>      the beam spacing (GMapping, MRPT)
    PARAM robot_frontlaser_offset 0.0             the laser sits at the robot's centre
    ODOM x y theta tv rv accel ...                every odometry record (accel 0)
    FLASER n r_1..r_n x y theta odom_x odom_y odom_theta ...

Times are the canonical times (seconds since the dataset's time origin) as
the ipc_timestamp, the data time CARMEN readers use. FLASER's pose fields
hold the odometry interpolated at the scan's time, for laser and robot
alike: no laser mounting is recorded (the scans are taken at the robot's
pose), and a SLAM tool that reads only FLASER lines (gfs) still gets the
odometry. There is no ground truth in the logs (no TRUEPOS): a SLAM system
must not see it; `write_tum_ground_truth` writes it beside them.

What the format keeps: times, poses and velocities bit-exact (shortest
round-trip repr); ranges to 4 decimals (within 5e-5 m; values that came
from a CARMEN log come back bit-exact); a beam with no return (+inf) as
the maximum range, CARMEN's no-return value; the beam geometry as FLASER
implies it (180 degrees from -90: `carmen.flaser_geometry`), so a dataset
whose scans have another geometry is refused rather than written wrong
(export it as a ROS 2 bag). Lost: an unknown velocity (NaN), written as 0
(CARMEN has no such value); range_min; robot detections and landmark
observations (CARMEN logs have no record for them).

`read_carmen_logs` reads such a folder back into streams.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from mrslam.core.se2 import wrap
from mrslam.core.streams import Dataset, Odometry, Poses, RobotStreams, Scans, robot_number
from mrslam.records.atomic import atomic_files
from mrslam.records.errors import DataError, FormatError, MissingFileError

from .carmen import CarmenLaser, CarmenOdometry, flaser_geometry, read_carmen
from .carmen_writer import write_carmen
from .tum import read_tum, write_tum

ROBOT_FILE = re.compile(r"robot[1-9][0-9]*")


def _where(ds: Dataset, r: str) -> str:
    return f"{ds.name} realisation {ds.realisation} {r}"


def check_flaser_geometry(ds: Dataset, r: str, scans: Scans) -> None:
    """DataError unless FLASER lines carry `scans`' beam geometry exactly
    (as the float32 a LaserScan holds)."""
    if scans.n_beams < 2:
        raise DataError(_where(ds, r), f"scans of {scans.n_beams} beams: a FLASER line needs at least 2")
    angle_min, increment, _ = flaser_geometry(scans.n_beams)
    implied = (float(np.float32(angle_min)), float(np.float32(increment)))
    if implied != (scans.angle_min, scans.angle_increment):  # both float32 values
        fov = np.degrees(scans.angle_increment * (scans.n_beams - 1))
        raise DataError(
            _where(ds, r),
            f"scans of {scans.n_beams} beams from {np.degrees(scans.angle_min):.4g} deg over {fov:.4g} deg: "
            "CARMEN FLASER lines imply 180 deg from -90 deg, so the log would misplace every beam "
            "(export the ros2 format instead)",
        )


def _pose_at(odom: Odometry, t: np.ndarray) -> np.ndarray:
    """The odometry pose at times `t`: a record's own pose at its time,
    linear between records (the heading the short way round), held at the
    ends."""
    n = len(odom)
    if n == 0:
        return np.zeros((len(t), 3))
    k = np.clip(np.searchsorted(odom.t, t, side="right") - 1, 0, n - 1)  # the last record at or before t
    k1 = np.minimum(k + 1, n - 1)
    span = odom.t[k1] - odom.t[k]
    f = np.where(span > 0, np.clip((t - odom.t[k]) / np.where(span > 0, span, 1.0), 0.0, 1.0), 0.0)
    a, b = odom.pose[k], odom.pose[k1]
    step = np.column_stack([b[:, 0] - a[:, 0], b[:, 1] - a[:, 1], wrap(b[:, 2] - a[:, 2])])
    mid = a + f[:, None] * step
    mid[:, 2] = wrap(mid[:, 2])
    return np.where((f == 0)[:, None], a, mid)


def _laser_params(scans: Scans) -> dict[str, str]:
    n = scans.n_beams
    resolution = 180.0 / (n - 1) if n % 2 else 180.0 / n  # degrees, as flaser_geometry spaces the beams
    return {
        # the shortest text that reads back as the float32 the scans hold
        "robot_front_laser_max": np.format_float_positional(np.float32(scans.range_max), unique=True, trim="0"),
        "laser_front_laser_resolution": repr(resolution),
        "robot_frontlaser_offset": "0.0",
    }


def write_carmen_logs(folder: str | Path, ds: Dataset) -> list[Path]:
    """One CARMEN log per robot, `folder/<r>.log` (see the module
    docstring), written together: on any error none is left and the files
    that were there stay. DataError where a robot's data cannot be written
    as CARMEN lines."""
    folder = Path(folder)
    names = []
    with atomic_files(folder) as stage:
        for r in ds.robot_names():
            rs = ds.robots[r]
            od = rs.odom
            tv, rv = (np.where(np.isfinite(od.twist[:, k]), od.twist[:, k], 0.0) for k in (0, 1))
            kwargs: dict = {"odom": CarmenOdometry(t=od.t, pose=od.pose, tv=tv, rv=rv)}
            params: dict[str, str] = {}
            if rs.scans is not None and len(rs.scans):
                sc = rs.scans
                check_flaser_geometry(ds, r, sc)
                ranges = np.where(np.isposinf(sc.ranges), np.float32(sc.range_max), sc.ranges)
                at = _pose_at(od, sc.t)
                kwargs["flaser"] = CarmenLaser(t=sc.t, ranges=ranges, laser_pose=at, odom_pose=at)
                params = _laser_params(sc)
            comments = [
                f"mrslam export: dataset {ds.name} realisation {ds.realisation}, {r}",
                "times: seconds since the dataset's time origin; no ground truth (see the tum/ files)",
            ]
            try:
                write_carmen(stage / f"{r}.log", params=params, host=r, comments=comments, **kwargs)
            except ValueError as exc:  # what write_carmen refuses (times not increasing, negative ranges)
                raise DataError(_where(ds, r), f"cannot be written as a CARMEN log: {exc}") from None
            names.append(f"{r}.log")
    return [folder / n for n in names]


def _robot_files(folder: Path, suffix: str) -> list[Path]:
    """`folder/robot<K><suffix>` by K."""
    found = [p for p in folder.glob(f"robot*{suffix}") if ROBOT_FILE.fullmatch(p.stem)]
    return sorted(found, key=lambda p: robot_number(p.stem))


def read_carmen_logs(folder: str | Path) -> dict[str, RobotStreams]:
    """The odometry and scans of the `<r>.log` files in `folder`, read with
    `carmen.read_carmen` (strict) and the FLASER geometry its PARAM lines
    give; range_min is 0, as the format does not keep it. The inverse of
    `write_carmen_logs` as far as the text keeps (the module docstring)."""
    folder = Path(folder)
    paths = _robot_files(folder, ".log")
    if not paths:
        raise MissingFileError(folder, "no robot<K>.log CARMEN logs")
    robots = {}
    for path in paths:
        log = read_carmen(path)
        od = log.odom
        assert od.tv is not None and od.rv is not None  # zeros where the log has none
        rs = RobotStreams(name=path.stem, odom=Odometry(t=od.t, pose=od.pose, twist=np.column_stack([od.tv, od.rv])))
        if len(log.flaser):
            try:
                angle_min, increment, range_max = flaser_geometry(log.flaser.n_beams, log.params)
            except FormatError as exc:  # a bad PARAM value: the geometry cannot name the log
                raise FormatError(path, exc.problem) from None
            except ValueError as exc:
                raise FormatError(path, str(exc)) from None
            rs.scans = Scans(
                t=log.flaser.t,
                ranges=log.flaser.ranges,
                angle_min=angle_min,
                angle_increment=increment,
                range_min=0.0,
                range_max=range_max,
            )
        robots[path.stem] = rs
    return robots


def write_tum_ground_truth(folder: str | Path, ds: Dataset) -> list[Path]:
    """`folder/<r>.tum`, the ground truth of each robot that has some, in
    the `world` frame, times as in the bag and the logs (seconds since the
    dataset's time origin); written together, as `write_carmen_logs`.
    evo reads them (`evo_ape tum robot1.tum estimate.tum`)."""
    folder = Path(folder)
    names = []
    with atomic_files(folder) as stage:
        for r in ds.robot_names():
            gt = ds.robots[r].ground_truth
            if gt is None or len(gt) == 0:
                continue
            comment = (
                f"mrslam export: ground truth of {r}, dataset {ds.name} realisation {ds.realisation}\n"
                "frame world; t in seconds since the dataset's time origin; t x y z qx qy qz qw"
            )
            write_tum(stage / f"{r}.tum", gt, comment=comment)
            names.append(f"{r}.tum")
    return [folder / n for n in names]


def read_tum_ground_truth(folder: str | Path) -> dict[str, Poses]:
    """The `<r>.tum` files of `folder` by robot."""
    paths = _robot_files(Path(folder), ".tum")
    return {p.stem: read_tum(p) for p in paths}
