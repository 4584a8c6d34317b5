"""Evaluate the claims of `claims.yaml` against per-seed metrics (README,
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
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import yaml

from .metric_registry import lookup
from .statistics import half_width, seeds_needed, summarize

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
                raise ValueError(f"{path}: claim {claim['id']}: {ref!r} names no metric of reports/metric_registry.py")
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


def _series(per_seed: dict, dataset: str, ref: str):
    """Per-seed values {seed: value} of "<method>.<metric>" on dataset, or a reason."""
    method, metric = _split(ref)
    if dataset not in per_seed:
        return None, f"{dataset} was not run (not configured, or its files are not in the data root)"
    runs = per_seed[dataset].get(method)
    if runs is None:
        return None, f"method {method!r} was not run on {dataset}"
    values, why = {}, None
    for seed, ev in runs.items():
        if ev.get("status") != "ok":
            why = ev.get("reason", ev.get("status"))
            continue
        v = ev["metrics"].get(metric)
        if v is None:
            why = ev.get("unavailable", {}).get(metric, f"metric {metric!r} not produced")
            continue
        values[seed] = v
    if not values:
        return None, f"{method}.{metric} on {dataset}: {why or 'no runs'}"
    return values, None


def _realisations(per_seed: dict, dataset: str, refs: list[str], seeds: list[int]) -> int:
    runs = per_seed.get(dataset, {}).get(_split(refs[0])[0], {})
    return len({runs[s].get("realisation", 1) for s in seeds if s in runs})


def _per_seed_values(claim: dict, per_seed: dict, dataset: str):
    """({seed: value}, None) with the claim's measure per seed, or (None, reason)."""
    m = claim["measure"]
    if m["kind"] == "value":
        return _series(per_seed, dataset, m["metric"])
    num, why_n = _series(per_seed, dataset, m["numerator"])
    den, why_d = _series(per_seed, dataset, m["denominator"])
    if num is None or den is None:
        return None, "; ".join(dict.fromkeys(w for w in (why_n, why_d) if w))
    seeds = sorted(set(num) & set(den))
    if not seeds:
        return None, "no seed has both the numerator and the denominator"
    return {s: num[s] / den[s] if den[s] != 0 else float("nan") for s in seeds}, None


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def decide(values: list[float], side: str, threshold: float, log: bool) -> dict:
    """The verdict rule on per-seed values (the module docstring): the
    summary, effect and power figures of one (claim, dataset)."""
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
        "seeds_needed": seeds_needed(effect, s.std) if s.n > 1 else None,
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


def evaluate_on(claim: dict, per_seed: dict, dataset: str) -> dict:
    """The record of `claim` on one dataset."""
    rec = {"id": claim["id"], "dataset": dataset, "paper_value": claim["paper_value"], "n_realisations": 0}
    values, why = _per_seed_values(claim, per_seed, dataset)
    ((side, threshold),) = claim["decision"].items()
    if values is None:
        return rec | decide([], side, threshold, scale(claim) == "log") | {"verdict": NOT_EVALUATED, "reason": why}
    seeds = sorted(values)
    rec |= decide([values[s] for s in seeds], side, threshold, scale(claim) == "log")
    rec["n_realisations"] = _realisations(per_seed, dataset, _refs(claim), seeds)
    beside = {}
    for label, ref in claim.get("beside", {}).items():
        series, _ = _series(per_seed, dataset, ref)
        beside[label] = None if series is None else float(np.mean(list(series.values())))
    rec["beside"] = beside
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
        "overall": overall(claim, rows),
        "datasets": rows,
    }


def evaluate_claims(per_seed: dict, claims: list[dict] | None = None) -> list[dict]:
    return [evaluate_claim(c, per_seed) for c in (claims if claims is not None else load_claims())]


def verdict_keys(records: list[dict]) -> dict[str, str]:
    """The verdicts as flat `metrics.json` keys, so that the CI report diff
    fails when one changes: `claims.<id>.verdict` (overall) and
    `claims.<id>.<dataset>.verdict`; and `claims.<id>.machine_dependent`
    ("yes" for a timing claim: even its CPU time moves with the machine, so
    the diff lets such a verdict move to or from inconclusive, README
    "CI report diff")."""
    out = {}
    for r in records:
        out[f"claims.{r['id']}.verdict"] = r["overall"]["verdict"]
        out[f"claims.{r['id']}.machine_dependent"] = "yes" if r["machine_dependent"] else "no"
        for row in r["datasets"]:
            out[f"claims.{r['id']}.{row['dataset']}.verdict"] = row["verdict"]
    return out
