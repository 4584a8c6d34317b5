"""A digest of the code a workflow stage runs, so that Snakemake re-runs the
stage's jobs when that code changes, and a digest of each dataset's folder.

The rules call the package through its command line, and Snakemake's
`code` trigger only sees a rule's own shell text: without this, results
made by an older version of a method or metric would be kept after an
update, silently. Each rule passes a digest as a parameter, which the
`params` trigger compares with the one recorded for the output.

A stage's code is found, not listed: the import graph of its entry modules
(`STAGE_ENTRIES`), read from the source with `ast` (nothing is imported, so
this is quick and has no side effects), plus the data files those modules
read (`DATA_FILES`). A hand-written list misses what a module imports from
another folder, e.g. the converters' use of `core/motion_model.py`.

Dataset folders (`datasets/entries/<name>/`) are data, not code: they are in no
stage digest, so adding or editing one dataset does not re-run the jobs of
the others. The jobs of one dataset pass both digests:

    params: code=CODE["convert"] + dataset_digest(wildcards.dataset)

(as a lambda of the wildcards), where `CODE = stage_digests()`.
"""

from __future__ import annotations

import ast
import fnmatch
import hashlib
import os
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]
# as `[tool.setuptools] package-dir` in pyproject.toml (a test checks that they agree)
PACKAGE_DIRS = {
    "mrslam.core": "core",
    "mrslam.records": "records",
    "mrslam.algorithms": "algorithms",
    "mrslam.datasets": "datasets",
    "mrslam.evaluation": "evaluation",
    "mrslam.pipelines": "pipelines",
    "mrslam.reports": "reports",
}
# the dataset entry folders (registry.REGISTRY_DIR), relative to the package root
ENTRIES_DIR = "datasets/entries"
SUFFIXES = (".py", ".yaml", ".yml", ".msg")

# The modules a stage's command (pipelines/cli.py, cmd_<stage>) imports; the
# commands import inside functions, so following cli.py itself would put
# every stage's code into every digest. `*` matches the modules of a folder:
# the run stage imports `mrslam.algorithms.<module>` by name from the
# configuration (methods.load_method), so every module there counts.
STAGE_ENTRIES = {
    # the simulate rule passes the convert digest too
    "convert": (
        "mrslam.datasets.convert",
        "mrslam.datasets.mcap_io",
        "mrslam.datasets.registry",
        "mrslam.datasets.simulator",
    ),
    "summary": ("mrslam.reports.conversion_summary", "mrslam.datasets.mcap_io"),
    "run": ("mrslam.pipelines.run_stage", "mrslam.algorithms.*"),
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


# A line that may hold an import statement, a compound statement ending in
# one (`if TYPE_CHECKING: import x`) or a call of importlib.import_module.
_IMPORT_WORD = re.compile(r"\bimport(?:_module)?\b")


def _import_statements(source: bytes) -> ast.Module | None:
    """The statements of `source` on lines that mention `import`, parsed as
    one module; None when one of them cannot be read on its own (prose in a
    docstring, say), and the caller parses the whole file instead.

    Parsing only these lines is what keeps the digest quick at every
    workflow start; a test checks that it finds what a full parse finds."""
    try:
        text = source.decode("utf-8")
    except UnicodeDecodeError:
        return None
    statements = []
    end = 0
    for m in _IMPORT_WORD.finditer(text):
        if m.start() < end:
            continue  # within the statement just taken
        start = text.rfind("\n", 0, m.start()) + 1
        while start >= 2 and text[start - 2] == "\\":  # the line continues one before
            start = text.rfind("\n", 0, start - 2) + 1
        end = m.end()
        # to the end of the line; a parenthesised name list or a backslash continues on the next lines
        while True:
            nl = text.find("\n", end)
            end = len(text) if nl < 0 else nl
            if end == len(text) or (
                text.count("(", start, end) <= text.count(")", start, end) and text[end - 1] != "\\"
            ):
                break
            end += 1
        statements.append(text[start:end].lstrip())
    try:
        return ast.parse("\n".join(statements))
    except SyntaxError:
        return None


def imported_names(tree: ast.AST, package: str) -> set[str]:
    """The absolute names of the modules the statements in `tree` import,
    anywhere (in functions too), with `package` the one relative imports
    start from; `from pkg import name` gives pkg.name too, which the caller
    keeps only when it is a module."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                up = package.split(".")
                if node.level - 1 >= len(up):
                    continue  # beyond the top package: fails at import, nothing to follow
                base = ".".join(up[: len(up) - node.level + 1])
                source = f"{base}.{node.module}" if node.module else base
            else:
                assert node.module is not None  # only a relative import may leave the module out
                source = node.module
            found.add(source)
            found |= {f"{source}.{a.name}" for a in node.names if a.name != "*"}
        elif (
            isinstance(node, ast.Call)
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
        ):
            found.add(node.args[0].value)  # importlib.import_module("mrslam....") with a literal name
    return found


class ImportGraph:
    """The in-package imports of the modules under `root`, parsed on demand
    and kept, so that stages sharing modules parse each file once."""

    def __init__(self, root: Path = PACKAGE):
        self.root = Path(root)
        self._files: dict[str, Path] | None = None
        self._imports: dict[str, set[str]] = {}

    def file(self, module: str) -> Path | None:
        """The source file of `module`, None when it is not in the package."""
        if self._files is None:
            self._files = self._index()
        return self._files.get(module)

    def _index(self) -> dict[str, Path]:
        # one walk instead of a look-up per imported name
        files = {}
        for package, folder in PACKAGE_DIRS.items():
            top = self.root / folder
            for dirpath, dirnames, filenames in os.walk(top):
                dirnames[:] = sorted(d for d in dirnames if d != "__pycache__")
                prefix = ".".join((package, *Path(dirpath).relative_to(top).parts))
                for name in filenames:
                    if name == "__init__.py":
                        files[prefix] = Path(dirpath, name)  # a package wins over a module of its name
                    elif name.endswith(".py"):
                        files.setdefault(f"{prefix}.{name[:-3]}", Path(dirpath, name))
        return files

    def expand(self, pattern: str) -> list[str]:
        """An entry module name, or the modules a `*` pattern matches in its folder."""
        if "*" not in pattern:
            return [pattern]
        package, _, glob = pattern.rpartition(".")
        init = self.file(package)
        if "*" in package or init is None or init.name != "__init__.py":
            raise ModuleNotFoundError(f"code digest: {pattern}: {package} is not a package")
        assert self._files is not None  # indexed by self.file()
        names = {m[len(package) + 1 :] for m in self._files if m.startswith(package + ".")}
        return [f"{package}.{n}" for n in sorted(names) if "." not in n and fnmatch.fnmatchcase(n, glob)]

    def imports(self, module: str) -> set[str]:
        """The in-package modules `module` imports anywhere in its source."""
        if module not in self._imports:
            self._imports[module] = self._parse(module)
        return self._imports[module]

    def _parse(self, module: str) -> set[str]:
        path = self.file(module)
        assert path is not None, f"{module} is not in the package"
        source = path.read_bytes()
        # the package that relative imports start from
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        tree = _import_statements(source)
        if tree is None:
            try:
                tree = ast.parse(source, filename=str(path))
            except SyntaxError as exc:
                raise SyntaxError(f"code digest: cannot parse {path}, line {exc.lineno}: {exc.msg}") from None
        return {m for m in imported_names(tree, package) if self.file(m) is not None}

    def closure(self, modules) -> set[str]:
        """`modules` and everything they import in the package, transitively;
        importing a module runs the `__init__.py` of each package above it."""
        seen: set[str] = set()
        todo = list(modules)
        while todo:
            module = todo.pop()
            if module in seen:
                continue
            seen.add(module)
            parts = module.split(".")
            todo += [".".join(parts[:i]) for i in range(2, len(parts)) if self.file(".".join(parts[:i]))]
            todo += self.imports(module)
        return seen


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
