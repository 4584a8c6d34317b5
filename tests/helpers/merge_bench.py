"""The merge-decision benchmark's module, and a roadmap check, for the tests
of the benchmark and of the generated worlds."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_merge_decisions.py"


def load_merge_bench() -> ModuleType:
    """bench_merge_decisions (a script, not a package module), loaded once."""
    name = "bench_merge_decisions"
    if name not in sys.modules:  # dataclasses look their module up there
        spec = importlib.util.spec_from_file_location(name, BENCH)
        assert spec is not None and spec.loader is not None
        sys.modules[name] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules[name])
    return sys.modules[name]


def connected(roadmap) -> bool:
    """Whether every roadmap node is reachable from node 0."""
    seen, todo = {0}, [0]
    while todo:
        for j in roadmap.neighbours(todo.pop()):
            if j not in seen:
                seen.add(j)
                todo.append(j)
    return len(seen) == len(roadmap.nodes)
