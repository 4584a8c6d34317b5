"""Command `export`: dataset realisations in the formats outside SLAM systems read.

    mrslam export --mcap MCAP [MCAP ...] --out DIR [--formats ros2,carmen,tum]

Each canonical MCAP (one dataset realisation) goes to
DIR/<dataset>/r<realisation>/, one folder per format:

    ros2/    a rosbag2 folder (metadata.yaml, MCAP storage) to `ros2 bag play`
             (without --clock: the bag has its own):
             per robot /<r>/scan, /<r>/odom (and its detections and landmark
             observations), /tf, /tf_static, /clock (datasets/ros2_bag.py,
             which also gives the slam_toolbox and Cartographer settings)
    carmen/  <r>.log per robot: ODOM and FLASER lines, as CARMEN and
             GMapping's gfs tools read them (datasets/carmen_export.py)
    tum/     <r>.tum per robot with ground truth, in the world frame: what
             evo compares a SLAM system's trajectory with

Neither the bag nor the logs hold ground truth; all three share one time
axis, seconds since the dataset's time origin. Each format folder is
replaced whole (written aside, then renamed): a failed export leaves no
partial folder and keeps what was there. Every MCAP is checked to exist
before anything is written.
"""

from __future__ import annotations

import argparse
import logging
import time
from collections.abc import Callable
from pathlib import Path

from mrslam.core.streams import Dataset
from mrslam.records.atomic import atomic_dir
from mrslam.records.errors import ConfigError, DataError, MissingFileError

log = logging.getLogger(__name__)

FORMATS = ("ros2", "carmen", "tum")


def _ros2(folder: Path, ds: Dataset, label: str) -> str:
    from mrslam.datasets.ros2_bag import write_ros2_bag

    written = 0

    def progress(done: int, total: int) -> None:
        nonlocal written
        written = done
        if done < total:
            log.info("%s: ros2: %d of %d messages", label, done, total)

    write_ros2_bag(folder, ds, progress=progress)
    return f"{written} messages"


def _carmen(folder: Path, ds: Dataset, label: str) -> str:
    from mrslam.datasets.carmen_export import write_carmen_logs

    with atomic_dir(folder) as tmp:
        paths = write_carmen_logs(tmp, ds)
    lines = sum(len(rs.odom) + (len(rs.scans) if rs.scans is not None else 0) for rs in ds.robots.values())
    left_out = any(rs.detections is not None or rs.landmarks is not None for rs in ds.robots.values())
    note = " (no CARMEN record for the detections and landmark observations)" if left_out else ""
    return f"{len(paths)} logs, {lines} ODOM and FLASER lines{note}"


def _tum(folder: Path, ds: Dataset, label: str) -> str:
    from mrslam.datasets.carmen_export import write_tum_ground_truth

    with_truth = [rs for rs in ds.robots.values() if rs.ground_truth is not None and len(rs.ground_truth)]
    if not with_truth:
        return "not written: no robot has ground truth"
    with atomic_dir(folder) as tmp:
        paths = write_tum_ground_truth(tmp, ds)
    return f"{len(paths)} files, {sum(len(rs.ground_truth) for rs in with_truth if rs.ground_truth)} poses"


WRITERS: dict[str, Callable[[Path, Dataset, str], str]] = {"ros2": _ros2, "carmen": _carmen, "tum": _tum}


def parse_formats(text: str) -> list[str]:
    """The formats of --formats (comma-separated, each once), in the order given."""
    names = [f.strip() for f in text.split(",") if f.strip()]
    unknown = [f for f in names if f not in FORMATS]
    if unknown or not names:
        raise ConfigError("--formats", f"{text!r}: choose from {', '.join(FORMATS)} (comma-separated)")
    return list(dict.fromkeys(names))


def _made_parents(dest: Path) -> list[Path]:
    """The folders of `dest` and above that do not exist yet (deepest first)."""
    missing = []
    for p in (dest, *dest.parents):
        if p.exists():
            break
        missing.append(p)
    return missing


def export_one(mcap: Path, out: Path, formats: list[str], ds: Dataset | None = None) -> Path:
    """Export the realisation in `mcap` (or `ds`, read from it) under
    `out`; its folder, out/<dataset>/r<realisation>."""
    from mrslam.datasets.mcap_io import read_dataset

    if ds is None:
        ds = read_dataset(mcap)
    dest = out / ds.name / f"r{ds.realisation}"
    label = f"{ds.name} r{ds.realisation}"
    created = _made_parents(dest)
    try:
        for fmt in formats:
            t1 = time.perf_counter()
            try:
                what = WRITERS[fmt](dest / fmt, ds, label)
            except DataError as exc:
                raise DataError(mcap, f"{fmt} export: {exc}") from None
            log.info("%s: %s: %s in %.1f s (%s)", label, fmt, what, time.perf_counter() - t1, dest / fmt)
    except BaseException:
        # folders made for this export and left empty by the failure go too
        for p in created:
            if p.is_dir() and not any(p.iterdir()):
                p.rmdir()
        raise
    return dest


def cmd_export(args) -> None:
    """`mrslam export` (see the module docstring); DataError on a bad option or input."""
    from mrslam.datasets.mcap_io import read_dataset

    formats = parse_formats(args.formats)
    mcaps = [Path(m) for m in args.mcap]
    for m in mcaps:
        if not m.is_file():
            raise MissingFileError(m, "no such MCAP file")
    same = [m for k, m in enumerate(mcaps) if m.resolve() in {p.resolve() for p in mcaps[:k]}]
    if same:
        raise ConfigError("--mcap", f"{same[0]} is given twice")
    out = Path(args.out)
    done: dict[Path, Path] = {}
    for k, mcap in enumerate(mcaps, start=1):
        log.info("export %d of %d: reading %s", k, len(mcaps), mcap)
        t0 = time.perf_counter()
        ds = read_dataset(mcap)
        log.info(
            "%s r%d: %d robots read in %.1f s; writing %s",
            ds.name,
            ds.realisation,
            len(ds.robots),
            time.perf_counter() - t0,
            ", ".join(formats),
        )
        dest = out / ds.name / f"r{ds.realisation}"
        if dest in done:
            raise ConfigError(
                "--mcap", f"{done[dest]} and {mcap} are both {ds.name} realisation {ds.realisation} (same output)"
            )
        done[dest] = mcap
        export_one(mcap, out, formats, ds=ds)
    log.info("exported %d realisation(s) to %s", len(mcaps), out)


def add_parser(sub) -> argparse.ArgumentParser:
    """The `export` subcommand on `sub` (argparse subparsers), calling cmd_export."""
    p = sub.add_parser(
        "export",
        help="write dataset realisations as a ROS 2 bag, CARMEN logs and TUM ground truth",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--mcap", nargs="+", required=True, help="canonical MCAP files, one dataset realisation each")
    p.add_argument("--out", required=True, help="writes <out>/<dataset>/r<realisation>/<format>/")
    p.add_argument(
        "--formats",
        default=",".join(FORMATS),
        help="comma-separated, of: ros2 (rosbag2 folder, no ground truth), carmen (<r>.log per robot: "
        "ODOM, FLASER), tum (<r>.tum ground truth per robot); default: all three",
    )
    p.set_defaults(func=cmd_export)
    return p
