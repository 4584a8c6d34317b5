"""What a metric is declared with (docs/evaluation.md, "Evaluation: adding a metric"):
`Metric` (name, kind, unit, computation, needs, tolerance, where the
report shows it), `Need` (a condition a run meets, or the reason it does
not), `Tolerance` (how far `make report-diff` lets it move) and
`Unavailable` (a compute's reason for no value); and the needs the
declarations in `metric_registry` share."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .run_view import RunView

SUBSET_SEP = "+"  # robots of a team smaller than the result's, in a key
RPE_METRES = 1.0
RPE_FRAMES = 10
KINDS = ("coverage", "timing", "memory", "trajectory", "merge", "landmarks", "map")
VOLATILE_KINDS = ("timing", "memory")  # vary with the machine's speed and load
ABSENT = object()  # a compute's "not for this run": the key is left out


class Unavailable(Exception):
    """Raised by a compute: the metric applies but cannot be computed; the
    message is the reason recorded beside it."""


@dataclass(frozen=True)
class Need:
    name: str
    reason: Callable[[RunView], str | None]  # None when the run meets it


@dataclass(frozen=True)
class Tolerance:
    """How far `make report-diff` lets a metric's statistics move."""

    abs: float = 0.005  # |fresh - baseline| <= abs + rel |baseline| ...
    rel: float = 0.05
    ratio: float | None = None  # ... or: the mean within this factor (timings, memory),
    floor: float = 0.0  # a difference under floor counting as none; its spread not compared
    ignore: bool = False  # not compared at all


VALUE = Tolerance()
# Timings are net of numba compilation; a loaded CI machine moves them by
# orders of magnitude, so only their means are compared, loosely, and a
# phase's second either way is noise even on an idle one (RESULTS.md,
# "Both reproductions measured whole").
TIMING = Tolerance(ratio=4.0, floor=1.0)
MEMORY = Tolerance(ratio=2.0, floor=50.0)
IGNORED = Tolerance(ignore=True)


@dataclass(frozen=True)
class Metric:
    name: str
    kind: str
    unit: str
    doc: str
    compute: Callable[[RunView], object]
    applies: tuple[Need, ...] = ()
    needs: tuple[Need, ...] = ()
    tolerance: Tolerance = VALUE
    label: str | None = None  # its column in the report's tables (None: none)
    per_robot: bool = False  # a mean over the robots a result covers (flagged when partial)
    compared: bool = False  # compared between methods, paired by seed
    # how a comparison takes it over the robots both results cover
    # (`like_for_like`): "team" from the `<name>_of.<robots>` family, "mean"
    # as the mean of the `<name>.<robot>` family; None: as it is
    over_robots: str | None = None
    summarised: bool = True  # summarised over seeds in metrics.json (False: read per seed only)

    @property
    def family(self) -> bool:
        return "<" in self.name.rsplit(".", 1)[-1]

    @property
    def key(self) -> str:
        """The evaluation key, or a family's prefix."""
        return self.name.rsplit(".", 1)[0] if self.family else self.name

    @property
    def pattern(self) -> str:
        """fnmatch pattern of its keys."""
        return f"{self.key}.*" if self.family else self.name

    @property
    def heading(self) -> str:
        return f"{self.label} [{self.unit}]" if self.unit else str(self.label)

    @property
    def volatile(self) -> bool:
        return self.kind in VOLATILE_KINDS


# ------------------------------------------------------------------ needs

GROUND_TRUTH = Need("ground truth", lambda v: None if v.references else f"{v.dataset.name} has no ground truth")
COMMON_FRAME = Need(
    "one common frame",
    lambda v: None if v.common_frame else "the method never merged the robots: each is in its own frame",
)


def _team_reason(v: RunView) -> str | None:
    if len(v.robots) >= 2:
        return None
    if len(v.dataset.robots) < 2:
        return "single robot"
    left_out = [r for r in v.dataset.robot_names() if r not in v.estimate]
    return (
        f"only {', '.join(v.robots) or 'no robot'} of the {len(v.dataset.robots)} robots in the result: "
        f"the method merged no other robot into its frame (left out: {', '.join(left_out)})"
    )


TEAM = Need("two robots or more in the common frame", _team_reason)
SUBTEAMS = Need(
    "three robots or more in the common frame",
    lambda v: None if len(v.robots) >= 3 else "fewer than three robots: no team smaller than the result's",
)
MERGES = Need(
    "a merge found by the method",
    lambda v: None if v.estimated_merges else "the run made no merge (oracle-given ones aside)",
)
FRAME_ORIGIN = Need(
    "the robot whose start frame is the common frame",
    lambda v: (
        None
        if v.info.get("frame_origin") is not None
        else "the run does not say which robot's start frame is the common frame"
    ),
)
ALIGNMENT = Need(
    "an alignment of the common frame to the world",
    lambda v: None if v.alignment is not None else "the result is not in one frame with a robot that has ground truth",
)
TIMED = Need(
    "a run timed here",
    lambda v: None if "timing" in v.info else "not timed here: the results of an external method, imported",
)
LANDMARK_ESTIMATE = Need(
    "estimated landmarks", lambda v: None if v.landmarks is not None else "the method estimates no landmarks"
)
LANDMARK_TRUTH = Need(
    "a true landmark map",
    lambda v: None if v.dataset.landmark_map is not None else f"{v.dataset.name} has no true landmark map",
)
GRID_ESTIMATE = Need(
    "an estimated occupancy grid", lambda v: None if v.grid is not None else "the method builds no occupancy grid"
)
GRID_TRUTH = Need(
    "a true occupancy grid",
    lambda v: None if v.dataset.grid_map is not None else f"{v.dataset.name} has no true occupancy grid",
)
LANDMARKS = (GROUND_TRUTH, LANDMARK_ESTIMATE, LANDMARK_TRUTH, ALIGNMENT)
GRIDS = (GROUND_TRUTH, GRID_ESTIMATE, GRID_TRUTH, ALIGNMENT)
