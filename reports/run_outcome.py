"""What went wrong in a run, from its evaluation (docs/evaluation.md, "Report
and claims"): a gross wrong merge committed, a robot left
out of the result, the run itself failing, or none of these.

A merge is gross when its relative pose is more than `GROSS_TRANS_M` or
`GROSS_ROT_DEG` off the truth: the kind no drift explains, the merge
benchmark's own class (`tests/benchmarks/bench_merge_decisions.py` reads
these constants). Failures are counted over the runs of a method, each with
its exact binomial 95 % interval, so that a method that fails now and then
is never summarised by a mean that describes neither its good runs nor its
bad ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mrslam.evaluation.statistics import binomial_ci

GROSS_TRANS_M = 1.0
GROSS_ROT_DEG = 5.0
FAILURES = ("gross_wrong_merge", "robot_left_out", "run_failed")
# counted beside the failures: a run whose merges cannot be checked against
# the truth is not known to be free of a gross wrong merge
COUNTED = (*FAILURES, "merges_unchecked")
FAILURE_WORDS = {
    "gross_wrong_merge": "a gross wrong merge (beyond 1 m or 5 degrees of the truth)",
    "robot_left_out": "a robot left out of the result",
    "run_failed": "a failed run",
    "merges_unchecked": "merges that cannot be checked against the truth",
}


@dataclass(frozen=True)
class Outcome:
    gross_wrong_merge: tuple[str, ...] = ()  # the robots merged grossly wrong
    robot_left_out: tuple[str, ...] = ()
    run_failed: str | None = None  # the reason
    merges_unchecked: str | None = None  # why the run's merges have no error against the truth

    @property
    def failures(self) -> tuple[str, ...]:
        return tuple(f for f in FAILURES if getattr(self, f))


def is_gross(trans_m: float | None, rot_rad: float | None) -> bool:
    """Whether a merge's errors are gross; a non-finite error counts as
    gross (a merge nobody can place is not a good one)."""
    values = [x for x in (trans_m, rot_rad) if x is not None]
    if any(not math.isfinite(x) for x in values):
        return True
    return (trans_m is not None and trans_m > GROSS_TRANS_M) or (
        rot_rad is not None and rot_rad > math.radians(GROSS_ROT_DEG)
    )


def outcome(evaluation: dict) -> Outcome:
    if evaluation.get("status") != "ok":
        return Outcome(run_failed=evaluation.get("reason") or evaluation.get("status", "failed"))
    metrics = evaluation.get("metrics", {})
    robots = sorted({k.rsplit(".", 1)[1] for k in metrics if k.startswith(("merge_trans_error.", "merge_rot_error."))})
    gross = tuple(
        r for r in robots if is_gross(metrics.get(f"merge_trans_error.{r}"), metrics.get(f"merge_rot_error.{r}"))
    )
    left_out = tuple(evaluation.get("robots", {}).get("left_out", ()))
    # the merge-error family is null, with its reason, when the run merged
    # but its errors cannot be measured (no robot whose start is the common frame)
    unchecked = (
        evaluation.get("unavailable", {}).get("merge_trans_error", "no reason given")
        if "merge_trans_error" in metrics and metrics["merge_trans_error"] is None
        else None
    )
    return Outcome(gross_wrong_merge=gross, robot_left_out=left_out, merges_unchecked=unchecked)


def tally(runs: dict[int, dict], seeds: list[int] | None = None) -> dict:
    """Per counted kind (`COUNTED`) over the runs of one method on one
    dataset (of `seeds`, default all): {"runs": n, kind: {"n", "seeds", "ci95"}}."""
    seeds = sorted(runs) if seeds is None else [s for s in seeds if s in runs]
    out: dict = {"runs": len(seeds)}
    outcomes = {s: outcome(runs[s]) for s in seeds}
    for kind in COUNTED:
        hit = [s for s in seeds if getattr(outcomes[s], kind)]
        out[kind] = {"n": len(hit), "seeds": hit, "ci95": list(binomial_ci(len(hit), len(seeds)))}
    return out


def describe(tallies: dict[str, dict]) -> str:
    """One sentence per method with failures, or ''."""
    parts = []
    for method, t in tallies.items():
        said = [
            f"{FAILURE_WORDS[k]} in {t[k]['n']} of {t['runs']} runs"
            f" (95% CI {100 * t[k]['ci95'][0]:.0f}-{100 * t[k]['ci95'][1]:.0f}%)"
            for k in COUNTED
            if t[k]["n"]
        ]
        if said:
            parts.append(f"{method} has " + " and ".join(said))
    return "; ".join(parts)
