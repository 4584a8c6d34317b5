"""The worked example of an external method (docs/external.md, "Evaluating your own
SLAM system"): a run of this repository's written in the shapes an outside
system leaves, for the workflow to import and evaluate as it would an
outside system's. The metrics of the import must equal the run's own: the
CI configuration shows both, and tests/test_external_example.py checks it.

    ros2  a rosbag2 folder with /tf (map -> <r>/odom -> <r>/base_link) and
          the map, as slam_toolbox publishes them (`external_writer`)
    tum   a TUM file per robot

A run that was not applicable leaves `not_applicable.txt` with its reason,
as an outside system may (`import_stage`).
"""

from __future__ import annotations

from pathlib import Path

from mrslam.core.streams import GridMap, Poses
from mrslam.datasets.external_writer import write_slam_toolbox_bag, write_tum_folder
from mrslam.datasets.mcap_io import read_dataset
from mrslam.pipelines.import_stage import NOT_APPLICABLE
from mrslam.records.atomic import atomic_dir
from mrslam.records.errors import ConfigError
from mrslam.records.estimates import read_trajectories
from mrslam.records.run_record import read_maps, read_run_info

FORMATS = ("ros2", "tum")


def write_example(mcap: Path, run_dir: Path, out: Path, fmt: str) -> Path:
    """The run in `run_dir` (on the dataset `mcap`) written to the folder
    `out` in format `fmt`, atomically (the folder appears whole or not)."""
    if fmt not in FORMATS:
        raise ConfigError("--format", f"{fmt!r}: the worked example writes {' or '.join(FORMATS)}")
    info = read_run_info(run_dir / "run.json")
    if info["status"] != "ok":
        with atomic_dir(out) as tmp:
            (tmp / NOT_APPLICABLE).write_text(info.get("reason", "") + "\n", encoding="utf-8")
        return out
    trajectories, _ = read_trajectories(run_dir / "estimate.mcap")
    grid, _, _ = read_maps(run_dir / "maps.npz")
    with atomic_dir(out) as tmp:
        if fmt == "tum":
            write_tum_folder(tmp, trajectories)
        else:
            ds = read_dataset(mcap)
            odometry = {r: Poses(t=ds.robots[r].odom.t, pose=ds.robots[r].odom.pose) for r in trajectories}
            per_robot = info.get("frame") != "common"
            maps: dict[str, GridMap] | GridMap | None = grid
            if per_robot:  # a per-robot run has a map only when it has one robot
                maps = {r: grid for r in trajectories} if grid is not None and len(trajectories) == 1 else None
            write_slam_toolbox_bag(
                tmp / "bag",
                trajectories=trajectories,
                odometry=odometry,
                maps=maps,
                frame="per_robot" if per_robot else "common",
            )
    return out
