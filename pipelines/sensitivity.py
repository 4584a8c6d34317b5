"""The variant datasets of a sensitivity study (`sensitivity:` in a workflow
configuration; docs/evaluation.md, "Report and claims").

    sensitivity:
      claim: hybrid_trajectory_error_vs_howard   # of reports/claims.yaml
      dataset: vicon_lab          # a simulated dataset
      detector_noise: [0, 1, 2]   # multiples of its detector's range and heading sd
      glimpse: [true, false]      # false: no detection before meeting_s
      meeting_s: 45

gives one variant per (noise, glimpse), named `<dataset>_det<noise>` with
`_noglimpse` for glimpse false (`0.5` written `0p5`): datasets in their own
right, generated from the base dataset's scenario (`simulator.variation`).
"""

from __future__ import annotations


def _number(x: float) -> str:
    text = f"{float(x):g}"
    return text.replace(".", "p").replace("-", "m")


def variant_name(dataset: str, noise: float, glimpse: bool) -> str:
    return f"{dataset}_det{_number(noise)}" + ("" if glimpse else "_noglimpse")


def variants(spec: dict | None) -> dict[str, dict]:
    """{variant name: {"of": base dataset, "claim": claim id,
    "detector_noise": x, "detector_off_before_s": t, "glimpse": bool}}, in
    the study's order."""
    if not spec:
        return {}
    out = {}
    for glimpse in spec["glimpse"]:
        for noise in spec["detector_noise"]:
            out[variant_name(spec["dataset"], noise, glimpse)] = {
                "of": spec["dataset"],
                "claim": spec["claim"],
                "detector_noise": float(noise),
                "detector_off_before_s": 0.0 if glimpse else float(spec["meeting_s"]),
                "glimpse": bool(glimpse),
            }
    return out


def variation(point: dict) -> dict[str, float]:
    """The `simulator.Variation` keys of a variant."""
    return {"detector_noise": point["detector_noise"], "detector_off_before_s": point["detector_off_before_s"]}
