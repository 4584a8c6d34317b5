"""What an outside SLAM system produced for one realisation and seed, read
into trajectories per robot and a map, so that it is evaluated as the
project's own methods are (docs/external.md, "Evaluating your own SLAM system").
Pure reading; `external_writer` writes the same shapes.

Formats (`fmt`; "auto" decides from the folder, `source` says what it found):

"tum": `<robot>.tum` or `<robot>.txt` per robot (`tum.read_tum`; no map).
    A .tum file, or a .txt named after one of `robots` or like robot<K>,
    is a trajectory file, and one for a robot not in `robots` an error (a
    misnamed file must not be lost silently); other files are ignored.
"ros2": a rosbag2 directory (metadata.yaml, .mcap or .db3 storage): the
    folder itself or its one subfolder holding one (what `ros2 bag record`
    makes); or one .mcap file with ROS 2 schemas (the folder's only one, or
    `folder` itself). Read with rosbags' AnyReader. Per robot the first
    source with a message wins, and `notes` says which:
      1. nav_msgs/msg/Path on `path` (/<r>/path): the LAST message, as SLAM
         systems republish their whole, corrected path;
      2. geometry_msgs/msg/PoseStamped, or PoseWithCovarianceStamped (what
         slam_toolbox and AMCL publish), on `pose` (/<r>/pose);
      3. TF: `map_frame -> odom_frame` (dynamic on `tf`, as slam_toolbox
         publishes it, or on `tf_static`) over `odom_frame -> base_frame`.
    The map is the last nav_msgs/msg/OccupancyGrid on `map`.

Names: frame "common" means map frame `map` and topic /map, "per_robot"
`<r>/map` and /<r>/map; odom and base frames are `<r>/odom`, `<r>/base_link`.
`topics` overrides any key of DEFAULT_TOPICS or FRAME_TOPICS ("{robot}"
stands for the name); frame ids compare without a leading "/". Paths',
poses' and maps' frame_id must be the map frame: a path in the odom frame
is odometry, not the estimate. A per_robot result of several robots gets
no map (the maps share no frame; the map metrics take one), of one robot
that robot's map.

Times are header stamps in seconds: a system that played the canonical
MCAP with use_sim_time stamps its output on the dataset's time axis. Path
and pose streams must increase in time; an exact repeat (stamp and pose)
is dropped, counted in a note, a repeat with another pose is an error. TF
is a buffer indexed by time, not a stream: sorted by stamp, exact repeats
dropped (slam_toolbox republishes map -> odom under one stamp until its
next scan), conflicting ones an error.

TF rule: the estimate is map -> odom composed with odom -> base_link, at
each map -> odom stamp t, i.e. where the system published a correction
(slam_toolbox, Cartographer and GMapping stamp map -> odom with the scan
that produced it), so that it is evaluated at its own updates, as a method
here is; odom -> base_link at t is tf2's lookupTransform: the one stamped
t, else linear between the stamps around t (x, y, and yaw along the
shorter arc: tf2's slerp for a rotation about z). A map -> odom stamp
outside the odometry's span is dropped (tf2 would not extrapolate;
counted in a note). A static map -> odom holds at every time: the poses
are then at every odom -> base_link stamp.

Poses are planar: x, y and the quaternion's yaw (roll, pitch, z dropped);
a quaternion whose norm is off 1 by more than QUAT_TOLERANCE is not a
rotation. Map cells as map_server's map_saver (trinary, thresholds 0.65
and 0.25): OCCUPIED_MIN..100 occupied (1), 0..FREE_MAX free (0), anything
else unknown (-1); the origin must be unrotated (GridMap has no rotation).
A robot with no source at all is left out with a note, as a method that
lost a robot; no trajectory for any robot is an error. Every error is one
FormatError or MissingFileError line naming the file and the topic,
message or line.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from mrslam.core.streams import GridMap, Poses
from mrslam.records.errors import ConfigError, FormatError, MissingFileError

from .external_bag import bag_location, read_bag, visible
from .tum import read_tum

FRAMES = ("common", "per_robot")
FORMATS = ("auto", "tum", "ros2")
TUM_SUFFIXES = (".tum", ".txt")
_ROBOT_LIKE = re.compile(r"robot[1-9][0-9]*")
DEFAULT_TOPICS = {
    "path": "/{robot}/path",
    "pose": "/{robot}/pose",
    "tf": "/tf",
    "tf_static": "/tf_static",
    "odom_frame": "{robot}/odom",
    "base_frame": "{robot}/base_link",
}
FRAME_TOPICS = {
    "common": {"map": "/map", "map_frame": "map"},
    "per_robot": {"map": "/{robot}/map", "map_frame": "{robot}/map"},
}


@dataclass(frozen=True)
class ExternalResult:
    """Trajectories per robot (robots without one left out), their frame
    ("common" or "per_robot", as MethodResult.frame), the map (module
    docstring: when there is one), every file read, what was read ("tum",
    "ros2 bag (mcap)", "ros2 bag (sqlite3)", "mcap"), and notes on what was
    chosen, dropped or left out."""

    trajectories: dict[str, Poses]
    frame: str
    grid_map: GridMap | None = None
    files: list[Path] = field(default_factory=list)
    source: str = ""
    notes: list[str] = field(default_factory=list)


def read_external(
    folder: str | Path,
    *,
    fmt: str = "auto",
    frame: str,
    robots: Sequence[str],
    topics: Mapping[str, str] | None = None,
) -> ExternalResult:
    """One run's results in `folder` (module docstring). `frame`, "common"
    or "per_robot", is the caller's: whether the system put all robots in
    one frame (the files cannot tell)."""
    folder, robots = Path(folder), list(robots)
    if frame not in FRAMES or fmt not in FORMATS:
        raise ConfigError(folder, f"frame {frame!r}, fmt {fmt!r}: want frame in {FRAMES}, fmt in {FORMATS}")
    if not robots or len(set(robots)) != len(robots):
        raise ConfigError(folder, f"robots {robots}: want one or more distinct names")
    names = _names(folder, frame, robots, topics or {})
    if not folder.exists():
        raise MissingFileError(folder, "no such results folder or file")
    tum = _tum_files(folder, robots) if folder.is_dir() and fmt != "ros2" else {}
    bag = bag_location(folder) if fmt != "tum" else None
    looked = ", ".join(f"{r}{s}" for r in robots for s in TUM_SUFFIXES)
    if tum and bag is not None:
        raise FormatError(folder, f"both TUM files ({', '.join(tum)}) and a bag ({bag.name}): which is it?")
    if tum or fmt == "tum":
        if not tum:
            raise MissingFileError(folder, f"no TUM trajectory files: looked for {looked}")
        notes = [f"{r}: no {r}.tum or {r}.txt: left out" for r in robots if r not in tum]
        return ExternalResult({r: read_tum(p) for r, p in tum.items()}, frame, None, list(tum.values()), "tum", notes)
    if bag is None:
        also = f"{looked}, " if fmt == "auto" else ""
        bags = "metadata.yaml (a rosbag2 directory), a subfolder holding one, or one *.mcap file"
        raise MissingFileError(folder, f"no results: looked for {also}{bags}")
    trajectories, grid, files, source, notes = read_bag(bag, frame, robots, names)
    return ExternalResult(trajectories, frame, grid, files, source, notes)


def _names(folder: Path, frame: str, robots: list[str], topics: Mapping[str, str]) -> dict[str, dict[str, str]]:
    """Topic and frame names per robot, "{robot}" filled in."""
    table = DEFAULT_TOPICS | FRAME_TOPICS[frame]
    if unknown := sorted(set(topics) - set(table)):
        raise ConfigError(folder, f"topics: unknown keys {unknown}; known: {', '.join(sorted(table))}")
    try:
        out = {r: {k: v.format(robot=r) for k, v in (table | dict(topics)).items()} for r in robots}
    except (AttributeError, KeyError, IndexError, ValueError) as exc:
        raise ConfigError(folder, f"topics: want names as text with no placeholder but {{robot}} ({exc})") from None
    for n in out.values():
        n.update({k: n[k].lstrip("/") for k in ("map_frame", "odom_frame", "base_frame")})
    return out


def _tum_files(folder: Path, robots: list[str]) -> dict[str, Path]:
    """Robot -> its trajectory file, in the order of `robots`."""
    found: dict[str, Path] = {}
    for p in visible(folder):
        if not p.is_file() or p.suffix not in TUM_SUFFIXES:
            continue
        if p.suffix == ".txt" and p.stem not in robots and not _ROBOT_LIKE.fullmatch(p.stem):
            continue  # a README.txt, a log: not a trajectory
        if p.stem not in robots:
            raise FormatError(p, f"a trajectory file for {p.stem!r}, which is not one of the robots {robots}")
        if p.stem in found:
            raise FormatError(folder, f"both {found[p.stem].name} and {p.name}: one trajectory file per robot")
        found[p.stem] = p
    return {r: found[r] for r in robots if r in found}
