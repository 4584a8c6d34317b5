"""The test suite's own layout: shared helpers live in `tests/helpers/`,
and no test module imports another (a test module is not a library)."""

from __future__ import annotations

import ast
from pathlib import Path

from helpers import SLOW_FIXTURES

TESTS = Path(__file__).resolve().parent


def _imports(path: Path):
    """(line, module) of every import in `path`, function-level ones too."""
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from ((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            yield node.lineno, node.module


def test_no_test_module_imports_another():
    found = [
        f"{p.relative_to(TESTS)}:{line}: imports {module}"
        for p in sorted(TESTS.rglob("*.py"))
        for line, module in _imports(p)
        if module.split(".")[0].startswith(("test_", "conftest"))
    ]
    assert not found, "move what they share into tests/helpers/:\n" + "\n".join(found)


def test_the_fixtures_that_make_a_test_slow_exist():
    defined = {
        node.name
        for p in TESTS.rglob("test_*.py")
        for node in ast.walk(ast.parse(p.read_text()))
        if isinstance(node, ast.FunctionDef)
    }
    assert SLOW_FIXTURES <= defined, f"no such fixture: {sorted(SLOW_FIXTURES - defined)}"
