"""What every method declares, receives and returns.

A method is an adapter module `algorithms/<package>/method.py` that
declares `METHOD`, a `MethodDeclaration`: its name (what a catalogue
entry's `module:` names), a strict `parse_params` and

    run(dataset: Dataset, params: dict, seed: int) -> MethodResult

`run` gets the typed per-robot streams (never a file), must not look at
`ground_truth` unless it declares itself oracle-initialised (and then only
for the initial poses), and returns per-robot trajectories in one frame of
its choosing, its maps or landmarks where it has them, and named, timed
phases. It does no file I/O. The adapters are listed in
`algorithms.registry.METHODS`; only the registry imports them, so an
engine never depends on a method built on it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mrslam.core.streams import Dataset, GridMap, LandmarkMap, Poses

from .compile_clock import compile_seconds


class MethodInputError(ValueError):
    """Input a method cannot use (a non-finite reading, odometry out of time
    order), saying where it is; the run stage reports it as one line naming
    the dataset file."""


@dataclass
class Merge:
    """The moment robot `robot` joined the common frame, and the relative pose
    (x, y, theta) of its own start frame in the common frame that the method
    estimated then (what the evaluator checks against ground truth)."""

    robot: str
    t: float
    start_in_common: np.ndarray
    via: str = ""


@dataclass
class MethodResult:
    trajectories: dict[str, Poses]
    # "common": all trajectories in one frame; "per_robot": each in its own
    # start frame (no merge happened), so team metrics are unavailable.
    frame: str = "common"
    merges: list[Merge] = field(default_factory=list)
    # The robot whose start frame the common frame is: the evaluator measures
    # every merge relative to it. None: no robot's (then merges go unchecked).
    frame_origin: str | None = None
    grid_map: GridMap | None = None
    landmarks: LandmarkMap | None = None
    # snapshots (t, landmarks in the common frame) the method chooses to
    # record, e.g. right after a merge and at the end; with `landmark_origin`
    # (landmark id -> robot whose observations initialised it) they let the
    # evaluator follow how transformed landmarks' errors evolve
    landmark_history: list[tuple[float, LandmarkMap]] = field(default_factory=list)
    landmark_origin: dict[int, str] = field(default_factory=dict)
    phases: dict[str, float] = field(default_factory=dict)  # wall seconds (`PhaseTimer.totals`)
    phases_cpu: dict[str, float] = field(default_factory=dict)  # CPU seconds (`PhaseTimer.cpu`)
    deferred: dict[str, str] = field(default_factory=dict)  # `PhaseTimer.deferred`
    labels: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class MethodDeclaration:
    """One method the catalogue can name (`module: <name>`).

    `parse_params` builds the typed parameters from a catalogue entry's
    `params` with the shared strict loader (`algorithms.params`), raising
    ParamError naming the key; `run` runs the method (`params` are the
    entry's, resolved for the dataset, plus the oracle inputs); `requires`
    names the streams every robot must have ("scan", "landmarks");
    `oracle_inputs` what the runner passes when the params say
    `init: oracle` ("initial_poses", the true start poses)."""

    name: str
    parse_params: Callable[[Mapping[str, Any] | None], Any]
    run: Callable[[Dataset, dict, int], MethodResult]
    requires: tuple[str, ...] = ()
    oracle_inputs: tuple[str, ...] = ()


class PhaseTimer:
    """Accumulates, per named phase, wall time (`totals`) and this process's
    CPU time (`cpu`: every thread's, numba's parallel kernels included),
    both net of numba compilation (see `compile_clock`; compilation is
    single-threaded CPU work, so its wall seconds come off the CPU time
    too). A phase opened with `carve` inside others is counted as its own
    and taken out of the phases around it (work done on demand wherever it
    is first needed, such as deferred map fusion); `completes` names the
    phase whose work it finishes (`deferred`: carved phase -> that phase),
    so that the whole of that work can be told."""

    def __init__(self) -> None:
        self.totals: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self.deferred: dict[str, str] = {}
        self._carved: list[list[float]] = []  # per open phase: carved-out [wall, cpu] seconds inside it

    @contextmanager
    def phase(self, name: str, carve: bool = False, completes: str | None = None):
        if completes is not None and not carve:
            # uncarved, its time would count in both phases' wholes
            raise ValueError(f"phase {name!r}: only a carved phase completes another")
        t0, p0, c0 = time.perf_counter(), time.process_time(), compile_seconds()
        self._carved.append([0.0, 0.0])
        try:
            yield
        finally:
            compiled = compile_seconds() - c0
            net = (time.perf_counter() - t0 - compiled, time.process_time() - p0 - compiled)
            inside = self._carved.pop()
            if carve:
                for outer in self._carved:
                    outer[0] += net[0]
                    outer[1] += net[1]
                inside = [0.0, 0.0]
            self.totals[name] = self.totals.get(name, 0.0) + max(net[0] - inside[0], 0.0)
            self.cpu[name] = self.cpu.get(name, 0.0) + max(net[1] - inside[1], 0.0)
            if completes is not None:
                self.deferred[name] = completes


def without_ground_truth(ds: Dataset) -> Dataset:
    """A shallow copy of `ds` with ground truth removed, so a method cannot
    use it by accident."""
    from copy import copy

    robots = {}
    for name, rs in ds.robots.items():
        c = copy(rs)
        c.ground_truth = None
        robots[name] = c
    return Dataset(name=ds.name, robots=robots, landmark_map=None, grid_map=None, metadata=dict(ds.metadata))
