"""What a raw format declares (`FormatDeclaration`), and what its entry
check and reader share: where a problem lies (the dataset.yaml, with the
line of a key, or the input file a stream came from: `Sources`) and the
seed of the noise a conversion draws."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from mrslam.core.streams import Dataset, RobotStreams
from mrslam.records.errors import ConfigError

from ..dataset_entry import DatasetEntry, yaml_line

if TYPE_CHECKING:
    from ..simulator.simulation import SimulationResult

OnError = Literal["strict", "skip"]

STREAMS = ("odom", "scans", "ground_truth", "landmarks", "detections")


@dataclass(frozen=True)
class Sources:
    """The input file each robot's streams came from, so that an error about
    a stream names that file; `whole` is the input as a whole (the file, or
    the folder of the files)."""

    whole: Path
    files: Mapping[tuple[str, str], Path] = field(default_factory=dict)

    def of(self, robot: str, stream: str) -> Path:
        return self.files.get((robot, stream), self.whole)


# A reader's result: the robots (or a whole `Dataset`, whose metadata comes
# first), the metadata it adds, and the sources of the streams.
ReadResult = tuple[Dataset | dict[str, RobotStreams], dict, Sources]


@dataclass(frozen=True)
class FormatDeclaration:
    """One raw format a dataset.yaml can name (`format: <name>`).

    `check_entry` raises ConfigError (naming the dataset.yaml's line) when
    the entry asks for what the format cannot produce, before any file is
    read; `read` turns the entry's input files into robots, metadata and
    sources (`convert.build` checks and writes them); `protocol` is the JSON
    Schema of the `protocol` keys the format reads (merged into the
    dataset.yaml schema); `write_simulation`, where the simulator writes
    the format, writes a simulation's raw files into a folder and returns
    their names."""

    name: str
    check_entry: Callable[[DatasetEntry], None]
    read: Callable[[DatasetEntry, list[Path], OnError], ReadResult]
    protocol: Mapping[str, Any] = field(default_factory=dict)
    write_simulation: Callable[[SimulationResult, Path], list[str]] | None = None


def whole(paths: list[Path]) -> Path:
    """The input as a whole: the one file, or the folder the files share."""
    return paths[0] if len(paths) == 1 else Path(os.path.commonpath(paths))


def per_robot(whole: Path, files: Mapping[str, Path]) -> Sources:
    """Sources of a format with one input file per robot."""
    return Sources(whole, {(r, s): p for r, p in files.items() for s in STREAMS})


def dataset_yaml(entry: DatasetEntry) -> Path:
    return entry.folder / "dataset.yaml"


def entry_error(entry: DatasetEntry, key_path: list, problem: str) -> ConfigError:
    """A ConfigError naming the dataset.yaml and the line of `key_path`."""
    path = dataset_yaml(entry)
    try:
        line = yaml_line(path.read_text(), key_path)
    except OSError:
        line = None
    return ConfigError(path, problem, line=line)


def counted(n: int, what: str) -> str:
    """'no lines', '1 line', '2 lines'."""
    return f"{'no' if n == 0 else n} {what}{'' if n == 1 else 's'}"


def noise_seed(entry: DatasetEntry, what: str) -> int:
    """The seed of the noise the conversion draws for `what`."""
    if entry.seed is None:
        raise entry_error(
            entry,
            ["format"],
            f"missing key 'seed': the conversion synthesises {what}, and "
            "its noise needs a base seed (see schema/dataset.schema.yaml)",
        )
    return entry.seed
