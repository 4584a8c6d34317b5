"""Write a simulation in the raw format its dataset.yaml names, with the
writer that format's declaration gives (`formats`, `write_simulation`):

    carmen        robotK.log, RADISH style        (carmen_writer.write_carmen)
    mrclam        Barcodes.dat, RobotK_*.dat ...  (mrclam_writer.write_mrclam)
    rosbag_vicon  robotK.bag + vicon.csv          (rosbag_vicon_writer.write_rosbag_vicon)

`generate` is the entry point the pipeline calls: it reads the scenario,
simulates with the dataset's seed and writes the files atomically. The
raw clocks start at a fixed, format-typical epoch (so stamps look like the
real recordings of each kind); every reader shifts them back to t = 0.
"""

from __future__ import annotations

from pathlib import Path

from mrslam.records.atomic import atomic_dir
from mrslam.records.errors import ConfigError

from .. import formats
from .scenario import dataset_scenario
from .simulation import SimulationResult, simulate
from .variation import Variation, vary


def write_raw(
    result: SimulationResult,
    fmt: str | None,
    out_dir: str | Path,
    expect: list[str] | None = None,
    where: Path | None = None,
) -> list[Path]:
    """Write `result` as raw files of format `fmt` into `out_dir`, which is
    replaced atomically. With `expect`, the file names written must be
    exactly those (else ConfigError naming `where`, and nothing changes)."""
    writers = formats.simulator_writers()
    writer = writers.get(fmt) if fmt is not None else None
    if writer is None:
        raise ConfigError(where, f"format: {fmt!r}; the simulator writes {', '.join(writers)}")
    out_dir = Path(out_dir)
    with atomic_dir(out_dir) as tmp:
        names = writer(result, tmp)
        if expect is not None and sorted(names) != sorted(expect):
            raise ConfigError(where, f"files: lists {sorted(expect)}, but the simulation writes {sorted(names)}")
    return [out_dir / n for n in names]


def generate(
    dataset_dir: str | Path, out_dir: str | Path, seed: int | None = None, variation: Variation | None = None
) -> list[Path]:
    """Simulate the scenario of `dataset_dir/dataset.yaml` (with `variation`
    applied) and write its raw files into `out_dir` (replaced atomically;
    nothing partial is left on failure); `seed` overrides the dataset's
    seed. The files written must be exactly those the dataset.yaml lists."""
    dataset_dir = Path(dataset_dir)
    desc, scenario = dataset_scenario(dataset_dir)
    if variation is not None:
        scenario = vary(scenario, variation)
    seed = int(desc.get("seed", 0)) if seed is None else int(seed)
    listed = [str(f.get("path")) for f in desc.get("files") or []]
    return write_raw(
        simulate(scenario, seed), desc.get("format"), out_dir, expect=listed, where=dataset_dir / "dataset.yaml"
    )
