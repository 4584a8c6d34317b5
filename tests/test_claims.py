"""The verdict rule of reports/claims.py: three verdicts, log-scale ratios
paired by seed, effect size and seeds needed, one row per (claim, dataset)
and an overall line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrslam.reports import render
from mrslam.reports.claims import decide, evaluate_claim, verdict_keys
from mrslam.reports.statistics import seeds_needed, t_test_power

CLAIM = {
    "id": "acc",
    "paper": "P",
    "source": {"file": "p.txt", "quote": "A is 3.5% better than B."},
    "datasets": ["d1", "d2", "d3"],
    "measure": {"kind": "ratio", "numerator": "a.err", "denominator": "b.err"},
    "paper_value": 0.965,
    "decision": {"below": 1.0},
    "meaning": "error of A over B",
}


def _ev(value, realisation=1, status="ok"):
    return {"status": status, "metrics": {"err": value}, "unavailable": {}, "realisation": realisation}


def _per_seed(pairs_by_dataset):
    """{dataset: [(a, b) per seed]} -> the evaluations structure."""
    out = {}
    for d, pairs in pairs_by_dataset.items():
        out[d] = {
            "a": {s: _ev(a, s) for s, (a, _) in enumerate(pairs, 1)},
            "b": {s: _ev(b, s) for s, (_, b) in enumerate(pairs, 1)},
        }
    return out


@pytest.mark.parametrize(
    "values, verdict",
    [
        ([0.90, 0.92, 0.91, 0.93, 0.89], "reproduced"),
        ([1.10, 1.12, 1.09, 1.11, 1.13], "contradicted"),
        ([0.80, 1.20, 0.95, 1.05, 1.00], "inconclusive"),
    ],
)
def test_each_of_the_three_verdicts(values, verdict):
    rec = decide(values, "below", 1.0, log=True)
    assert rec["verdict"] == verdict
    lo, hi = rec["ci95_low"], rec["ci95_high"]
    assert (hi < 1.0) == (verdict == "reproduced") and (lo > 1.0) == (verdict == "contradicted")


def test_one_seed_is_inconclusive_however_far_from_the_rule():
    rec = decide([0.5], "below", 1.0, log=True)
    assert rec["verdict"] == "inconclusive" and "one seed" in rec["reason"]
    assert rec["seeds_needed"] is None and rec["half_width"] is None


def test_zero_spread_decides_by_side_and_says_it_has_no_spread():
    rec = decide([2.0, 2.0, 2.0], "above", 1.0, log=True)
    assert rec["verdict"] == "reproduced" and rec["ci95_low"] == rec["ci95_high"] == pytest.approx(2.0)
    assert "no sampling spread" in rec["reason"] and rec["half_width"] == 0.0 and rec["seeds_needed"] == 2
    assert decide([1.0, 1.0], "above", 1.0, log=True)["verdict"] == "inconclusive"


def test_ratios_are_summarised_on_the_log_scale():
    """Ratios 1/4 and 4: geometric mean 1, while the mean of the ratios
    would be 2.125 and suggest the numerator is worse."""
    rec = decide([0.25, 4.0, 0.25, 4.0], "below", 1.0, log=True)
    assert rec["measured"] == pytest.approx(1.0) and rec["verdict"] == "inconclusive"
    logs = np.log([0.25, 4.0, 0.25, 4.0])
    assert rec["effect"] == pytest.approx(logs.mean())
    assert decide([0.25, 4.0, 0.25, 4.0], "below", 1.0, log=False)["measured"] == pytest.approx(2.125)
    # a non-positive ratio cannot be logged: left out and said so
    rec = decide([0.9, 0.91, 0.0, 0.92], "below", 1.0, log=True)
    assert rec["n_seeds"] == 3 and "left out" in rec["reason"]


def test_effect_interval_and_seeds_needed_follow_the_t_test():
    vals = [1.02, 0.99, 1.05, 0.97, 1.03, 1.01]
    rec = decide(vals, "below", 1.0, log=True)
    y = np.log(vals)
    assert rec["effect"] == pytest.approx(y.mean())
    lo, hi = rec["effect_ci95"]
    assert hi - lo == pytest.approx(2 * rec["half_width"])
    need = rec["seeds_needed"]
    sd = y.std(ddof=1)
    assert t_test_power(y.mean(), sd, need) >= 0.8 > t_test_power(y.mean(), sd, need - 1)
    assert str(need) in rec["reason"]


def test_seeds_needed_matches_the_textbook_value():
    # d = 0.5, two-sided alpha 0.05, 80 % power: 34 pairs (one-sample / paired t-test)
    assert seeds_needed(0.5, 1.0) == 34 and seeds_needed(-0.5, 1.0) == 34
    assert seeds_needed(0.0, 1.0) is None and seeds_needed(1.0, 0.0) == 2


def test_ratio_claims_pair_numerator_and_denominator_by_seed():
    """a = 0.9 b on every seed: the paired ratio is exactly 0.9 although the
    seeds' values vary a lot; unpaired seeds are left out."""
    b = [1.0, 3.0, 0.5, 2.0]
    per = _per_seed({"d1": [(0.9 * x, x) for x in b]})
    per["d1"]["a"][9] = _ev(5.0, 9)
    row = evaluate_claim(CLAIM, per)["datasets"][0]
    assert row["n_seeds"] == 4 and row["measured"] == pytest.approx(0.9) and row["verdict"] == "reproduced"
    assert row["n_realisations"] == 4


def test_one_row_per_dataset_and_an_overall_line():
    rng = np.random.default_rng(0)
    good = [(0.9 + 0.01 * rng.standard_normal(), 1.0) for _ in range(5)]
    bad = [(1.2 + 0.01 * rng.standard_normal(), 1.0) for _ in range(5)]
    res = evaluate_claim(CLAIM, _per_seed({"d1": good, "d2": good}))
    assert [r["dataset"] for r in res["datasets"]] == ["d1", "d2", "d3"]
    assert [r["verdict"] for r in res["datasets"]] == ["reproduced", "reproduced", "not evaluated"]
    assert "d3 was not run" in res["datasets"][2]["reason"]
    assert res["overall"]["verdict"] == "reproduced" and "2 of 3" in res["overall"]["reason"]
    mixed = evaluate_claim(CLAIM, _per_seed({"d1": good, "d2": bad}))
    assert mixed["overall"]["verdict"] == "inconclusive"
    assert mixed["overall"]["tally"] == {"reproduced": 1, "contradicted": 1, "inconclusive": 0, "not evaluated": 1}
    assert evaluate_claim(CLAIM, _per_seed({"d1": bad, "d2": bad}))["overall"]["verdict"] == "contradicted"
    assert evaluate_claim(CLAIM, {})["overall"]["verdict"] == "not evaluated"
    keys = verdict_keys([mixed])
    assert keys == {
        "claims.acc.verdict": "inconclusive",
        "claims.acc.d1.verdict": "reproduced",
        "claims.acc.d2.verdict": "contradicted",
        "claims.acc.d3.verdict": "not evaluated",
        "claims.acc.machine_dependent": "no",
    }


def test_the_report_shows_the_quote_every_row_and_the_overall_line(tmp_path):
    res = evaluate_claim(CLAIM, _per_seed({"d1": [(0.9, 1.0), (0.91, 1.0), (0.89, 1.0)]}))
    md = render.markdown({}, [res], {}, tmp_path, {})
    assert '> "A is 3.5% better than B."' in md
    rows = [line for line in md.splitlines() if line.startswith(("| d1 ", "| d2 ", "| d3 ", "| **overall"))]
    assert [r.split("|")[1].strip() for r in rows] == ["d1", "d2", "d3", "**overall**"]
    assert "| acc | **reproduced** | d1 reproduced, d2 not evaluated, d3 not evaluated |" in md
    html = render.to_html(md, tmp_path)
    assert "<blockquote>" in html and math.isfinite(res["datasets"][0]["measured"])
