"""The walk of the package's own imports, read from the source with `ast`
(nothing is imported, so it is quick and has no side effects). One walk
serves the stage digests (`code_digest`), the layer test
(tests/test_import_layers.py) and the architecture page
(`architecture`, docs/architecture.md).

Every import counts: at the top, inside functions, under
`if TYPE_CHECKING:`, and a call of importlib.import_module with a literal
name (the format and method declarations), since an import moved into a
function hides a dependency without removing it.
"""

from __future__ import annotations

import ast
import fnmatch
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


def import_targets(tree: ast.AST, package: str) -> list[tuple[str, ...]]:
    """What the statements in `tree` import, anywhere (in functions too),
    with `package` the one relative imports start from: per imported thing,
    the names it may be, the first of them that is a module being the one
    imported (`from pkg import name` imports the module pkg.name if there
    is one, else a name of pkg)."""
    found: list[tuple[str, ...]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name,) for alias in node.names]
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
            found += [(f"{source}.{a.name}", source) if a.name != "*" else (source,) for a in node.names]
        elif (
            isinstance(node, ast.Call)
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
        ):
            found.append((node.args[0].value,))  # importlib.import_module("mrslam....") with a literal name
    return found


class ImportGraph:
    """The in-package imports of the modules under `root`, parsed on demand
    and kept, so that stages sharing modules parse each file once."""

    # A package's `__init__.py` runs before any module of it is imported;
    # `imports` names the modules an import statement names, `closure` adds
    # the packages above them.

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

    def modules(self) -> list[str]:
        """Every module of the package, sorted."""
        if self._files is None:
            self._files = self._index()
        return sorted(self._files)

    def graph(self) -> dict[str, set[str]]:
        """Every module -> the in-package modules it imports."""
        return {m: self.imports(m) for m in self.modules()}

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
        found = (next((n for n in names if self.file(n) is not None), None) for names in self.targets(module))
        return {m for m in found if m is not None and m != module}

    def targets(self, module: str) -> list[tuple[str, ...]]:
        """`import_targets` of `module`'s source: every import, with the
        names it may be, whether or not they exist."""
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
        return import_targets(tree, package)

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
