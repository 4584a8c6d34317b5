"""Every metric of an evaluation, declared once (docs/evaluation.md, "Evaluation:
adding a metric").

A `Metric` says what it is (name, kind, unit, what it measures), when it
exists (`applies`: otherwise it is left out, as landmark errors are on a
laser dataset), what it needs (`needs`: otherwise it is None with the need's
reason under `unavailable`, never a made-up value), how it is computed
from a `RunView`, how much `make report-diff` lets it move, and where the
report shows it. The evaluate stage (`evaluate`), the report's tables,
the paired comparisons, the claims' timing test and the diff's tolerances
all read `METRICS`.

A family (a `name` whose last part is a placeholder: `ape_rmse.<robot>`,
`time.<phase>`) is one declaration for keys made at evaluation time
(`ape_rmse.robot2`, `time.map_update_s`); its `compute` returns
{last part: value}.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import TypeVar

import numpy as np

from mrslam.core.streams import LandmarkMap
from mrslam.datasets.ground_truth import true_start_pose

from . import map_metrics as mm
from . import trajectory_metrics as tm
from .metric_types import (
    ABSENT,
    COMMON_FRAME,
    FRAME_ORIGIN,
    GRIDS,
    GROUND_TRUTH,
    IGNORED,
    LANDMARKS,
    MEMORY,
    MERGES,
    RPE_FRAMES,
    RPE_METRES,
    SUBSET_SEP,
    SUBTEAMS,
    TEAM,
    TIMED,
    TIMING,
    VALUE,
    Metric,
    Unavailable,
)
from .run_view import RunView

# ------------------------------------------------------------------ computations


def _timing(kind: str, phase: str) -> Callable[[RunView], object]:
    table = "timing" if kind == "time" else "cpu_timing"
    return lambda v: v.info[table].get(f"{phase}_s", ABSENT)


def _phases(kind: str) -> Callable[[RunView], dict]:
    """Every timed phase not declared as a metric of its own."""
    table = "timing" if kind == "time" else "cpu_timing"

    def compute(v: RunView) -> dict:
        return {k: t for k, t in v.info[table].items() if f"{kind}.{k}" not in _DECLARED}

    return compute


def _whole_parts(v: RunView, target: str) -> list[str]:
    deferred = v.info.get("deferred", {})
    return [target, *sorted(p for p, t in deferred.items() if t == target)]


def _whole_phases(kind: str) -> Callable[[RunView], dict]:
    """`<phase>_whole_s`: a phase plus the carved phases that complete its
    work later (run.json's `deferred`, such as the hybrid's lazy fusion
    finishing its integration), so that methods that defer work and
    methods that do not compare."""
    table = "timing" if kind == "time" else "cpu_timing"

    def compute(v: RunView) -> dict:
        timing, deferred = v.info[table], v.info.get("deferred", {})
        return {
            f"{target}_whole_s": sum(timing.get(f"{p}_s", 0.0) for p in _whole_parts(v, target))
            for target in sorted({"integration", *deferred.values()})
            if f"{target}_s" in timing
        }

    return compute


def _per_merge(kind: str) -> Callable[[RunView], object]:
    whole = _whole_phases(kind)

    def compute(v: RunView):
        total = whole(v).get("integration_whole_s")
        if total is None:
            return ABSENT
        if not v.estimated_merges:
            raise Unavailable("the run made no merge (oracle-given ones aside) to divide its integration by")
        return total / len(v.estimated_merges)

    return compute


_T = TypeVar("_T")


def once(fn: Callable[[RunView], _T]) -> Callable[[RunView], _T]:
    """`fn(view)` computed once per run and shared by the metrics that use
    it (the landmark and map agreements, the merge errors)."""

    def shared(v: RunView) -> _T:
        if fn.__name__ not in v.shared:
            v.shared[fn.__name__] = fn(v)
        return v.shared[fn.__name__]

    return shared


def _mean_over_robots(per_robot: dict):
    """The mean over the robots with a value; a robot whose value is not
    finite makes the mean unavailable, naming it, rather than leave it out."""
    bad = {r: x for r, x in per_robot.items() if x is not None and not np.isfinite(x)}
    if bad:
        r, x = next(iter(bad.items()))
        raise Unavailable(f"{r}: not a finite number ({x})")
    vals = [x for x in per_robot.values() if x is not None]
    if not vals:
        raise Unavailable(f"none of {', '.join(per_robot) or 'its robots'} has a value")
    return float(np.mean(vals))


def _rpe_per_robot(delta: float, unit: str) -> Callable[[RunView], dict]:
    """{robot: RPE or None}, computed once per run and (delta, unit)."""
    key = f"rpe_{delta}_{unit}"

    def one(pair):
        try:
            return tm.rpe(pair, delta, unit)
        except tm.EvaluationError:
            return None

    def per_robot(v: RunView) -> dict:
        if key not in v.shared:
            v.shared[key] = {r: one(pair) for r, pair in v.pairs.items()}
        return v.shared[key]

    return per_robot


def _rpe(delta: float, unit: str) -> Callable[[RunView], object]:
    per_robot = _rpe_per_robot(delta, unit)

    def mean(v: RunView):
        v.all_usable()
        return _mean_over_robots(per_robot(v))

    return mean


def _rpe_robots(delta: float, unit: str) -> Callable[[RunView], dict]:
    per_robot = _rpe_per_robot(delta, unit)
    return lambda v: {r: x for r, x in per_robot(v).items() if x is not None}


def _subteams(v: RunView) -> dict:
    """Team APE of every proper subset of two robots or more of the result,
    each under its own shared alignment: what a comparison with a result
    that covers fewer robots reads (`like_for_like`)."""
    return {
        SUBSET_SEP.join(s): tm.ape_team_rmse({r: v.pairs[r] for r in s})
        for k in range(2, len(v.robots))
        for s in itertools.combinations(v.pairs, k)
    }


@once
def _per_robot_ape(v: RunView) -> dict:
    return {r: tm.ape_per_robot(pair) for r, pair in v.pairs.items()}


def _mean_ape(v: RunView) -> float:
    v.all_usable()
    return float(np.mean(list(_per_robot_ape(v).values())))


def _per_robot_ape_or_why(v: RunView) -> dict:
    """`_per_robot_ape`, and why for each robot whose estimate cannot be evaluated."""
    return _per_robot_ape(v) | {r: Unavailable(why) for r, why in v.unusable.items()}


@once
def _merge_errors(v: RunView) -> dict:
    start = {r: true_start_pose(rs) if rs.ground_truth is not None else None for r, rs in v.dataset.robots.items()}
    errors = tm.merge_errors(v.info["merges"], start, v.info.get("frame_origin"))
    return {m["robot"]: (errors[m["robot"]], m["t"]) for m in v.info["merges"] if m["robot"] in errors}


@once
def _landmark_error(v: RunView) -> tuple[float, int]:
    # applies=LANDMARKS: all three are there
    assert v.landmarks is not None and v.dataset.landmark_map is not None and v.alignment is not None
    return mm.landmark_rmse(v.landmarks, v.dataset.landmark_map, v.alignment)


def _landmark_rmse(v: RunView) -> float:
    rmse, n = _landmark_error(v)
    if n == 0:
        raise Unavailable("no mapped landmark has the id of a true one")
    return rmse


@once
def _precision_recall(v: RunView) -> tuple[float, float]:
    # applies=GRIDS: all three are there
    assert v.grid is not None and v.dataset.grid_map is not None and v.alignment is not None
    return mm.occupancy_precision_recall(v.grid, v.dataset.grid_map, v.alignment)


@once
def _after_first_merge(v: RunView):
    """(robot1's, the newcomer's at the merge, the newcomer's final) landmark
    RMSE of the first merge, over the landmarks each brought into the
    common map (the UKF paper's Fig. 1); None when the run has no landmark
    snapshots or origins."""
    origin = {int(k): x for k, x in v.info.get("landmark_origin", {}).items()}
    merges = sorted(v.estimated_merges, key=lambda m: m["t"])
    history = v.landmark_history
    if not origin or not merges or not history:
        return None
    merge = merges[0]
    after = next(((t, lm) for t, lm in history if t >= merge["t"]), None)
    if after is None:
        return None
    truth, alignment = v.dataset.landmark_map, v.alignment
    assert truth is not None and alignment is not None  # applies=LANDMARKS

    def rmse(lm: LandmarkMap, robot: str, when: str) -> float | Unavailable:
        keep = np.array([origin.get(int(i)) == robot for i in lm.landmark_id], dtype=bool)
        sub = LandmarkMap(landmark_id=lm.landmark_id[keep], xy=lm.xy[keep], sd=lm.sd[keep])
        err, n = mm.landmark_rmse(sub, truth, alignment)
        return err if n else Unavailable(f"{robot} brought no landmark with a true id into the map {when}")

    return (
        rmse(after[1], "robot1", "at the merge"),
        rmse(after[1], merge["robot"], "at the merge"),
        rmse(history[-1][1], merge["robot"], "by the end"),
    )


def _value(x: float | Unavailable) -> float:
    if isinstance(x, Unavailable):
        raise x
    return x


def _at_merge(i: int) -> Callable[[RunView], object]:
    def compute(v: RunView):
        errors = _after_first_merge(v)
        return ABSENT if errors is None else _value(errors[i])

    return compute


def _ratio(num: int, den: int) -> Callable[[RunView], object]:
    def compute(v: RunView):
        errors = _after_first_merge(v)
        if errors is None:
            return ABSENT
        a, b = _value(errors[num]), _value(errors[den])
        if b == 0:
            raise Unavailable("the error it is divided by is 0")
        return a / b

    return compute


# ------------------------------------------------------------------ the metrics
# Declaration order is the order of the report's table columns.

METRICS: tuple[Metric, ...] = (
    Metric("robots.dataset", "coverage", "robots", "robots the dataset has", lambda v: len(v.dataset.robot_names())),
    Metric(
        "robots.in_result",
        "coverage",
        "robots",
        "robots the result covers",
        lambda v: sum(r in v.estimate for r in v.dataset.robot_names()),
    ),
    Metric("robots.evaluated", "coverage", "robots", "robots in the result with ground truth", lambda v: len(v.robots)),
    Metric(
        "team_ape_rmse",
        "trajectory",
        "m",
        "APE RMSE of every robot in the common frame under one SE(2) alignment",
        lambda v: v.team[0],
        needs=(GROUND_TRUTH, COMMON_FRAME, TEAM),
        label="team APE",
        per_robot=True,
        compared=True,
        over_robots="team",
    ),
    Metric(
        "team_ape_rmse_of.<robots>",
        "trajectory",
        "m",
        "team APE over some of the result's robots (joined by +) under their own shared alignment",
        _subteams,
        applies=(GROUND_TRUTH, COMMON_FRAME, SUBTEAMS),
        summarised=False,
    ),
    Metric(
        "team_ape_rmse.<robot>",
        "trajectory",
        "m",
        "each robot's APE under the team's alignment",
        lambda v: v.team[1],
        applies=(GROUND_TRUTH, COMMON_FRAME, TEAM),
    ),
    Metric(
        "ape_rmse",
        "trajectory",
        "m",
        "APE RMSE, each robot aligned on its own, mean over robots",
        _mean_ape,
        needs=(GROUND_TRUTH,),
        label="APE per robot",
        per_robot=True,
        compared=True,
        over_robots="mean",
    ),
    Metric(
        "ape_rmse.<robot>",
        "trajectory",
        "m",
        "APE RMSE of one robot aligned on its own",
        _per_robot_ape_or_why,
        applies=(GROUND_TRUTH,),
    ),
    Metric(
        "rpe_1m",
        "trajectory",
        "m",
        "RPE over 1 m of travel, mean over robots",
        _rpe(RPE_METRES, "m"),
        needs=(GROUND_TRUTH,),
        label="RPE /1 m",
        per_robot=True,
        compared=True,
        over_robots="mean",
    ),
    Metric(
        "rpe_1m.<robot>",
        "trajectory",
        "m",
        "RPE over 1 m of travel of one robot",
        _rpe_robots(RPE_METRES, "m"),
        applies=(GROUND_TRUTH,),
    ),
    Metric(
        "rpe_10f",
        "trajectory",
        "m",
        "RPE over 10 frames, mean over robots",
        _rpe(RPE_FRAMES, "frames"),
        needs=(GROUND_TRUTH,),
        label="RPE /10 frames",
        per_robot=True,
    ),
    Metric(
        "landmark_rmse",
        "landmarks",
        "m",
        "RMSE of the estimated landmarks under the team's alignment",
        _landmark_rmse,
        applies=LANDMARKS,
        label="landmark RMSE",
        compared=True,
    ),
    Metric(
        "landmarks_mapped",
        "landmarks",
        "landmarks",
        "estimated landmarks matched to true ones",
        lambda v: _landmark_error(v)[1],
        applies=LANDMARKS,
    ),
    Metric(
        "map_precision",
        "map",
        "",
        "occupied cells of the estimate near a true obstacle",
        lambda v: _precision_recall(v)[0],
        applies=GRIDS,
        label="map precision",
    ),
    Metric(
        "map_recall",
        "map",
        "",
        "true obstacle surface near an occupied estimated cell",
        lambda v: _precision_recall(v)[1],
        applies=GRIDS,
        label="map recall",
    ),
    Metric(
        "time.integration_s",
        "timing",
        "s",
        "wall time of the integration phase",
        _timing("time", "integration"),
        tolerance=TIMING,
        label="integration",
        compared=True,
    ),
    Metric(
        "cpu_time.integration_whole_per_merge_s",
        "timing",
        "s",
        "CPU time of the whole fusion (integration and what completes it later) per merge",
        _per_merge("cpu_time"),
        tolerance=TIMING,
        label="whole fusion per merge, CPU",
    ),
    Metric(
        "time.total_s",
        "timing",
        "s",
        "wall time of the run, net of numba compilation",
        lambda v: v.info["timing"]["total_s"],
        tolerance=TIMING,
        label="total",
        compared=True,
    ),
    Metric(
        "memory.peak_rss_mb",
        "memory",
        "MB",
        "peak resident memory of the run",
        lambda v: v.info["memory"]["peak_rss_mb"],
        tolerance=MEMORY,
        label="peak RSS",
    ),
    # Numba's compile time depends on the state of its cache (cold on a fresh clone).
    Metric(
        "time.jit_compile_s",
        "timing",
        "s",
        "wall time of numba compilation",
        _timing("time", "jit_compile"),
        tolerance=IGNORED,
    ),
    Metric(
        "time.integration_whole_per_merge_s",
        "timing",
        "s",
        "wall time of the whole fusion per merge",
        _per_merge("time"),
        tolerance=TIMING,
    ),
    Metric("time.<phase>", "timing", "s", "wall time of one phase of the method", _phases("time"), tolerance=TIMING),
    Metric(
        "time.<phase>_whole_s",
        "timing",
        "s",
        "a phase and the phases completing its work later, wall",
        _whole_phases("time"),
        tolerance=TIMING,
    ),
    Metric(
        "cpu_time.<phase>",
        "timing",
        "s",
        "CPU time of one phase (every thread's)",
        _phases("cpu_time"),
        tolerance=TIMING,
    ),
    Metric(
        "cpu_time.<phase>_whole_s",
        "timing",
        "s",
        "a phase and the phases completing its work later, CPU",
        _whole_phases("cpu_time"),
        tolerance=TIMING,
    ),
    Metric(
        "merge_trans_error.<robot>",
        "merge",
        "m",
        "translation error of a merge's relative pose (robot's start in the common frame)",
        lambda v: {r: e[0][0] for r, e in _merge_errors(v).items()},
        applies=(GROUND_TRUTH, MERGES),
        needs=(FRAME_ORIGIN,),
    ),
    Metric(
        "merge_rot_error.<robot>",
        "merge",
        "rad",
        "rotation error of a merge's relative pose",
        lambda v: {r: e[0][1] for r, e in _merge_errors(v).items()},
        applies=(GROUND_TRUTH, MERGES, FRAME_ORIGIN),
    ),
    Metric(
        "merge_time.<robot>",
        "merge",
        "s",
        "data time of the merge",
        lambda v: {r: e[1] for r, e in _merge_errors(v).items()},
        applies=(GROUND_TRUTH, MERGES, FRAME_ORIGIN),
    ),
    Metric(
        "landmark_rmse_robot1_at_merge",
        "landmarks",
        "m",
        "robot1's landmarks right after the first merge",
        _at_merge(0),
        applies=LANDMARKS,
    ),
    Metric(
        "landmark_rmse_transformed_at_merge",
        "landmarks",
        "m",
        "the newcomer's landmarks right after the first merge",
        _at_merge(1),
        applies=LANDMARKS,
    ),
    Metric(
        "landmark_rmse_transformed_final",
        "landmarks",
        "m",
        "the newcomer's landmarks at the end",
        _at_merge(2),
        applies=LANDMARKS,
    ),
    Metric(
        "merge_landmark_error_ratio",
        "landmarks",
        "",
        "newcomer's over robot1's landmark error right after the first merge",
        _ratio(1, 0),
        applies=LANDMARKS,
    ),
    Metric(
        "transformed_landmark_error_final_over_merge",
        "landmarks",
        "",
        "the newcomer's landmark error at the end over that right after the merge",
        _ratio(2, 1),
        applies=LANDMARKS,
    ),
)
_DECLARED = {m.name for m in METRICS if not m.family}
TABLE = tuple(m for m in METRICS if m.label)
COMPARED = tuple(m.name for m in METRICS if m.compared)
PER_ROBOT = frozenset(m.name for m in METRICS if m.per_robot)
NOT_SUMMARISED = tuple(m for m in METRICS if not m.summarised)


def lookup(key: str) -> Metric | None:
    """The declaration of evaluation key `key` (a family member's is its
    family's), or None."""
    exact = next((m for m in METRICS if not m.family and m.name == key), None)
    return exact or next((m for m in METRICS if m.family and key.startswith(m.key + ".")), None)


def evaluate(view: RunView) -> tuple[dict, dict]:
    """(metrics, unavailable) of one run: every metric that applies, each a
    number or None with the reason under `unavailable`."""
    metrics: dict = {}
    unavailable: dict = {}
    for m in METRICS:
        try:
            if any(n.reason(view) is not None for n in m.applies):
                continue
            needs = (TIMED, *m.needs) if m.volatile else m.needs  # timing and memory: of runs made here
            why = next((r for r in (n.reason(view) for n in needs) if r is not None), None)
        except tm.EvaluationError as exc:  # what the need looks at cannot be computed
            why = str(exc)
        if why is None:
            try:
                value = m.compute(view)
            except (Unavailable, tm.EvaluationError) as exc:
                why = str(exc)
        if why is not None:
            if m.family and (m.key in metrics or (m.volatile and m.key not in _DECLARED)):
                # its summary metric stands, with its own reason (the phases'
                # families have none: time.total_s says why they are missing)
                continue
            metrics[m.key] = None
            unavailable[m.key] = why
        elif m.family:
            assert isinstance(value, dict)  # a family's compute gives {placeholder value: value or Unavailable}
            for k, x in value.items():
                _put(metrics, unavailable, f"{m.key}.{k}", x)
        elif value is not ABSENT:
            _put(metrics, unavailable, m.key, value)
    return metrics, unavailable


def _put(metrics: dict, unavailable: dict, key: str, x) -> None:
    """A value enters the evaluation only finite: an overflow (a pose at
    1e300) or a NaN is unavailable with the value named, never averaged or
    dropped later."""
    if isinstance(x, Unavailable):
        metrics[key], unavailable[key] = None, str(x)
    elif isinstance(x, (int, float, np.number)) and not np.isfinite(x):
        metrics[key], unavailable[key] = None, f"not a finite number ({float(x)})"
    elif x is None:  # a compute's bug: it owes a reason
        metrics[key], unavailable[key] = None, "no value, and no reason given"
    else:
        metrics[key] = x


def diff_rules() -> list[dict]:
    """The metrics' own rules for `reports.diff`, volatile comparisons
    between methods first, exact names before families."""
    ordered = sorted(METRICS, key=lambda m: m.family)
    rules = [{"pattern": f"*_vs_*.{m.pattern}.*", "ignore": True} for m in ordered if m.compared and m.volatile]
    for m in ordered:
        t = m.tolerance
        if t.ignore:
            rules.append({"pattern": f"{m.pattern}.*", "ignore": True})
        elif t.ratio is not None:
            rules += [
                {"pattern": f"{m.pattern}.mean", "ratio": t.ratio, "floor": t.floor},
                {"pattern": f"{m.pattern}.*", "ignore": True},
            ]
        elif (t.abs, t.rel) != (VALUE.abs, VALUE.rel):
            rules += [
                {"pattern": f"{m.pattern}.{s}", "abs": t.abs, "rel": t.rel} for s in ("mean", "ci95_low", "ci95_high")
            ]
    return [r for i, r in enumerate(rules) if r not in rules[:i]]
