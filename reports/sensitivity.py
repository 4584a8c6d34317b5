"""A sensitivity study of one claim over generated variants of a dataset
(`pipelines/sensitivity.py` makes them): the claim's verdict at every point,
and in which region of the varied quantities it is reproduced,
inconclusive or contradicted."""

from __future__ import annotations

from .claims import VERDICTS, evaluate_on


def study(claim: dict, per_seed: dict, variants: dict[str, dict]) -> dict:
    """{claim, dataset, points: [{variant, detector_noise, glimpse, record}]}
    for the variants that were run."""
    points = []
    for name, point in variants.items():
        if name not in per_seed:
            continue
        points.append(
            {
                "variant": name,
                "detector_noise": point["detector_noise"],
                "glimpse": point["glimpse"],
                "record": evaluate_on(claim, per_seed, name),
            }
        )
    base = next(iter(variants.values()))["of"] if variants else None
    return {
        "claim": claim["id"],
        "quote": claim["source"]["quote"],
        "dataset": base,
        "decision": claim["decision"],
        "paper_value": claim["paper_value"],
        "points": points,
        "regions": regions(points),
    }


def regions(points: list[dict]) -> list[str]:
    """One sentence per glimpse setting: the detector-noise levels at which
    the claim is reproduced, inconclusive and contradicted."""
    out = []
    for glimpse in sorted({p["glimpse"] for p in points}, reverse=True):
        mine = sorted((p for p in points if p["glimpse"] == glimpse), key=lambda p: p["detector_noise"])
        parts = []
        for verdict in (*VERDICTS, "not evaluated"):
            levels = [f"{p['detector_noise']:g}" for p in mine if p["record"]["verdict"] == verdict]
            if levels:
                parts.append(f"{verdict} at {', '.join(levels)}")
        what = "with the glimpse before the meeting" if glimpse else "without a glimpse before the meeting"
        out.append(f"{what} (detector noise as a multiple of the default): " + "; ".join(parts))
    return out
