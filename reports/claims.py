"""Evaluate the claims of `claims.yaml` against per-seed metrics.

Verdicts: "reproduced", "not reproduced" or "not evaluated", always with
the reason; a claim whose method or metric is missing is never given a
value."""
from __future__ import annotations

from pathlib import Path

import jsonschema
import numpy as np
import yaml

from .statistics import summarize

CLAIMS_PATH = Path(__file__).resolve().parent / "claims.yaml"

CLAIM_SCHEMA = {
    "type": "array",
    "items": {
        "type": "object",
        "required": ["id", "paper", "source", "dataset", "measure", "paper_value", "decision", "meaning"],
        "properties": {
            "id": {"type": "string", "pattern": "^[a-z0-9_]+$"},
            "source": {"type": "object", "required": ["file", "quote"]},
            "measure": {
                "oneOf": [
                    {"type": "object", "required": ["kind", "numerator", "denominator"],
                     "properties": {"kind": {"const": "ratio"}}},
                    {"type": "object", "required": ["kind", "metric"], "properties": {"kind": {"const": "value"}}},
                ]
            },
            "paper_value": {"type": ["number", "null"]},
            "decision": {"type": "object", "minProperties": 1, "maxProperties": 1,
                         "properties": {"below": {"type": "number"}, "above": {"type": "number"}},
                         "additionalProperties": False},
        },
    },
}


def load_claims(path: Path = CLAIMS_PATH) -> list[dict]:
    claims = yaml.safe_load(path.read_text())
    jsonschema.validate(claims, CLAIM_SCHEMA)
    return claims


def _split(ref: str) -> tuple[str, str]:
    method, _, metric = ref.partition(".")
    return method, metric


def _series(per_seed: dict, dataset: str, ref: str):
    """Per-seed values {seed: value} of "<method>.<metric>" on dataset, or a reason."""
    method, metric = _split(ref)
    runs = per_seed.get(dataset, {}).get(method)
    if runs is None:
        return None, f"method {method!r} was not run on {dataset!r} (not implemented yet or not configured)"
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


def evaluate_claim(claim: dict, per_seed: dict) -> dict:
    rec = {"id": claim["id"], "paper_value": claim["paper_value"], "measured": None,
           "ci95_low": None, "ci95_high": None, "n_seeds": 0, "verdict": "not evaluated", "reason": ""}
    m = claim["measure"]
    if m["kind"] == "ratio":
        num, why_n = _series(per_seed, claim["dataset"], m["numerator"])
        den, why_d = _series(per_seed, claim["dataset"], m["denominator"])
        if num is None or den is None:
            rec["reason"] = "; ".join(w for w in (why_n, why_d) if w)
            return rec
        seeds = sorted(set(num) & set(den))
        values = [num[s] / den[s] for s in seeds if den[s] != 0]
    else:
        series, why = _series(per_seed, claim["dataset"], m["metric"])
        if series is None:
            rec["reason"] = why
            return rec
        values = [series[s] for s in sorted(series)]
    s = summarize(values)
    if s is None:
        rec["reason"] = "no finite per-seed value"
        return rec
    rec |= {"measured": s.mean, "ci95_low": s.ci95_low, "ci95_high": s.ci95_high, "n_seeds": s.n}
    (side, threshold), = claim["decision"].items()
    inside = s.ci95_high < threshold if side == "below" else s.ci95_low > threshold
    opposite = s.ci95_low >= threshold if side == "below" else s.ci95_high <= threshold
    if inside:
        rec["verdict"] = "reproduced"
        rec["reason"] = f"95% CI [{s.ci95_low:.4g}, {s.ci95_high:.4g}] lies {side} {threshold:g}"
    else:
        rec["verdict"] = "not reproduced"
        where = "on the wrong side of" if opposite else "straddles"
        rec["reason"] = f"95% CI [{s.ci95_low:.4g}, {s.ci95_high:.4g}] {where} {threshold:g} (needed {side})"
    if s.n == 1:
        rec["reason"] += "; one seed only, no spread estimated"
    elif s.std == 0.0:
        rec["reason"] += (f"; identical over the {s.n} seeds (the method is deterministic on this one "
                          "realisation of the data), so the interval carries no sampling spread")
    return rec


def evaluate_claims(per_seed: dict, claims: list[dict] | None = None) -> list[dict]:
    return [evaluate_claim(c, per_seed) for c in (claims if claims is not None else load_claims())]


def verdict_keys(records: list[dict], claims: list[dict] | None = None) -> dict[str, str]:
    """The claims' verdicts as flat `metrics.json` keys, so that the CI
    report diff fails when one changes: `claims.<id>.verdict`, or
    `claims.<id>.time.verdict` for a claim measured on wall-clock times,
    whose verdict moves with the machine's load like every `time.*` key."""
    measures = {c["id"]: c["measure"] for c in (claims if claims is not None else load_claims())}

    def timed(claim_id: str) -> bool:
        m = measures.get(claim_id, {})
        refs = [m.get("metric"), m.get("numerator"), m.get("denominator")]
        return any(_split(r)[1].startswith("time.") for r in refs if r)

    return {f"claims.{r['id']}.{'time.' if timed(r['id']) else ''}verdict": r["verdict"] for r in records}
