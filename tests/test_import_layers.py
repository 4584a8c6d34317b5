"""The packages form layers and no modules import each other in a circle
(README, "Layout"). Every import statement counts, also those inside
functions or under `if TYPE_CHECKING:`, since an import moved into a
function hides a circle without removing it; so does a call of
importlib.import_module with a literal name (the format declarations,
`datasets/formats/__init__.py`)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("core", "records", "datasets", "algorithms", "evaluation", "reports", "pipelines")
# What each package may import besides itself: core; the records every
# stage reads and writes; the stages (datasets and algorithms side by side,
# evaluation on both, reports on evaluation); pipelines on all.
MAY_IMPORT = {
    "core": set(),
    "records": {"core"},
    "datasets": {"core", "records"},
    "algorithms": {"core"},
    "evaluation": {"core", "records", "datasets", "algorithms"},
    "reports": {"core", "records", "datasets", "algorithms", "evaluation"},
    "pipelines": {"core", "records", "datasets", "algorithms", "evaluation", "reports"},
}


def modules(repo: Path = REPO) -> dict[str, Path]:
    """Dotted name (mrslam.<package>...) -> file, for every module."""
    found = {}
    for package in PACKAGES:
        for f in sorted((repo / package).rglob("*.py")):
            parts = list(f.relative_to(repo).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(["mrslam", *parts])] = f
    return found


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The project modules that module `name` imports, anywhere in it."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            # `from pkg import mod` imports the module pkg.mod, else a name of pkg
            targets = [f"{source}.{a.name}" if f"{source}.{a.name}" in known else source for a in node.names]
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            targets = [node.args[0].value]
        else:
            continue
        out |= {t for t in targets if t in known and t != name}
    return out


def import_graph(repo: Path = REPO) -> dict[str, set[str]]:
    mods = modules(repo)
    return {name: imports_of(name, path, set(mods)) for name, path in mods.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan),
    each sorted: every circle of imports lies inside one."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def package_of(module: str) -> str:
    return module.split(".")[1]


def test_the_walk_finds_imports_of_every_kind(tmp_path):
    (tmp_path / "core").mkdir()
    (tmp_path / "core" / "__init__.py").write_text("")
    (tmp_path / "core" / "a.py").write_text("from . import b\n")
    (tmp_path / "core" / "b.py").write_text("def f():\n    from .c import x\n")
    (tmp_path / "core" / "c.py").write_text("import mrslam.core.a\nx = 1\n")
    (tmp_path / "core" / "d.py").write_text("from importlib import import_module\nM = import_module('mrslam.core.e')\n")
    (tmp_path / "core" / "e.py").write_text("def f():\n    import mrslam.core.d\n")
    for package in PACKAGES[1:]:
        (tmp_path / package).mkdir()
    graph = import_graph(tmp_path)
    assert graph["mrslam.core.a"] == {"mrslam.core.b"}
    assert graph["mrslam.core.b"] == {"mrslam.core.c"}
    assert graph["mrslam.core.d"] == {"mrslam.core.e"}
    assert cycles(graph) == [["mrslam.core.a", "mrslam.core.b", "mrslam.core.c"], ["mrslam.core.d", "mrslam.core.e"]]


def test_no_module_imports_itself_through_others():
    assert cycles(import_graph()) == []


@pytest.mark.parametrize("package", PACKAGES)
def test_packages_import_only_the_layers_below(package):
    wrong = sorted(
        f"{a} -> {b}"
        for a, targets in import_graph().items()
        if package_of(a) == package
        for b in targets
        if package_of(b) not in MAY_IMPORT[package] | {package}
    )
    assert wrong == []


def test_every_package_is_in_the_layers_and_installed():
    import tomllib

    setuptools = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert set(setuptools["package-dir"].values()) == set(PACKAGES) == set(MAY_IMPORT)
