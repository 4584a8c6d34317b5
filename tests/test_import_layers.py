"""The packages form layers, only the method registry imports method
adapters, and no modules import each other in a circle (the rules:
`pipelines/architecture.py`, docs/architecture.md). The walk is the one the
code digests use (`pipelines/import_graph.py`): every import statement
counts, also those inside functions or under `if TYPE_CHECKING:`, and a call
of importlib.import_module with a literal name (the format and method
declarations)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from mrslam.pipelines.architecture import LAYERS, MAX_MODULE_LINES, REGISTRY, package_of, violations
from mrslam.pipelines.import_graph import PACKAGE_DIRS, ImportGraph, cycles

REPO = Path(__file__).resolve().parents[1]
GRAPH = ImportGraph(REPO).graph()


def test_the_walk_finds_imports_of_every_kind(tmp_path):
    files = {
        "core/__init__.py": "",
        "core/a.py": "from . import b\n",
        "core/b.py": "def f():\n    from .c import x\n",
        "core/c.py": "import mrslam.core.a\nx = 1\n",
        "core/d.py": "from importlib import import_module\nM = import_module('mrslam.core.e')\n",
        "core/e.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import mrslam.core.d\n",
    }
    for path, text in files.items():
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text(text)
    graph = ImportGraph(tmp_path).graph()
    assert graph["mrslam.core.a"] == {"mrslam.core.b"}  # the module imported, not the package around it
    assert graph["mrslam.core.b"] == {"mrslam.core.c"}
    assert graph["mrslam.core.d"] == {"mrslam.core.e"}
    assert cycles(graph) == [["mrslam.core.a", "mrslam.core.b", "mrslam.core.c"], ["mrslam.core.d", "mrslam.core.e"]]


def test_no_module_imports_itself_through_others():
    assert cycles(GRAPH) == []


@pytest.mark.parametrize("package", [layer.package for layer in LAYERS])
def test_packages_import_only_the_layers_below(package):
    assert [v for v in violations(GRAPH) if v.startswith(f"mrslam.{package}.") and "may not import" in v] == []


def test_only_the_registry_imports_method_adapters():
    assert [v for v in violations(GRAPH) if "method adapter" in v] == []
    adapters = {b for targets in GRAPH.values() for b in targets if b.endswith(".method")}
    assert len(adapters) == 6 and all(REGISTRY in {a for a, t in GRAPH.items() if b in t} for b in adapters)


def test_the_rules_catch_what_they_forbid():
    wrong = {
        "mrslam.algorithms.howard.queues": {"mrslam.algorithms.rbpf.method", "mrslam.algorithms.rbpf.feed"},
        "mrslam.algorithms.rbpf.feed": {"mrslam.evaluation.statistics"},
        "mrslam.datasets.tum": {"mrslam.algorithms.rbpf.feed"},
        "mrslam.core.se2": {"mrslam.core.motion_model"},
        "mrslam.core.motion_model": {"mrslam.core.se2"},
    }
    assert violations(wrong) == [
        "mrslam.algorithms.howard.queues -> mrslam.algorithms.rbpf.method (only mrslam.algorithms.registry "
        "imports a method adapter)",
        "mrslam.algorithms.rbpf.feed -> mrslam.evaluation.statistics (algorithms may not import evaluation)",
        "mrslam.datasets.tum -> mrslam.algorithms.rbpf.feed (datasets may not import algorithms)",
        "circle: mrslam.core.motion_model -> mrslam.core.se2",
    ]
    assert package_of("mrslam.reports.render") == "reports"


def test_every_package_is_in_the_layers_and_installed():
    setuptools = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert setuptools["package-dir"] == PACKAGE_DIRS
    assert set(PACKAGE_DIRS.values()) == {layer.package for layer in LAYERS}
    graph = ImportGraph(REPO)
    folders = [m for m in graph.modules() if graph.file(m).name == "__init__.py"]
    assert sorted(setuptools["packages"]) == sorted(folders)  # a wheel holds every subpackage


def test_no_module_is_longer_than_the_limit():
    folders = [layer.package for layer in LAYERS] + ["tests"]
    files = [f for d in folders for f in (REPO / d).rglob("*.py") if "__pycache__" not in f.parts]
    long = sorted(
        f"{f.relative_to(REPO)}: {n} lines" for f in files if (n := len(f.read_text().splitlines())) > MAX_MODULE_LINES
    )
    assert len(files) > 250 and long == []


def test_every_import_of_the_package_names_a_module_that_exists():
    # the walk follows only what exists: a relative import left pointing
    # at a moved module would otherwise be missed, and fail only when run
    graph = ImportGraph(REPO)
    missing = []
    for module in graph.modules():
        for names in graph.targets(module):
            if names[-1].startswith("mrslam.") and not any(graph.file(n) for n in names):
                missing.append(f"{graph.file(module).relative_to(REPO)}: {names[-1]}")
    assert missing == []
