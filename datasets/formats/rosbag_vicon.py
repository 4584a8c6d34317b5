"""ROS 1 bags plus a Vicon CSV (`format: rosbag_vicon`): one bag per robot
and the motion capture's CSV; read by `rosbag_vicon.read_rosbag_vicon`,
written for the simulator by `rosbag_vicon_writer.write_rosbag_vicon`."""

from __future__ import annotations

import json
import re
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING

from mrslam.core.streams import Dataset, robot_name, robot_names
from mrslam.records.errors import ConfigError, FormatError

from ..dataset_entry import DatasetEntry
from .declaration import STREAMS, FormatDeclaration, OnError, Sources, counted, entry_error, whole

if TYPE_CHECKING:
    from ..simulator.simulation import SimulationResult

# the simulator's raw clock starts here: 2015-01-01, the hybrid paper's lab runs
EPOCH = 1_420_070_400.0


_ROBOT_STEM = re.compile(r"robot([1-9][0-9]*)")


def _bag_order(bags: list) -> list:
    """Bags in robot order: by number when all are named robotK.bag (so that
    robot10 follows robot9), else by name."""
    numbers = [_ROBOT_STEM.fullmatch(PurePosixPath(b).stem) for b in bags]
    if all(numbers):
        return [b for _, b in sorted(zip((int(m.group(1)) for m in numbers if m is not None), bags, strict=True))]
    return sorted(bags)


def _check_rosbag_vicon_entry(entry: DatasetEntry) -> None:
    files = [PurePosixPath(f.path) for f in entry.files]
    bags = [f for f in files if f.suffix == ".bag"]
    csvs = [f for f in files if f.suffix == ".csv"]
    other = [f for f in files if f.suffix not in (".bag", ".csv")]
    if other:
        raise entry_error(entry, ["files"], f"key 'files': {other[0]} is neither a .bag nor the Vicon .csv")
    if len(csvs) != 1 or len(bags) != entry.robots:
        raise entry_error(
            entry,
            ["files"],
            f"key 'files': {len(bags)} .bag and {len(csvs)} .csv files; "
            f"robots: {entry.robots} needs {entry.robots} .bag files (one per robot) and one "
            "Vicon .csv",
        )
    stems = [b.stem for b in _bag_order(bags)]
    if all(_ROBOT_STEM.fullmatch(s) for s in stems) and stems != robot_names(len(bags)):
        raise entry_error(
            entry,
            ["files"],
            f"key 'files': bags {', '.join(s + '.bag' for s in stems)}; "
            f"robots: {entry.robots} needs robot1.bag..robot{entry.robots}.bag",
        )


def _rosbag_vicon(entry: DatasetEntry, paths: list[Path], on_error: OnError) -> tuple[Dataset, dict, Sources]:
    from ..rosbag_vicon import read_rosbag_vicon

    bags = {robot_name(k): p for k, p in enumerate(_bag_order([p for p in paths if p.suffix == ".bag"]), start=1)}
    csv = next(p for p in paths if p.suffix == ".csv")
    ds = read_rosbag_vicon(bags, csv, name=entry.name)
    occluded = json.loads(ds.metadata.get("skipped.vicon_occluded", "{}"))
    for r, rs in ds.robots.items():
        if rs.ground_truth is not None and not len(rs.ground_truth):
            raise FormatError(
                csv,
                f"subject {r} has no frame with its markers visible "
                f"({counted(occluded.get(r, 0), 'occluded frame')}): {r} has no ground truth",
            )
    files = {(r, s): (csv if s == "ground_truth" else bag) for r, bag in bags.items() for s in STREAMS}
    return ds, {"ground_truth": "Vicon motion capture (CSV export)"}, Sources(whole(paths), files)


def write_rosbag_vicon_files(result: SimulationResult, folder: Path) -> list[str]:
    from ..rosbag_vicon_writer import write_rosbag_vicon

    rates = {s.ground_truth.rate for s in result.scenario.robots if s.ground_truth is not None}
    if len(rates) > 1:
        raise ConfigError(None, f"{result.scenario.name}: one Vicon CSV needs one ground-truth rate, got {rates}")
    paths = write_rosbag_vicon(folder, result.to_dataset(), epoch=EPOCH, vicon_rate=rates.pop() if rates else None)
    return [p.name for p in paths]


FORMAT = FormatDeclaration(
    "rosbag_vicon", _check_rosbag_vicon_entry, _rosbag_vicon, write_simulation=write_rosbag_vicon_files
)
