"""The merge-decision benchmark's modules, and a roadmap check, for the tests
of the benchmark and of the generated worlds."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load_merge_bench(name: str = "bench_merge_decisions") -> ModuleType:
    """A module of the benchmark in tests/benchmarks (scripts, not a package),
    loaded once: bench_merge_decisions (the runs and the command line),
    merge_classification (the classes, policies, latencies) or merge_tables
    (the tables, the goals line, the figure)."""
    if name not in sys.modules:  # dataclasses look their module up there
        spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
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
