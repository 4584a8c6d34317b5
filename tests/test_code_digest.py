"""Stage digests: a job re-runs when the code of its stage changes, and only
then; dataset digests: when its own dataset folder changes."""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mrslam.pipelines.code_digest import (
    DATA_FILES,
    ENTRIES_DIR,
    STAGE_ENTRIES,
    dataset_digest,
    digest,
    stage_digests,
    stage_files,
    stage_modules,
)
from mrslam.pipelines.import_graph import PACKAGE, PACKAGE_DIRS, ImportGraph, _import_statements, import_targets

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def pkg(tmp_path: Path) -> Path:
    """A copy of the package, to change without touching the real tree."""
    root = tmp_path / "pkg"
    for folder in PACKAGE_DIRS.values():
        shutil.copytree(REPO / folder, root / folder, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "pyproject.toml", root / "pyproject.toml")
    return root


def datasets_of(root: Path) -> list[str]:
    return sorted(p.parent.name for p in (root / ENTRIES_DIR).glob("*/dataset.yaml"))


def changed(before: dict, after: dict) -> set[str]:
    return {k for k in before if before[k] != after[k]}


def touch(path: Path) -> None:
    path.write_text(path.read_text() + "\n# changed\n")


def rel(files, root: Path) -> set[str]:
    return {f.relative_to(root).as_posix() for f in files}


def test_motion_model_change_reruns_conversion_and_the_runs(pkg):
    convert = rel(stage_files("convert", pkg), pkg)
    assert {"core/motion_model.py", "core/se2.py"} <= convert
    before = stage_digests(pkg)
    touch(pkg / "core" / "motion_model.py")
    assert {"convert", "run"} <= changed(before, stage_digests(pkg))


def test_new_dataset_folder_changes_no_stage_and_no_other_dataset(pkg):
    names = datasets_of(pkg)
    stages, datasets = stage_digests(pkg), {n: dataset_digest(n, pkg) for n in names}
    new = pkg / ENTRIES_DIR / "new_site"
    new.mkdir()
    (new / "dataset.yaml").write_text("name: new_site\n")
    (new / "world.yaml").write_text("size: [10, 10]\n")
    assert stage_digests(pkg) == stages
    assert {n: dataset_digest(n, pkg) for n in names} == datasets
    assert dataset_digest("new_site", pkg) not in datasets.values()


@pytest.mark.parametrize("metric", ["trajectory_metrics.py", "map_metrics.py"])
def test_metric_change_reruns_evaluations_and_report_only(pkg, metric):
    before = stage_digests(pkg)
    touch(pkg / "evaluation" / metric)
    assert changed(before, stage_digests(pkg)) == {"evaluate", "report"}


def test_dataset_yaml_change_changes_only_that_dataset(pkg):
    names = datasets_of(pkg)
    assert len(names) >= 2
    stages, datasets = stage_digests(pkg), {n: dataset_digest(n, pkg) for n in names}
    touch(pkg / ENTRIES_DIR / names[0] / "dataset.yaml")
    assert stage_digests(pkg) == stages
    assert {n for n in names if dataset_digest(n, pkg) != datasets[n]} == {names[0]}


def test_dataset_digest_follows_nested_files_and_names(pkg):
    name = datasets_of(pkg)[0]
    before = dataset_digest(name, pkg)
    (pkg / ENTRIES_DIR / name / "extra").mkdir()
    (pkg / ENTRIES_DIR / name / "extra" / "notes.txt").write_text("x")
    added = dataset_digest(name, pkg)
    assert added != before
    (pkg / ENTRIES_DIR / name / "extra" / "notes.txt").rename(pkg / ENTRIES_DIR / name / "extra" / "n.txt")
    assert dataset_digest(name, pkg) not in (before, added)


@pytest.mark.parametrize("name", ["nosuch", "../pipelines", "msg"])
def test_unknown_dataset_is_an_error_naming_it(name):
    with pytest.raises(FileNotFoundError, match=re.escape(repr(name))):
        dataset_digest(name)


def write(root: Path, files: dict[str, str]) -> None:
    for path, text in files.items():
        (root / path).parent.mkdir(parents=True, exist_ok=True)
        (root / path).write_text(text)


def test_relative_and_function_level_imports_are_followed(tmp_path):
    write(
        tmp_path,
        {
            "pipelines/__init__.py": "",
            "pipelines/entry.py": (
                '"""Docs: we import things lazily."""\n'
                "from . import sibling\n"
                "from .pkg.inner import name\n"
                "if TYPE_CHECKING: import mrslam.datasets.typing_only\n"
                "def late():\n"
                "    from ..algorithms import lazy, not_a_module\n"
                "    import mrslam.reports.deep.leaf as leaf\n"
            ),
            "pipelines/sibling.py": "from mrslam.datasets.base import (\n    thing,\n)\n",
            "pipelines/pkg/__init__.py": "",
            "pipelines/pkg/inner.py": "name = 1\n",
            "pipelines/unused.py": "",
            "algorithms/__init__.py": "not_a_module = 1\n",
            "algorithms/lazy.py": "import numpy\n",
            "datasets/__init__.py": "",
            "datasets/base.py": "thing = 1\n",
            "datasets/typing_only.py": "",
            "datasets/other.py": "",
            "reports/__init__.py": "",
            "reports/deep/__init__.py": "from .. import nearby\n",
            "reports/deep/leaf.py": "",
            "reports/nearby.py": "",
        },
    )
    modules = ImportGraph(tmp_path).closure(["mrslam.pipelines.entry"])
    assert modules == {
        "mrslam.pipelines",
        "mrslam.pipelines.entry",
        "mrslam.pipelines.sibling",
        "mrslam.pipelines.pkg",
        "mrslam.pipelines.pkg.inner",
        "mrslam.algorithms",
        "mrslam.algorithms.lazy",
        "mrslam.datasets",
        "mrslam.datasets.base",
        "mrslam.datasets.typing_only",
        "mrslam.reports",
        "mrslam.reports.deep",
        "mrslam.reports.deep.leaf",
        "mrslam.reports.nearby",
    }


# read from the lines that mention `import`
QUICK = [
    "from mrslam.a import (\n    b,  # (a comment\n    c)\nx = 1\n",
    "from mrslam.d \\\n    import e\n",
    "x = 1; import mrslam.f\n",
    "if TYPE_CHECKING: import mrslam.g\n",
    "def f():\n    return importlib.import_module('mrslam.h')\n",
]
# a line that cannot be read alone: the whole file is parsed
WHOLE = [
    "try: import mrslam.i\nexcept ImportError: pass\n",
    '"""Prose that we import\n"""\nimport mrslam.j\n',
]


def _imports(tree, package: str) -> set[tuple[str, ...]]:
    return set(import_targets(tree, package))


def test_fast_scan_finds_what_a_full_parse_finds():
    for source in QUICK:
        assert (
            _imports(_import_statements(source.encode()), "mrslam.x")
            == _imports(ast.parse(source), "mrslam.x")
            != set()
        ), source
    for source in WHOLE:
        assert _import_statements(source.encode()) is None, source
    for path in [p for d in PACKAGE_DIRS.values() for p in (REPO / d).rglob("*.py")]:
        source = path.read_bytes()
        full = _imports(ast.parse(source), "mrslam.x.y")
        assert _imports(_import_statements(source) or ast.parse(source), "mrslam.x.y") == full, path


def test_new_method_module_is_in_the_run_digest(pkg):
    before = stage_digests(pkg)
    registry = pkg / "algorithms" / "registry.py"
    line = '    "posegraph": lambda: import_module("mrslam.algorithms.posegraph.method"),\n'
    text = registry.read_text()
    assert line in text
    write(
        pkg,
        {
            "algorithms/toy/__init__.py": "",
            "algorithms/toy/method.py": "from .helper import step\n",
            "algorithms/toy/helper.py": "def step():\n    pass\n",
        },
    )
    assert changed(before, stage_digests(pkg)) == set()  # not declared: not run, not in the digest
    toy = '    "toy": lambda: import_module("mrslam.algorithms.toy.method"),\n'
    registry.write_text(text.replace(line, line + toy))
    assert {"algorithms/toy/method.py", "algorithms/toy/helper.py"} <= rel(stage_files("run", pkg), pkg)
    # the worked example of external methods runs methods too
    assert changed(before, stage_digests(pkg)) == {"run", "external_example"}


def test_missing_entry_module_is_an_error_naming_it(pkg):
    (pkg / "pipelines" / "evaluate_stage.py").unlink()
    with pytest.raises(ModuleNotFoundError, match=r"mrslam\.pipelines\.evaluate_stage"):
        stage_digests(pkg)


def test_missing_data_file_is_an_error_naming_it(pkg):
    (pkg / "reports" / "claims.yaml").unlink()
    with pytest.raises(FileNotFoundError, match=r"claims\.yaml.*mrslam\.reports\.claims"):
        stage_digests(pkg)


def test_every_stage_module_reading_a_file_next_to_it_declares_it():
    graph = ImportGraph()
    for module in DATA_FILES:
        assert graph.file(module) is not None, module
    modules = set().union(*(stage_modules(stage, graph=graph) for stage in STAGE_ENTRIES))
    for module in sorted(modules):
        if "__file__" in graph.file(module).read_text():
            assert module in DATA_FILES, f"{graph.file(module)}: reads files next to it; declare them in DATA_FILES"


def test_stages_of_the_real_package_cover_their_data_and_no_dataset_folder():
    files = {stage: rel(stage_files(stage), PACKAGE) for stage in STAGE_ENTRIES}
    assert "datasets/schema/dataset.schema.yaml" in files["convert"]
    assert any(f.startswith("records/msg/") and f.endswith(".msg") for f in files["convert"])
    assert {"reports/claims.yaml", "evaluation/trajectory_metrics.py", "evaluation/map_metrics.py"} <= files["report"]
    adapters = {f"algorithms/{m}/method.py" for m in ("odometry", "ukf", "rbpf", "hybrid", "howard", "posegraph")}
    assert adapters | {"algorithms/registry.py"} <= files["run"]
    folders = tuple(f"{ENTRIES_DIR}/{name}/" for name in datasets_of(PACKAGE))
    for stage, covered in files.items():
        assert not [f for f in covered if f.startswith(folders)], stage


def test_stage_digests_import_nothing_of_the_package():
    code = (
        "import sys; from mrslam.pipelines.code_digest import stage_digests; stage_digests(); "
        "print(sorted(m for m in sys.modules if m.startswith('mrslam')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    # the package's own import pins NumPy's kernels (numeric_env: standard library only)
    expected = [
        "mrslam",
        "mrslam.pipelines",
        "mrslam.pipelines.code_digest",
        "mrslam.pipelines.import_graph",
        "mrslam.pipelines.numeric_env",
    ]
    assert out.strip() == str(expected)


def tree(tmp_path: Path) -> Path:
    (tmp_path / "algorithms" / "sub").mkdir(parents=True)
    (tmp_path / "algorithms" / "a.py").write_text("x = 1\n")
    (tmp_path / "algorithms" / "sub" / "b.yaml").write_text("k: 1\n")
    return tmp_path


def test_digest_follows_content_and_names_and_nothing_else(tmp_path):
    root = tree(tmp_path)
    before = digest(["algorithms"], root)
    assert digest(["algorithms"], root) == before
    (root / "algorithms" / "__pycache__").mkdir()
    (root / "algorithms" / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"\0compiled")
    (root / "algorithms" / "notes.txt").write_text("not source")
    assert digest(["algorithms"], root) == before
    (root / "algorithms" / "sub" / "b.yaml").write_text("k: 2\n")
    changed_ = digest(["algorithms"], root)
    assert changed_ != before
    (root / "algorithms" / "sub" / "b.yaml").rename(root / "algorithms" / "sub" / "c.yaml")
    assert digest(["algorithms"], root) not in (before, changed_)


def test_missing_path_is_an_error_naming_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="nosuch"):
        digest(["nosuch"], tree(tmp_path))


# `code=CODE["run"]`, optionally `+ dataset_digest(...)`, or a lambda of the wildcards using CODE["run"]
RULE_CODE = re.compile(r'code=(?:lambda\b[^:\n]*:[^\n]*?)?CODE\["(\w+)"\]')


def test_every_rule_that_runs_package_code_passes_its_stage_digest():
    for smk in sorted((REPO / "pipelines").glob("*.smk")):
        for name, body in re.findall(r"^rule (\w+):\n(.*?)(?=^rule |\Z)", smk.read_text(), re.S | re.M):
            if "{params.cli}" in body:
                found = RULE_CODE.search(body)
                assert found, f"{smk.name}: rule {name} has no code digest"
                assert found.group(1) in STAGE_ENTRIES, f"{smk.name}: rule {name}: no stage {found.group(1)!r}"


def test_rule_code_pattern_accepts_the_dataset_forms():
    for text in (
        'code=CODE["convert"],',
        'code=CODE["convert"] + dataset_digest(wildcards.dataset),',
        'code=lambda wc: CODE["run"] + dataset_digest(wc.dataset),',
    ):
        assert RULE_CODE.search(text), text
    assert not RULE_CODE.search('code="fixed",')
