"""The architecture as the code holds it: the packages and the layers they
form (`LAYERS`: what each may import), the rule that only the method
registry imports method adapters, the workflow's stages and their entry
modules (`code_digest.STAGE_ENTRIES`), and the plug-in points. The layer
test checks the code against it (tests/test_import_layers.py) and
`render` writes docs/architecture.md from it, which a test keeps current:

    make docs                                                  # rewrite the page
    .venv/bin/python -m mrslam.pipelines.architecture --check  # exit 1 if stale
"""

from __future__ import annotations

import argparse
import ast
import sys
from dataclasses import dataclass
from pathlib import Path

from mrslam.pipelines.code_digest import STAGE_ENTRIES
from mrslam.pipelines.import_graph import PACKAGE, ImportGraph, cycles

PAGE = PACKAGE / "docs" / "architecture.md"


@dataclass(frozen=True)
class Layer:
    package: str  # the folder, and mrslam.<package>
    holds: str
    may_import: tuple[str, ...]


LAYERS = (
    Layer(
        "core",
        "what every package shares and nothing else: the typed streams and robot naming, SE(2), the odometry "
        "motion model, the 2-D pose graph",
        (),
    ),
    Layer(
        "records",
        "the records every stage reads and writes: the errors they raise (`errors.py`, e.g. the `ConfigError` the "
        "workflow reports), whole-or-nothing outputs (`atomic.py`), the run record, the MCAP container and the "
        "project's message types (`msg/`), the files of a run's estimate and of an evaluation's alignment",
        ("core",),
    ),
    Layer(
        "datasets",
        "format adapters (readers and writers; `formats/` holds one declaration per format), the exports for "
        "outside systems and the readers of their results, the canonical dataset MCAP file (`mcap_io.py`), the "
        "registry and its schema, the simulator and its world generator; `entries/` holds the dataset entries, "
        "data rather than code",
        ("core", "records"),
    ),
    Layer(
        "algorithms",
        "pure algorithm code, no file I/O: the engines (one package each) and, in each package that is a method, "
        "its adapter `method.py`; `registry.py` lists the adapters' declarations",
        ("core",),
    ),
    Layer(
        "evaluation",
        "the evaluate stage: the metric registry, the metric functions over trajectories and maps, the "
        "evaluator's view of a run and the statistics over seeds",
        ("core", "records", "datasets", "algorithms"),
    ),
    Layer(
        "reports",
        "the claims and their verdicts, the aggregate over runs, tables, figures, the Markdown and HTML report "
        "and the diff against the baseline",
        ("core", "records", "datasets", "algorithms", "evaluation"),
    ),
    Layer(
        "pipelines",
        "the workflow's stages (`*.smk` and their `*_stage.py`), the catalogue of methods and the configurations "
        "with their schema and checks, the command-line entry points, the chunk runner, the progress lines, the "
        "import walk behind the code digests and this page",
        ("core", "records", "datasets", "algorithms", "evaluation", "reports"),
    ),
)

# Small modules with names that explain themselves: none longer than this
# (tests/test_import_layers.py counts every Python file of the repository)
MAX_MODULE_LINES = 700

# A method adapter: algorithms/<package>/method.py (interface.MethodDeclaration)
ADAPTER = "method"
REGISTRY = "mrslam.algorithms.registry"

# Where a new thing plugs in: (what, the file, the place in it, what it takes)
PLUG_INS = (
    ("a raw format", "datasets/formats/__init__.py", "`FORMATS`", "one module declaring `FORMAT`, one line"),
    (
        "a method",
        "algorithms/registry.py",
        "`METHODS`",
        "one adapter `<package>/method.py` declaring `METHOD`, one line",
    ),
    ("a configured method", "pipelines/methods.yaml", "", "one entry: the declared method and its params"),
    ("a dataset", "datasets/entries/", "", "one folder with its `dataset.yaml`, no code"),
    ("a metric", "evaluation/metric_registry.py", "", "its declaration there and its function"),
    ("a claim", "reports/claims.yaml", "", "one entry: the quote, the measure, the decision rule"),
)


def package_of(module: str) -> str:
    return module.split(".")[1]


def is_adapter(module: str) -> bool:
    parts = module.split(".")
    return len(parts) == 4 and parts[1] == "algorithms" and parts[3] == ADAPTER


def violations(graph: dict[str, set[str]]) -> list[str]:
    """Every import the architecture forbids, as 'a -> b (why)': one across
    the layers upwards or sideways, one of a method adapter by anything but
    the registry, and every circle of imports."""
    allowed = {layer.package: set(layer.may_import) | {layer.package} for layer in LAYERS}
    wrong = []
    for a, targets in sorted(graph.items()):
        for b in sorted(targets):
            if package_of(b) not in allowed[package_of(a)]:
                wrong.append(f"{a} -> {b} ({package_of(a)} may not import {package_of(b)})")
            elif is_adapter(b) and a != REGISTRY:
                wrong.append(f"{a} -> {b} (only {REGISTRY} imports a method adapter)")
    wrong += [f"circle: {' -> '.join(c)}" for c in cycles(graph)]
    return wrong


def _summary(path: Path) -> str:
    """The first sentence of a module's docstring (not cut inside brackets)."""
    doc = " ".join((ast.get_docstring(ast.parse(path.read_text())) or "").split("\n\n")[0].split())
    depth = 0
    for i, c in enumerate(doc):
        depth += (c in "([") - (c in ")]")
        if depth == 0 and c in ".:" and (i + 1 == len(doc) or doc[i + 1] == " "):
            return doc[:i]
    return doc


def render(graph: ImportGraph | None = None) -> str:
    """docs/architecture.md, from the code."""
    graph = graph or ImportGraph()
    mods = graph.modules()
    out = [
        "# Architecture",
        "",
        "Written by `make docs` from the code (`pipelines/architecture.py`); "
        "tests/test_import_layers.py fails when the code breaks a rule below, tests/test_architecture_page.py "
        "when this page is stale.",
        "",
        "## Packages and their layers",
        "",
        "Each folder is installed as `mrslam.<folder>`, so project code imports `mrslam.datasets`, never "
        "`datasets`, and cannot pick up the PyPI package of that name. Imports point one way only, down this "
        "table: a package imports only those its row names. Every "
        "import counts, also one inside a function or under `if TYPE_CHECKING:`, and no modules import each "
        f"other in a circle. No module is longer than {MAX_MODULE_LINES} lines.",
        "",
        "| package | what it holds | may import |",
        "| --- | --- | --- |",
    ]
    for layer in LAYERS:
        may = ", ".join(f"`{p}`" for p in layer.may_import) or "nothing"
        out.append(f"| `{layer.package}/` | {layer.holds} | {may} |")
    out += ["", "## Subpackages", "", "| subpackage | what it is |", "| --- | --- |"]
    for m in mods:
        path = graph.file(m)
        assert path is not None
        if m.count(".") == 2 and path.name == "__init__.py":
            out.append(f"| `{path.parent.relative_to(graph.root).as_posix()}/` | {_summary(path)} |")
    adapters = [m for m in mods if is_adapter(m)]
    out += [
        "",
        "## Method adapters",
        "",
        "A method is an adapter module `algorithms/<package>/method.py` that declares `METHOD` "
        "(`algorithms/interface.py`, `MethodDeclaration`): its name, its strict parameters and its `run`. "
        f"Only `{REGISTRY}` imports adapters, so an engine never depends on a method built on it. The adapters:",
        "",
        *[f"- `{m.removeprefix('mrslam.').replace('.', '/')}.py`" for m in adapters],
        "",
        "## Stages and their entry modules",
        "",
        "A stage's code digest (`pipelines/code_digest.py`) covers its entry modules and everything they import; "
        "a job re-runs when its stage's code changes.",
        "",
        "| stage | entry modules |",
        "| --- | --- |",
    ]
    for stage, entries in STAGE_ENTRIES.items():
        out.append(f"| {stage} | {', '.join(f'`{e}`' for e in entries)} |")
    out += ["", "## Plug-in points", "", "| to add | where | what it takes |", "| --- | --- | --- |"]
    out += [f"| {what} | `{path}` {place} | {takes} |".replace("  |", " |") for what, path, place, takes in PLUG_INS]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mrslam.pipelines.architecture", description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help=f"exit 1 if {PAGE.name} is not what the code says")
    args = p.parse_args(argv)
    text = render()
    if args.check:
        current = PAGE.read_text() if PAGE.is_file() else ""
        if current != text:
            sys.exit(f"{PAGE}: stale; rewrite it with make docs")
        return 0
    PAGE.parent.mkdir(exist_ok=True)
    PAGE.write_text(text)
    print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
