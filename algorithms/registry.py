"""The methods a catalogue entry can name (`module: <name>`), one
declaration per adapter module (`interface.MethodDeclaration`). The
workflow (`pipelines.methods.load_method`) looks them up here.

Adding a method is one adapter module `algorithms/<package>/method.py`
that declares `METHOD` and one line in `METHODS` (docs/methods.md, "Methods");
this is the one module that imports adapters."""

from __future__ import annotations

from importlib import import_module

from .interface import MethodDeclaration

METHODS: tuple[MethodDeclaration, ...] = (
    import_module("mrslam.algorithms.odometry.method").METHOD,
    import_module("mrslam.algorithms.ukf.method").METHOD,
    import_module("mrslam.algorithms.rbpf.method").METHOD,
    import_module("mrslam.algorithms.hybrid.method").METHOD,
    import_module("mrslam.algorithms.howard.method").METHOD,
    import_module("mrslam.algorithms.posegraph.method").METHOD,
)


def find(name: str) -> MethodDeclaration | None:
    """The declaration of method `name`, or None."""
    return next((m for m in METHODS if m.name == name), None)


def names() -> list[str]:
    """The declared methods' names, in the order of `METHODS`."""
    return [m.name for m in METHODS]
