"""The methods a catalogue entry can name (`module: <name>`): each name and
the adapter module that declares it (`interface.MethodDeclaration`). The
workflow (`pipelines.methods.load_method`) looks them up here.

Adding a method is one adapter module `algorithms/<package>/method.py`
that declares `METHOD` and one line in `METHODS` (docs/methods.md,
"Methods"); this is the one module that imports adapters. An adapter is
imported when its method is first asked for, so a job that runs one method
loads that method's code only."""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from types import ModuleType

from .interface import MethodDeclaration

METHODS: dict[str, Callable[[], ModuleType]] = {
    "odometry": lambda: import_module("mrslam.algorithms.odometry.method"),
    "ukf": lambda: import_module("mrslam.algorithms.ukf.method"),
    "rbpf": lambda: import_module("mrslam.algorithms.rbpf.method"),
    "hybrid": lambda: import_module("mrslam.algorithms.hybrid.method"),
    "howard": lambda: import_module("mrslam.algorithms.howard.method"),
    "posegraph": lambda: import_module("mrslam.algorithms.posegraph.method"),
}


def find(name: str) -> MethodDeclaration | None:
    """The declaration of method `name`, or None when no adapter declares it."""
    adapter = METHODS.get(name)
    if adapter is None:
        return None
    declared = adapter().METHOD
    if not isinstance(declared, MethodDeclaration) or declared.name != name:
        raise TypeError(f"registry: the adapter of {name!r} declares {getattr(declared, 'name', declared)!r}")
    return declared


def names() -> list[str]:
    """The declared methods' names, in the order of `METHODS`."""
    return list(METHODS)
