"""A digest of the code a workflow stage runs, so that Snakemake re-runs the
stage's jobs when that code changes, and a digest of each dataset's folder.

The rules call the package through its command line, and Snakemake's
`code` trigger only sees a rule's own shell text: without this, results
made by an older version of a method or metric would be kept after an
update, silently. Each rule passes a digest as a parameter, which the
`params` trigger compares with the one recorded for the output.

A stage's code is found, not listed: the import graph of its entry modules
(`STAGE_ENTRIES`; the walk is `import_graph`, which the layer test and the
architecture page share), plus the data files those modules read
(`DATA_FILES`). A hand-written list misses what a module imports from
another folder, e.g. the converters' use of `core/motion_model.py`.

Dataset folders (`datasets/entries/<name>/`) are data, not code: they are in no
stage digest, so adding or editing one dataset does not re-run the jobs of
the others. The jobs of one dataset pass both digests:

    params: code=CODE["convert"] + dataset_digest(wildcards.dataset)

(as a lambda of the wildcards), where `CODE = stage_digests()`.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

from mrslam.pipelines.import_graph import PACKAGE, PACKAGE_DIRS, ImportGraph

# the dataset entry folders (registry.REGISTRY_DIR), relative to the package root
ENTRIES_DIR = "datasets/entries"
SUFFIXES = (".py", ".yaml", ".yml", ".msg")

# The modules a stage's command (pipelines/cli.py, cmd_<stage>) imports; the
# commands import inside functions, so following cli.py itself would put
# every stage's code into every digest. `*` matches the modules of a folder.
# The run stage reaches every method adapter through the registry's
# import_module calls (algorithms/registry.py), which the walk follows.
STAGE_ENTRIES = {
    # the simulate rule passes the convert digest too
    "convert": (
        "mrslam.datasets.convert",
        "mrslam.datasets.mcap_io",
        "mrslam.datasets.registry",
        "mrslam.datasets.simulator",
    ),
    "summary": ("mrslam.reports.conversion_summary", "mrslam.datasets.mcap_io"),
    "run": ("mrslam.pipelines.run_stage",),
    "evaluate": ("mrslam.pipelines.evaluate_stage",),
    "external_example": ("mrslam.pipelines.external_example",),
    "export": ("mrslam.pipelines.export_stage",),
    "report": ("mrslam.pipelines.report_stage",),
}

# Files a module opens relative to its own `__file__`: they come with the
# module into every stage that imports it. Globs, relative to the package root.
DATA_FILES = {
    "mrslam.records.mcap_types": ("records/msg/**/*.msg",),
    "mrslam.datasets.registry": ("datasets/schema/*.yaml",),
    "mrslam.reports.claims": ("reports/claims.yaml",),
    "mrslam.reports.render": ("reports/templates/*",),
}

DATASET_NAME = re.compile(r"^[a-z][a-z0-9_]{0,39}$")


def _hash(files, root: Path) -> str:
    """SHA-256 over the relative names and contents of `files`."""
    h = hashlib.sha256()
    for f in sorted(set(files)):
        h.update(f.relative_to(root).as_posix().encode() + b"\0")
        h.update(f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def digest(paths, root: Path = PACKAGE) -> str:
    """SHA-256 over the relative names and contents of the files at `paths`
    under `root`; directories recursively, their source files only (Python,
    YAML, ROS message definitions)."""
    files = set()
    for rel in paths:
        p = root / rel
        if not p.exists():
            raise FileNotFoundError(f"code digest: {p} does not exist")
        if p.is_file():
            files.add(p)
        else:
            files |= {f for f in p.rglob("*") if f.is_file() and f.suffix in SUFFIXES and "__pycache__" not in f.parts}
    return _hash(files, root)


def _entry_modules(stage: str, graph: ImportGraph) -> list[str]:
    if stage not in STAGE_ENTRIES:
        raise KeyError(f"code digest: no stage {stage!r} (stages: {', '.join(STAGE_ENTRIES)})")
    modules = []
    for entry in STAGE_ENTRIES[stage]:
        found = graph.expand(entry)
        missing = [m for m in found if graph.file(m) is None]
        if not found or missing:
            where = PACKAGE_DIRS.get(".".join(entry.split(".")[:2]), "?")
            raise ModuleNotFoundError(
                f"code digest: stage {stage!r}: entry module {(missing or [entry])[0]} "
                f"not found under {graph.root / where}"
            )
        modules += found
    return modules


def stage_modules(stage: str, root: Path = PACKAGE, graph: ImportGraph | None = None) -> set[str]:
    """The in-package modules stage `stage` runs."""
    graph = graph or ImportGraph(root)
    return graph.closure(_entry_modules(stage, graph))


def stage_files(stage: str, root: Path = PACKAGE, graph: ImportGraph | None = None) -> list[Path]:
    """The source and data files of stage `stage`, sorted."""
    graph = graph or ImportGraph(root)
    modules = stage_modules(stage, root, graph)
    files = set()
    for m in modules:
        path = graph.file(m)
        assert path is not None  # the closure holds in-package modules only
        files.add(path)
    for module in sorted(modules & DATA_FILES.keys()):
        for pattern in DATA_FILES[module]:
            matched = [p for p in graph.root.glob(pattern) if p.is_file() and "__pycache__" not in p.parts]
            if not matched:
                raise FileNotFoundError(f"code digest: no file {graph.root / pattern}, which {module} reads")
            files |= set(matched)
    return sorted(files)


def stage_digests(root: Path = PACKAGE) -> dict[str, str]:
    """Each stage's code digest: its files' names and contents."""
    root = Path(root)
    graph = ImportGraph(root)
    return {stage: _hash(stage_files(stage, root, graph), root) for stage in STAGE_ENTRIES}


def dataset_digest(name: str, root: Path = PACKAGE) -> str:
    """The digest of dataset `name`'s folder `datasets/entries/<name>/`: all its
    files, recursively, names and contents."""
    root = Path(root)
    folder = root / ENTRIES_DIR / name
    if not DATASET_NAME.match(name) or not (folder / "dataset.yaml").is_file():
        raise FileNotFoundError(f"code digest: no dataset {name!r} (no {folder / 'dataset.yaml'})")
    return _hash((f for f in folder.rglob("*") if f.is_file() and "__pycache__" not in f.parts), root)
