"""Evaluate the claims of `claims.yaml` against per-seed metrics (docs/evaluation.md,
"Report and claims").

Each claim is evaluated on every dataset it applies to. On one dataset the
per-seed values (a ratio is paired: numerator and denominator of the same
seed, hence the same data realisation) are summarised on the claim's scale
(log for ratios) by the mean and its Student-t 95 % interval, and the
verdict is one of three:

- `reproduced`: the interval lies on the paper's side of the rule;
- `contradicted`: it lies on the other side;
- `inconclusive`: it straddles the rule (or there is one seed only).

A dataset where a method or metric is missing is `not evaluated`, with the
reason; it is never given a value. The overall verdict of a claim is
`reproduced` (or `contradicted`) when every dataset evaluated says so, and
`inconclusive` otherwise, with the tally.

Beside the verdict each row carries what a referee checks it against: the
pairs taken like for like (`like_for_like`) with the seeds not comparable
and each side's coverage, the failures of each method counted
(`run_outcome`), the summary over the seeds without a gross wrong merge,
and a distribution-free check of the same values (`rank_check`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import yaml

from mrslam.evaluation.metric_registry import lookup
from mrslam.evaluation.statistics import half_width, hodges_lehmann, seeds_needed, summarize

from . import like_for_like, run_outcome

CLAIMS_PATH = Path(__file__).resolve().parent / "claims.yaml"
VERDICTS = ("reproduced", "contradicted", "inconclusive")
NOT_EVALUATED = "not evaluated"

_REF = {"type": "string", "pattern": r"^[a-z][a-z0-9_]*\.[a-z0-9_.]+$"}
CLAIM_SCHEMA = {
    "type": "array",
    "items": {
        "type": "object",
        "additionalProperties": False,
        "required": ["id", "paper", "source", "datasets", "measure", "paper_value", "decision", "meaning"],
        "properties": {
            "id": {"type": "string", "pattern": "^[a-z0-9_]+$"},
            "paper": {"type": "string"},
            "source": {"type": "object", "required": ["file", "quote"]},
            "datasets": {
                "type": "array",
                "minItems": 1,
                "uniqueItems": True,
                "items": {"type": "string", "pattern": "^[a-z][a-z0-9_]{0,39}$"},
            },
            "measure": {
                "oneOf": [
                    {
                        "type": "object",
                        "additionalProperties": False,
                        "required": ["kind", "numerator", "denominator"],
                        "properties": {"kind": {"const": "ratio"}, "numerator": _REF, "denominator": _REF},
                    },
                    {
                        "type": "object",
                        "additionalProperties": False,
                        "required": ["kind", "metric"],
                        "properties": {
                            "kind": {"const": "value"},
                            "metric": _REF,
                            "scale": {"enum": ["linear", "log"]},
                        },
                    },
                ]
            },
            # metrics shown beside the measured one: {label: "<method>.<metric>"}
            "beside": {"type": "object", "additionalProperties": _REF},
            "paper_value": {"type": ["number", "null"]},
            "decision": {
                "type": "object",
                "minProperties": 1,
                "maxProperties": 1,
                "properties": {"below": {"type": "number"}, "above": {"type": "number"}},
                "additionalProperties": False,
            },
            "meaning": {"type": "string"},
            # where the method measured departs from the paper's algorithm, named on its rows
            "departure": {"type": "string"},
        },
    },
}


def load_claims(path: Path = CLAIMS_PATH) -> list[dict]:
    """The claims, checked against the schema; every metric they name must
    be declared in `metric_registry` (a typo would leave a claim "not
    evaluated" without saying why)."""
    claims = yaml.safe_load(path.read_text())
    jsonschema.validate(claims, CLAIM_SCHEMA)
    for claim in claims:
        for ref in _refs(claim) + list(claim.get("beside", {}).values()):
            if lookup(_split(ref)[1]) is None:
                raise ValueError(
                    f"{path}: claim {claim['id']}: {ref!r} names no metric of evaluation/metric_registry.py"
                )
    return claims


def _split(ref: str) -> tuple[str, str]:
    method, _, metric = ref.partition(".")
    return method, metric


def _refs(claim: dict) -> list[str]:
    m = claim["measure"]
    return [m["numerator"], m["denominator"]] if m["kind"] == "ratio" else [m["metric"]]


def scale(claim: dict) -> str:
    m = claim["measure"]
    return "log" if m["kind"] == "ratio" else m.get("scale", "linear")


def machine_dependent(claim: dict) -> bool:
    """Whether the claim's measure is a timing (or memory) metric, whose
    value depends on the machine it ran on."""
    return any(getattr(lookup(_split(ref)[1]), "volatile", False) for ref in _refs(claim))


def claim_runs(claims: list[dict]) -> set[tuple[str, str]]:
    """Every (dataset, method) whose runs a claim uses."""
    return {(d, _split(ref)[0]) for c in claims for d in c["datasets"] for ref in _refs(c)}


def _runs(per_seed: dict, dataset: str, method: str):
    """({seed: evaluation}, None) of a method on a dataset, or (None, reason)."""
    if dataset not in per_seed:
        return None, f"{dataset} was not run (not configured, or its files are not in the data root)"
    runs = per_seed[dataset].get(method)
    if runs is None:
        return None, f"method {method!r} was not run on {dataset}"
    return runs, None


def _series(per_seed: dict, dataset: str, ref: str):
    """Per-seed values {seed: value} of "<method>.<metric>" on dataset, or a reason."""
    method, metric = _split(ref)
    runs, why = _runs(per_seed, dataset, method)
    if runs is None:
        return None, why
    values = {}
    for seed, ev in runs.items():
        p = like_for_like.paired(ev, ev, metric)
        if p.reason is None:
            values[seed] = p.a
        else:
            why = p.reason
    if not values:
        return None, f"{method}.{metric} on {dataset}: {why or 'no runs'}"
    return values, None


def _realisations(per_seed: dict, dataset: str, refs: list[str], seeds: list[int]) -> int:
    runs = per_seed.get(dataset, {}).get(_split(refs[0])[0], {})
    return len({runs[s].get("realisation", 1) for s in seeds if s in runs})


def _methods(claim: dict) -> list[str]:
    return list(dict.fromkeys(_split(ref)[0] for ref in _refs(claim)))


def _per_seed_values(claim: dict, per_seed: dict, dataset: str):
    """(values, left, seeds, None): the claim's measure per seed {seed:
    value}, the seeds with no value {seed: reason} (a ratio of a team metric
    is like for like, `like_for_like`: a seed with too few common robots is
    one of them), every seed all its methods ran; or (None, None, None,
    reason)."""
    m = claim["measure"]
    runs = {}
    for method in _methods(claim):
        r, why = _runs(per_seed, dataset, method)
        if r is None:
            return None, None, None, why
        runs[method] = r
    seeds = sorted(set.intersection(*(set(r) for r in runs.values())))
    if not seeds:
        return None, None, None, "no seed has a run of every method the claim compares"
    values: dict[int, float] = {}
    left: dict[int, str] = {}
    for s in seeds:
        if m["kind"] == "value":
            method, metric = _split(m["metric"])
            ev = runs[method][s]
            p = like_for_like.paired(ev, ev, metric)
        else:
            (na, ma), (nb, mb) = _split(m["numerator"]), _split(m["denominator"])
            p = like_for_like.paired(runs[na][s], runs[nb][s], ma, mb)
        if p.reason is not None or p.a is None or p.b is None:
            left[s] = p.reason or "no value"
        elif m["kind"] == "value":
            values[s] = p.a
        else:
            values[s] = p.a / p.b if p.b != 0 else float("nan")
    if not values:
        why = next(iter(left.values()), "no runs")
        return None, None, None, f"no seed has a value ({_refs(claim)[0]} on {dataset}: {why})"
    return values, left, seeds, None


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def decide(values: list[float], side: str, threshold: float, log: bool, power: bool = True) -> dict:
    """The verdict rule on per-seed values (the module docstring): the
    summary, effect and power figures of one (claim, dataset). `power`
    False: no seeds-for-power figure (the values mix good runs and
    failures, and a power figure of a mixture describes neither)."""
    v = np.asarray(values, dtype=float)
    dropped = int(np.sum(~np.isfinite(v) | ((v <= 0) if log else False)))
    v = v[np.isfinite(v) & ((v > 0) if log else True)]
    out: dict[str, Any] = {
        "n_seeds": int(len(v)),
        "scale": "log" if log else "linear",
        "measured": None,
        "ci95_low": None,
        "ci95_high": None,
        "effect": None,
        "effect_ci95": None,
        "half_width": None,
        "seeds_needed": None,
    }
    if not len(v):
        return out | {
            "verdict": NOT_EVALUATED,
            "reason": "no finite per-seed value" + (" (a ratio needs positive values)" if log else ""),
        }
    y = np.log(v) if log else v
    rule = math.log(threshold) if log else threshold
    s = summarize(y)
    assert s is not None  # y is not empty and finite
    back = np.exp if log else (lambda x: x)
    effect = s.mean - rule
    hw = half_width(s.std, s.n) if s.n > 1 else None
    out |= {
        "measured": float(back(s.mean)),
        "ci95_low": float(back(s.ci95_low)),
        "ci95_high": float(back(s.ci95_high)),
        "effect": float(effect),
        "effect_ci95": [float(s.ci95_low - rule), float(s.ci95_high - rule)],
        "half_width": hw,
        "seeds_needed": seeds_needed(effect, s.std) if s.n > 1 and power else None,
    }
    what = "geometric mean" if log else "mean"
    interval = f"95% CI [{_fmt(back(s.ci95_low))}, {_fmt(back(s.ci95_high))}]"
    if s.n == 1:
        verdict, reason = "inconclusive", f"one seed only ({what} {_fmt(back(s.mean))}): no interval"
    else:
        paper_side = s.ci95_high < rule if side == "below" else s.ci95_low > rule
        other_side = s.ci95_low > rule if side == "below" else s.ci95_high < rule
        if paper_side:
            verdict, reason = "reproduced", f"{interval} lies {side} {threshold:g}"
        elif other_side:
            verdict, reason = "contradicted", f"{interval} lies on the other side of {threshold:g} (needed {side})"
        else:
            verdict, reason = "inconclusive", f"{interval} straddles {threshold:g}"
            need = out["seeds_needed"]
            if power:
                reason += (
                    f"; about {need} paired seeds would decide it at 80% power for the effect measured"
                    if need is not None
                    else "; the effect measured is too small to decide with any seed count"
                )
        if s.std == 0.0:
            reason += f"; identical over the {s.n} seeds, so the interval carries no sampling spread"
    if dropped:
        reason += f"; {dropped} seed(s) without a finite{' positive' if log else ''} value left out"
    return out | {"verdict": verdict, "reason": reason}


RANK_MIN_SEEDS = 6  # below this the signed-rank test rejects nothing at 5 %


def rank_check(values: list[float], side: str, threshold: float, log: bool) -> dict:
    """The distribution-free check of the same per-seed values: the
    Hodges-Lehmann estimate and the interval the Wilcoxon signed-rank test
    inverts (`statistics.hodges_lehmann`), on the claim's scale, and the
    verdict the same rule gives on it."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & ((v > 0) if log else True)]
    hl = hodges_lehmann(np.log(v) if log else v)
    if hl is None:
        return {"estimate": None, "ci95_low": None, "ci95_high": None, "n": 0, "verdict": NOT_EVALUATED}
    back = math.exp if log else (lambda x: x)
    rule = math.log(threshold) if log else threshold
    if side == "below":
        verdict = "reproduced" if hl.high < rule else "contradicted" if hl.low > rule else "inconclusive"
    else:
        verdict = "reproduced" if hl.low > rule else "contradicted" if hl.high < rule else "inconclusive"
    finite = math.isfinite(hl.low)
    return {
        "estimate": float(back(hl.estimate)),
        "ci95_low": float(back(hl.low)) if finite else None,
        "ci95_high": float(back(hl.high)) if finite else None,
        "n": hl.n,
        "verdict": verdict,
    }


def _failed_seeds(outcomes: dict[str, dict]) -> set[int]:
    """Seeds in which a method committed a gross wrong merge: the failures
    that make two modes of a sample. Robots left out are not among them:
    the comparison is over the robots both results cover already."""
    return {s for t in outcomes.values() for s in t["gross_wrong_merge"]["seeds"]}


def evaluate_on(claim: dict, per_seed: dict, dataset: str) -> dict:
    """The record of `claim` on one dataset (docs/evaluation.md, "Report and claims"):
    the verdict on every comparable seed, each method's failures counted
    with their intervals, each side's coverage, the seeds not comparable,
    the summary where no method failed, and the distribution-free check."""
    rec = {"id": claim["id"], "dataset": dataset, "paper_value": claim["paper_value"], "n_realisations": 0}
    values, left, paired_seeds, why = _per_seed_values(claim, per_seed, dataset)
    ((side, threshold),) = claim["decision"].items()
    log = scale(claim) == "log"
    if values is None:
        return rec | decide([], side, threshold, log) | {"verdict": NOT_EVALUATED, "reason": why}
    seeds = sorted(values)
    runs = {m: per_seed[dataset][m] for m in _methods(claim)}
    outcomes = {m: run_outcome.tally(r, paired_seeds) for m, r in runs.items()}
    failed = _failed_seeds(outcomes) & set(seeds)
    rec |= decide([values[s] for s in seeds], side, threshold, log, power=not failed)
    rec["n_realisations"] = _realisations(per_seed, dataset, _refs(claim), seeds)
    rec["outcomes"] = outcomes
    rec["coverage"] = {m: like_for_like.coverage(r, paired_seeds) for m, r in runs.items()}
    rec["not_comparable"] = {
        "n": len(left),
        "of": len(paired_seeds),
        "text": like_for_like.left_out_text(left, len(paired_seeds)) if left else "",
    }
    reasons = [rec["reason"]]
    if left:
        reasons.append(f"not comparable: {rec['not_comparable']['text']}")
    unpaired = sorted(set().union(*(set(r) for r in runs.values())) - set(paired_seeds))
    if unpaired:
        reasons.append(
            f"seeds {', '.join(map(str, unpaired))} were run by only some of {', '.join(runs)}: left out, unpaired"
        )
    rec["clean"] = None
    if failed:
        clean_seeds = [s for s in seeds if s not in failed]
        clean = decide([values[s] for s in clean_seeds], side, threshold, log)
        rec["clean"] = {k: clean[k] for k in ("n_seeds", "measured", "ci95_low", "ci95_high", "verdict", "reason")}
        rec["clean"]["seeds_needed"] = clean["seeds_needed"]
        what = "the ratio" if claim["measure"]["kind"] == "ratio" else "the value"
        reasons.append(
            run_outcome.describe(rec["outcomes"])
            + f"; where no method commits a gross wrong merge ({len(clean_seeds)} seeds) {what} is "
            + (
                f"{_fmt(clean['measured'])} [{_fmt(clean['ci95_low'])}, {_fmt(clean['ci95_high'])}], {clean['verdict']}"
                if clean["measured"] is not None
                else "not measured (no such seed)"
            )
        )
    elif any(t["robot_left_out"]["n"] for t in rec["outcomes"].values()):
        reasons.append(run_outcome.describe(rec["outcomes"]) + " (compared over the robots both cover)")
    rec["values"] = [[s, values[s]] for s in seeds]
    rec["failed_seeds"] = sorted(failed)
    rec["distribution_free"] = rank_check([values[s] for s in seeds], side, threshold, log)
    df = rec["distribution_free"]
    if df["ci95_low"] is None and df["n"]:
        reasons.append(f"the rank check cannot decide with {df['n']} seeds (it needs {RANK_MIN_SEEDS} or more)")
    elif df["verdict"] not in (rec["verdict"], NOT_EVALUATED):
        reasons.append(f"the distribution-free check (Wilcoxon signed-rank) says {df['verdict']}: the two disagree")
    rec["reason"] = "; ".join(reasons)
    beside = {}
    for label, ref in claim.get("beside", {}).items():
        series, _ = _series(per_seed, dataset, ref)
        beside[label] = None if series is None else float(np.mean(list(series.values())))
    rec["beside"] = beside
    if claim.get("departure"):
        rec["departure"] = claim["departure"]
    return rec


def overall(claim: dict, records: list[dict]) -> dict:
    """The claim across its datasets (module docstring)."""
    tally = {v: sum(r["verdict"] == v for r in records) for v in (*VERDICTS, NOT_EVALUATED)}
    evaluated = [r for r in records if r["verdict"] in VERDICTS]
    counts = ", ".join(f"{v} {n}" for v, n in tally.items() if n)
    if not evaluated:
        verdict = NOT_EVALUATED
    elif all(r["verdict"] == "reproduced" for r in evaluated):
        verdict = "reproduced"
    elif all(r["verdict"] == "contradicted" for r in evaluated):
        verdict = "contradicted"
    else:
        verdict = "inconclusive"
    reason = (
        f"on {len(evaluated)} of {len(records)} datasets evaluated: {counts}"
        if evaluated
        else "on no dataset: " + "; ".join(f"{r['dataset']}: {r['reason']}" for r in records)
    )
    return {"verdict": verdict, "reason": reason, "tally": tally}


def evaluate_claim(claim: dict, per_seed: dict, datasets: list[str] | None = None) -> dict:
    """One claim on each of `datasets` (default: those it applies to)."""
    rows = [evaluate_on(claim, per_seed, d) for d in (datasets or claim["datasets"])]
    return {
        "id": claim["id"],
        "paper": claim["paper"],
        "quote": claim["source"]["quote"],
        "source_file": claim["source"]["file"],
        "meaning": claim["meaning"],
        "paper_value": claim["paper_value"],
        "decision": claim["decision"],
        "scale": scale(claim),
        "machine_dependent": machine_dependent(claim),
        "departure": claim.get("departure"),
        "overall": overall(claim, rows),
        "datasets": rows,
    }


def evaluate_claims(per_seed: dict, claims: list[dict] | None = None) -> list[dict]:
    return [evaluate_claim(c, per_seed) for c in (claims if claims is not None else load_claims())]


def verdict_keys(records: list[dict]) -> dict[str, object]:
    """The verdicts as flat `metrics.json` keys, so that the CI report diff
    fails when one changes: `claims.<id>.verdict` (overall) and
    `claims.<id>.<dataset>.verdict`, with the runs of each method that
    failed (`claims.<id>.<dataset>.<method>.<failure>`) and the seeds not
    comparable (`...<dataset>.not_comparable`); and `claims.<id>.machine_dependent`
    ("yes" for a timing claim: even its CPU time moves with the machine, so
    the diff lets such a verdict move to or from inconclusive,
    docs/workflow.md, "CI report diff")."""
    out = {}
    for r in records:
        out[f"claims.{r['id']}.verdict"] = r["overall"]["verdict"]
        out[f"claims.{r['id']}.machine_dependent"] = "yes" if r["machine_dependent"] else "no"
        for row in r["datasets"]:
            key = f"claims.{r['id']}.{row['dataset']}"
            out[f"{key}.verdict"] = row["verdict"]
            # deterministic counts, so that the diff also fails when a failure appears or goes
            for method, t in (row.get("outcomes") or {}).items():
                for kind in run_outcome.COUNTED:
                    out[f"{key}.{method}.{kind}"] = t[kind]["n"]
            if row.get("not_comparable"):
                out[f"{key}.not_comparable"] = row["not_comparable"]["n"]
    return out
