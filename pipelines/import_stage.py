"""Stage `run` for a method of kind `external`: an outside SLAM system's
results for one run, imported into the run folder as if a method had run
here (docs/external.md, "Evaluating your own SLAM system").

The folder the method's `path` pattern names for the run is read
(`datasets.external_results`: TUM files, a ROS 2 bag or an MCAP); its
trajectories and map become the run's estimate and maps, and run.json
records the source and the sha256 of every file read instead of timings
(an outside system's run is not timed here: the timing metrics say so).
The label `external` goes with it into every table. A system that cannot
run on a dataset (no laser, say) leaves `not_applicable.txt` in the run's
folder, its first line the reason: the run is then "not applicable", as a
method here that needs what the dataset lacks.
"""

from __future__ import annotations

from pathlib import Path

from mrslam.algorithms.interface import MethodResult
from mrslam.core.streams import Dataset
from mrslam.datasets.external_results import read_external
from mrslam.datasets.registry import sha256_of
from mrslam.pipelines import run_outputs
from mrslam.pipelines.methods import external_spec

LABEL = "external"
NOT_APPLICABLE = "not_applicable.txt"


def import_run(ds: Dataset, method: str, cfg: dict, seed: int, out_dir: Path, results: str = "results") -> dict:
    """Import the results of external method `method` for `seed` on `ds`
    into `out_dir`; FormatError or MissingFileError naming the file on a
    missing or malformed one (nothing is then marked complete)."""
    spec = external_spec(method, cfg)
    folder = spec.folder(dataset=ds.name, seed=seed, realisation=ds.realisation, results=results)
    run_outputs.start(out_dir)
    if (folder / NOT_APPLICABLE).is_file():
        reason = (folder / NOT_APPLICABLE).read_text(encoding="utf-8", errors="replace").strip().splitlines()
        why = (reason[0][:300] if reason else "") or f"{folder / NOT_APPLICABLE} gives no reason"
        return run_outputs.write_not_applicable(out_dir, ds, method, seed, why)
    got = read_external(folder, fmt=spec.format, frame=spec.frame, robots=ds.robot_names(), topics=spec.topics)
    result = MethodResult(
        trajectories=got.trajectories,
        frame=got.frame,
        grid_map=got.grid_map,
        labels=[LABEL],
        notes=[f"imported from {folder} ({got.source})", *got.notes],
    )
    info = {
        "status": "ok",
        "dataset": ds.name,
        "method": method,
        "seed": seed,
        "realisation": ds.realisation,
        "frame": result.frame,
        "frame_origin": None,
        "merges": [],
        "labels": result.labels,
        "notes": result.notes,
        "landmark_origin": {},
        "external": {
            "source": got.source,
            "folder": str(folder),
            "files": [{"path": str(p), "sha256": sha256_of(p)} for p in got.files],
        },
    }
    run_outputs.write_result(out_dir, result, ds, method, seed, info)
    return info
