"""A toy raw format, declared as a format module of `mrslam.datasets.formats`
would be: what adding a format takes (one module like this one, plus its
line in `formats.FORMATS`; tests/test_formats.py adds the line).

One text file per robot, `robotK.toy`, each line one record:

    odom <tick> <x> <y> <theta>
    landmark <tick> <id> <range> <bearing>

ticks counting at `protocol.toy_clock_hz` (default 1000), odometry poses in
the robot's odometry frame, observations in the robot's frame."""

from __future__ import annotations

from pathlib import Path, PurePosixPath

import numpy as np

from mrslam.core.se2 import between
from mrslam.core.streams import LandmarkObservations, Odometry, RobotStreams, robot_name
from mrslam.datasets.dataset_entry import DatasetEntry
from mrslam.datasets.formats.declaration import FormatDeclaration, OnError, Sources, entry_error, per_robot, whole
from mrslam.records.errors import FormatError

CLOCK_HZ = 1000
PROTOCOL = {"toy_clock_hz": {"type": "integer", "minimum": 1}}


def check_entry(entry: DatasetEntry) -> None:
    names = sorted(PurePosixPath(f.path).name for f in entry.files)
    if names != [f"{robot_name(k)}.toy" for k in range(1, entry.robots + 1)]:
        raise entry_error(entry, ["files"], f"key 'files': {names}, want robot1.toy..robot{entry.robots}.toy")


def read(entry: DatasetEntry, paths: list[Path], on_error: OnError) -> tuple[dict, dict, Sources]:
    clock = entry.protocol.get("toy_clock_hz", CLOCK_HZ)
    robots = {}
    for path in paths:
        odom, seen = [], []
        for n, line in enumerate(path.read_text().splitlines(), start=1):
            kind, *values = line.split()
            if kind not in ("odom", "landmark") or len(values) != 4:
                raise FormatError(path, f"not a toy record: {line!r}", line=n)
            (odom if kind == "odom" else seen).append([float(v) for v in values])
        o, s = np.array(odom).reshape(-1, 4), np.array(seen).reshape(-1, 4)
        r = path.stem
        robots[r] = RobotStreams(
            name=r,
            odom=Odometry(t=o[:, 0] / clock, pose=between(o[0, 1:], o[:, 1:]), twist=np.full((len(o), 2), np.nan)),
            landmarks=LandmarkObservations(
                t=s[:, 0] / clock, landmark_id=s[:, 1].astype(np.int64), range=s[:, 2], bearing=s[:, 3]
            ),
        )
    meta = {"time_origin": "tick 0", "ground_truth": "none"}
    return robots, meta, per_robot(whole(paths), {p.stem: p for p in paths})


def write_simulation(result, folder: Path) -> list[str]:
    names = []
    for r in result.robot_names():
        run = result.robots[r]
        ticks = lambda t: np.round(t * CLOCK_HZ).astype(np.int64)  # noqa: E731
        lines = [
            f"odom {k} {float(x)!r} {float(y)!r} {float(th)!r}"
            for k, (x, y, th) in zip(ticks(run.odom.t), run.odom.pose, strict=True)
        ]
        lm = run.landmarks
        lines += [
            f"landmark {k} {int(i)} {float(rng)!r} {float(b)!r}"
            for k, i, rng, b in zip(ticks(lm.t), lm.landmark_id, lm.range, lm.bearing, strict=True)
        ]
        (folder / f"{r}.toy").write_text("\n".join(lines) + "\n")
        names.append(f"{r}.toy")
    return names


FORMAT = FormatDeclaration("toy", check_entry, read, protocol=PROTOCOL, write_simulation=write_simulation)
