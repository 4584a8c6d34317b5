"""A digest of the source a workflow stage runs, so that Snakemake re-runs
the stage's jobs when that source changes.

The rules call the package through its command line, and Snakemake's
`code` trigger only sees a rule's own shell text: without this, results
made by an older version of a method or metric would be kept after an
update, silently. Each rule passes its stage's digest as a parameter,
which the `params` trigger compares with the one recorded for the output.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]
SUFFIXES = (".py", ".yaml", ".yml", ".msg")

# what each stage's command imports or reads, as paths in the package
STAGES = {
    "convert": ("datasets",),
    "summary": ("datasets", "reports/conversion_summary.py"),
    "run": ("algorithms", "datasets", "pipelines/run_stage.py"),
    "evaluate": ("datasets", "reports/trajectory_metrics.py", "reports/map_metrics.py",
                 "pipelines/evaluate_stage.py"),
    "report": ("datasets", "reports", "pipelines/evaluate_stage.py", "pipelines/report_stage.py"),
}


def digest(paths, root: Path = PACKAGE) -> str:
    """SHA-256 over the relative names and contents of the source files
    (Python, YAML, ROS message definitions) at `paths` under `root`,
    directories recursively."""
    files = set()
    for rel in paths:
        p = root / rel
        if not p.exists():
            raise FileNotFoundError(f"code digest: {p} does not exist")
        candidates = [p] if p.is_file() else p.rglob("*")
        files |= {f for f in candidates if f.is_file() and f.suffix in SUFFIXES and "__pycache__" not in f.parts}
    h = hashlib.sha256()
    for f in sorted(files):
        h.update(f.relative_to(root).as_posix().encode() + b"\0")
        h.update(f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def stage_digests() -> dict[str, str]:
    return {stage: digest(paths) for stage, paths in STAGES.items()}
