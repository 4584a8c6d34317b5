"""The MRCLAM format (`format: mrclam`): the UTIAS MRCLAM folder layout;
read by `mrclam.read_mrclam`, written for the simulator by
`mrclam_writer.write_mrclam`."""

from __future__ import annotations

from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING

import numpy as np

from mrslam.core.streams import Dataset, Odometry, RobotStreams, robot_name
from mrslam.records.errors import ConfigError, FormatError

from ..dataset_entry import DatasetEntry
from .declaration import FormatDeclaration, OnError, Sources, entry_error

if TYPE_CHECKING:
    from ..simulator.simulation import SimulationResult

# the simulator's raw clock starts here: 2009-07-23, the UTIAS MRCLAM recordings
EPOCH = 1_248_307_200.0


def _check_mrclam_entry(entry: DatasetEntry) -> None:
    from ..mrclam import BARCODES_FILE, LANDMARKS_FILE, ROBOT_FILE_KINDS, robot_file_kinds

    files = [PurePosixPath(f.path) for f in entry.files]
    if len({f.parent for f in files}) != 1:
        raise entry_error(entry, ["files"], "key 'files': MRCLAM files must share one folder")
    names = [f.name for f in files]
    for need in (BARCODES_FILE, LANDMARKS_FILE):
        if need not in names:
            raise entry_error(entry, ["files"], f"key 'files': {need} is not listed (a MRCLAM folder has one)")
    kinds = robot_file_kinds(names)
    if sorted(kinds) != list(range(1, entry.robots + 1)):
        listed = ", ".join(f"Robot{k}" for k in sorted(kinds)) or "none"
        raise entry_error(
            entry,
            ["robots"],
            f"key 'robots': {entry.robots}, but the files listed are those "
            f"of {listed} (robots: K needs the files of Robot1..RobotK)",
        )
    for k in sorted(kinds):
        missing = [kind for kind in ROBOT_FILE_KINDS if kind not in kinds[k]]
        if missing:
            raise entry_error(
                entry,
                ["files"],
                f"key 'files': Robot{k}_{missing[0]}.dat is not listed "
                f"(every robot has {', '.join(ROBOT_FILE_KINDS)} files)",
            )


def _mrclam(entry: DatasetEntry, paths: list[Path], on_error: OnError) -> tuple[Dataset, dict, Sources]:
    from ..mrclam import BARCODES_FILE, LANDMARKS_FILE, read_mrclam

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
        raise entry_error(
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


def _forward_twist(odom: Odometry) -> Odometry:
    """MRCLAM holds the command of record k from t_k to t_{k+1}; our twist
    at k is the motion over (t_{k-1}, t_k], so it moves one record back."""
    twist = np.zeros_like(odom.twist)
    twist[:-1] = odom.twist[1:]
    return Odometry(t=odom.t, pose=odom.pose, twist=twist)


def write_mrclam_files(result: SimulationResult, folder: Path) -> list[str]:
    from ..mrclam_writer import write_mrclam

    ds = result.to_dataset()
    clash = sorted(
        set(ds.landmark_map.landmark_id.tolist()) & {rs.index for rs in ds.robots.values()}
        if ds.landmark_map is not None
        else set()
    )
    if clash:
        raise ConfigError(
            None,
            f"{result.scenario.name}: landmark ids {clash} are also robot numbers; "
            "MRCLAM gives robots and landmarks one subject numbering",
        )
    robots = {
        r: RobotStreams(
            name=r,
            odom=_forward_twist(rs.odom),
            ground_truth=rs.ground_truth,
            landmarks=rs.landmarks,
            detections=rs.detections,
        )
        for r, rs in ds.robots.items()
    }
    write_mrclam(folder, Dataset(name=ds.name, robots=robots, landmark_map=ds.landmark_map), time_origin_unix=EPOCH)
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


FORMAT = FormatDeclaration("mrclam", _check_mrclam_entry, _mrclam, write_simulation=write_mrclam_files)
