"""Two methods' runs of one seed compared on the same robots (docs/evaluation.md,
"Report and claims").

A team metric of two results is compared over the robots that *both* place
in their common frame: each side's team APE is taken, under one shared
alignment, over those robots only (the evaluate stage computes it for every
subset of two robots or more: `team_ape_rmse_of.<robots>`). A mean over
robots (APE per robot) is taken over the common robots too. A seed with
fewer than two common robots (one for a mean over robots) is not
comparable, with the reason, and is counted, never dropped silently. Every
other metric is compared as it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.core.streams import robot_number
from mrslam.evaluation.metric_registry import SUBSET_SEP, lookup


@dataclass(frozen=True)
class Paired:
    a: float | None
    b: float | None
    robots: tuple[str, ...] | None  # the common robots, for a team metric or a mean over robots
    reason: str | None  # why the seed is not comparable (a and b None then)


def evaluated_robots(ev: dict) -> list[str] | None:
    """The robots an evaluation's metrics cover (in its result, with ground
    truth); None when the evaluation does not say."""
    robots = ev.get("robots")
    if robots is None:
        return None
    return list(robots.get("evaluated", robots["in_result"]))


def subset_key(robots) -> str:
    return SUBSET_SEP.join(sorted(robots, key=robot_number))


def _plain(ev: dict, metric: str) -> tuple[float | None, str | None]:
    if ev.get("status") != "ok":
        return None, f"{ev.get('method', 'the run')} failed: {ev.get('reason', ev.get('status'))}"
    v = ev.get("metrics", {}).get(metric)
    if v is None:
        return None, ev.get("unavailable", {}).get(metric, f"metric {metric!r} not produced")
    return float(v), None


def _over(ev: dict, metric: str, how: str, common: list[str]) -> tuple[float | None, str | None]:
    """`metric` of `ev` over the robots `common` (a subset of its own)."""
    value, why = _plain(ev, metric)
    if value is None or set(common) == set(evaluated_robots(ev) or ()):
        return value, why
    metrics = ev["metrics"]
    if how == "team":
        key = f"{metric}_of.{subset_key(common)}"
        v = metrics.get(key)
        return (float(v), None) if v is not None else (None, f"{key} not in the evaluation")
    per = [metrics.get(f"{metric}.{r}") for r in common]
    if any(x is None for x in per):
        return None, f"{metric} of {', '.join(common)} not in the evaluation"
    return float(np.mean(per)), None


def paired(ev_a: dict, ev_b: dict, metric_a: str, metric_b: str | None = None) -> Paired:
    """The values of one seed's two runs compared like for like (module
    docstring); `metric_b` defaults to `metric_a`."""
    metric_b = metric_b or metric_a
    decl = lookup(metric_a)
    how = decl.over_robots if decl is not None and decl.name == metric_a else None
    ra, rb = evaluated_robots(ev_a), evaluated_robots(ev_b)
    if how is None or metric_a != metric_b:
        (a, why_a), (b, why_b) = _plain(ev_a, metric_a), _plain(ev_b, metric_b)
        why = why_a or why_b
        return Paired(None, None, None, why) if why else Paired(a, b, None, None)
    for ev, robots in ((ev_a, ra), (ev_b, rb)):
        if robots is None and ev.get("status") == "ok":
            return Paired(
                None, None, None, f"{ev.get('method', 'a run')}: the evaluation does not say which robots it covers"
            )
        if robots is None:
            return Paired(None, None, None, _plain(ev, metric_a)[1])
    assert ra is not None and rb is not None
    common = [r for r in ra if r in rb]
    fewest = 2 if how == "team" else 1
    if len(common) < fewest:
        return Paired(
            None,
            None,
            tuple(common),
            f"fewer than {fewest} robots in both results ({_robots(ev_a, ra)}; {_robots(ev_b, rb)})",
        )
    (a, why_a), (b, why_b) = _over(ev_a, metric_a, how, common), _over(ev_b, metric_b, how, common)
    why = why_a or why_b
    return Paired(None, None, tuple(common), why) if why else Paired(a, b, tuple(common), None)


def _robots(ev: dict, robots: list[str]) -> str:
    return f"{ev.get('method', 'a run')}: {', '.join(robots) or 'none'}"


def coverage(runs: dict[int, dict], seeds: list[int]) -> str:
    """How many of the dataset's robots a method's result covers over
    `seeds`, e.g. "3/3 in 18 seeds, 2/3 in 2 (4, 9)"."""
    counts: dict[str, list[int]] = {}
    for s in seeds:
        ev = runs.get(s, {})
        robots = ev.get("robots")
        shown = f"{len(robots['in_result'])}/{len(robots['dataset'])}" if robots else "n/a"
        counts.setdefault(shown, []).append(s)
    parts = []
    for shown, ss in sorted(counts.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        which = "" if len(ss) == len(seeds) or len(ss) > 5 else f" ({', '.join(map(str, ss))})"
        parts.append(f"{shown} in {len(ss)} seed{'s' if len(ss) != 1 else ''}{which}")
    return ", ".join(parts)


def left_out_text(left: dict[int, str], of: int) -> str:
    """ "2 of 20 seeds (4, 9: why)": the seeds not comparable, each reason once."""
    by_reason: dict[str, list[int]] = {}
    for s, why in sorted(left.items()):
        by_reason.setdefault(why, []).append(s)
    said = "; ".join(f"{', '.join(map(str, ss))}: {why}" for why, ss in by_reason.items())
    return f"{len(left)} of {of} seeds ({said})"
