"""The verdict rule of reports/claims.py: three verdicts, log-scale ratios
paired by seed, effect size and seeds needed, one row per (claim, dataset)
and an overall line."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from mrslam.evaluation.statistics import binomial_ci, hodges_lehmann, seeds_needed, t_test_power
from mrslam.reports import render, render_html, run_outcome
from mrslam.reports.claims import decide, evaluate_claim, load_claims, verdict_keys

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
    assert {k: v for k, v in keys.items() if k.endswith(("verdict", "machine_dependent"))} == {
        "claims.acc.verdict": "inconclusive",
        "claims.acc.d1.verdict": "reproduced",
        "claims.acc.d2.verdict": "contradicted",
        "claims.acc.d3.verdict": "not evaluated",
        "claims.acc.machine_dependent": "no",
    }
    # the failure counts too, for the evaluated datasets
    assert keys["claims.acc.d1.a.gross_wrong_merge"] == 0 and keys["claims.acc.d2.b.robot_left_out"] == 0
    assert keys["claims.acc.d1.not_comparable"] == 0 and not any(
        k.startswith("claims.acc.d3.") for k in keys if "verdict" not in k
    )


def test_the_report_shows_the_quote_every_row_and_the_overall_line(tmp_path):
    res = evaluate_claim(CLAIM, _per_seed({"d1": [(0.9, 1.0), (0.91, 1.0), (0.89, 1.0)]}))
    md = render.markdown({}, [res], {}, tmp_path, {})
    assert '> "A is 3.5% better than B."' in md
    rows = [line for line in md.splitlines() if line.startswith(("| d1 ", "| d2 ", "| d3 ", "| **overall"))]
    assert [r.split("|")[1].strip() for r in rows] == ["d1", "d2", "d3", "**overall**"]
    assert "| acc | **reproduced** | d1 reproduced, d2 not evaluated, d3 not evaluated |" in md
    html = render_html.to_html(md, tmp_path)
    assert "<blockquote>" in html and math.isfinite(res["datasets"][0]["measured"])


# ------------------------------------------------------------------ failures counted, not averaged


def _merged(err, trans_error, robots=("robot1", "robot2")):
    """An evaluation of a run that merged robot2 `trans_error` m off the truth."""
    return {
        "status": "ok",
        "metrics": {"err": err, "merge_trans_error.robot2": trans_error, "merge_rot_error.robot2": 0.01},
        "unavailable": {},
        "robots": {"dataset": list(robots), "in_result": list(robots), "left_out": [], "frame": "common"},
    }


def _two_modes():
    """11 seeds where A merges well (0.92-0.97 of B) and 9 where it merges
    10-15 m off the truth (a team error 150-250 times B's)."""
    rng = np.random.default_rng(3)
    good = [_merged(0.1 * x, 0.05) for x in rng.uniform(0.92, 0.97, 11)]
    bad = [_merged(x, t) for x, t in zip(rng.uniform(15, 25, 9), rng.uniform(10, 15, 9), strict=True)]
    a = {s: ev | {"realisation": s} for s, ev in enumerate(good + bad, 1)}
    b = {s: _merged(0.1, 0.02) | {"realisation": s} for s in a}
    return {"d1": {"a": a, "b": b}}


def test_outcome_classes_from_a_committed_wrong_merge():
    assert run_outcome.outcome(_merged(0.1, 0.5)).failures == ()
    assert run_outcome.outcome(_merged(0.1, 1.5)).gross_wrong_merge == ("robot2",)
    rot = _merged(0.1, 0.1)
    rot["metrics"]["merge_rot_error.robot2"] = np.radians(6.0)
    assert run_outcome.outcome(rot).failures == ("gross_wrong_merge",)
    left = _merged(0.1, 0.1, robots=("robot1", "robot2"))
    left["robots"] |= {"dataset": ["robot1", "robot2", "robot3"], "left_out": ["robot3"]}
    assert run_outcome.outcome(left).failures == ("robot_left_out",)
    assert run_outcome.outcome({"status": "failed", "reason": "boom"}).run_failed == "boom"
    t = run_outcome.tally({1: _merged(0.1, 3.0), 2: _merged(0.1, 0.1), 3: left})
    assert t["runs"] == 3 and t["gross_wrong_merge"]["n"] == 1 and t["gross_wrong_merge"]["seeds"] == [1]
    assert t["robot_left_out"]["seeds"] == [3]
    lo, hi = t["gross_wrong_merge"]["ci95"]
    assert (lo, hi) == pytest.approx(binomial_ci(1, 3))


def test_binomial_interval_is_clopper_pearson():
    # 9 of 20: the exact interval of the textbooks, 0.2306-0.6847
    assert binomial_ci(9, 20) == pytest.approx((0.2306, 0.6847), abs=1e-4)
    assert binomial_ci(0, 20)[0] == 0.0 and binomial_ci(20, 20)[1] == 1.0


def test_hodges_lehmann_interval_inverts_the_signed_rank_test():
    # n = 10: the signed-rank statistic's lower 2.5 % critical value is 8,
    # so the interval runs from the 9th smallest to the 9th largest of the
    # 55 Walsh averages
    v = np.array([1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30, 0.90])
    i, j = np.triu_indices(10)
    walsh = np.sort((v[i] + v[j]) / 2)
    hl = hodges_lehmann(v)
    assert hl.estimate == pytest.approx(np.median(walsh))
    assert (hl.low, hl.high) == (walsh[8], walsh[46])
    assert np.isinf(hodges_lehmann(v[:5]).low)  # n = 5: no value can be rejected at 95 %
    # a value outside the interval is rejected by scipy's exact two-sided test at 5 %, one inside is not
    for end, out in ((hl.high, 1e-6), (hl.low, -1e-6)):
        assert stats.wilcoxon(v - (end + out)).pvalue < 0.05 < stats.wilcoxon(v - (end - out)).pvalue


def test_two_modes_are_counted_summarised_twice_and_checked_without_a_distribution():
    claim = CLAIM | {"datasets": ["d1"]}
    rec = evaluate_claim(claim, _two_modes())["datasets"][0]
    assert rec["outcomes"]["a"]["gross_wrong_merge"]["n"] == 9 and rec["outcomes"]["b"]["gross_wrong_merge"]["n"] == 0
    assert rec["outcomes"]["a"]["gross_wrong_merge"]["ci95"] == pytest.approx(binomial_ci(9, 20))
    # over every seed: the mixture; where neither side fails: A is better
    assert rec["n_seeds"] == 20 and rec["verdict"] == "contradicted" and rec["seeds_needed"] is None
    assert rec["clean"]["n_seeds"] == 11 and rec["clean"]["verdict"] == "reproduced"
    assert 0.92 < rec["clean"]["measured"] < 0.97
    assert "a has a gross wrong merge (beyond 1 m or 5 degrees of the truth) in 9 of 20 runs" in rec["reason"]
    assert "where no method commits a gross wrong merge (11 seeds) the ratio is" in rec["reason"]
    # the distribution-free check of the same 20 log ratios: its centre lies in neither mode's extreme
    # the rank check over the same 20 seeds straddles the rule where the t-interval does not
    df = rec["distribution_free"]
    assert df["n"] == 20 and df["verdict"] == "inconclusive" and df["ci95_low"] < 1.0 < df["ci95_high"]
    assert "says inconclusive: the two disagree" in rec["reason"]
    row = render.claim_table({"datasets": [rec]})[0]
    assert row["failures"].startswith("a: gross wrong merge 9/20 [23-68%], robot left out 0/20")
    assert row["clean"].endswith("n=11, reproduced")


def test_the_t_and_rank_verdicts_disagreeing_is_said():
    # one large outlier against 19 small improvements: the mean of the logs is
    # pulled across the rule, the rank check is not
    values = [0.95, 0.96, 0.94, 0.95, 0.97, 0.96, 0.95, 0.94, 0.96, 0.93] * 2
    values[-1] = 30.0
    per_seed = {
        "d1": {"a": {s: _ev(v, s) for s, v in enumerate(values, 1)}, "b": {s: _ev(1.0, s) for s in range(1, 21)}}
    }
    rec = evaluate_claim(CLAIM | {"datasets": ["d1"]}, per_seed)["datasets"][0]
    assert rec["verdict"] == "inconclusive" and rec["distribution_free"]["verdict"] == "reproduced"
    assert "the distribution-free check (Wilcoxon signed-rank) says reproduced: the two disagree" in rec["reason"]
    assert rec["clean"] is None  # no failure: one summary


def test_the_claim_figure_shows_every_seed_and_the_page_embeds_it(tmp_path):
    from mrslam.reports import figures

    res = evaluate_claim(CLAIM | {"datasets": ["d1"]}, _two_modes())
    row = res["datasets"][0]
    assert len(row["values"]) == 20 and len(row["failed_seeds"]) == 9
    path = figures.claim_seeds(tmp_path / "figures" / render.CLAIM_FIGURE.format(id=res["id"]), res)
    assert path is not None and path.read_bytes()[:4] == b"\x89PNG"
    html = render_html.html_page({}, [res], {}, tmp_path, {})
    assert 'id="figure-claim-acc"' in html and "data:image/png;base64," in html
    assert "![claim_acc](figures/claim_acc.png)" in render.markdown({}, [res], {}, tmp_path, {})
    not_run = evaluate_claim(CLAIM | {"datasets": ["d9"]}, _two_modes())
    assert figures.claim_seeds(tmp_path / "none.png", not_run) is None


def test_a_mixture_gives_no_power_figure_and_the_rank_check_says_when_it_cannot_decide():
    """Failures in a straddling sample: no "seeds would decide it" for the
    mixture; with 4 seeds the rank check cannot decide and says so."""
    per_seed = _two_modes()
    a = per_seed["d1"]["a"]
    for s in range(12, 19):  # two bad seeds left: the mixture straddles the rule
        a[s] = _merged(0.1 * 0.95, 0.05) | {"realisation": s}
    rec = evaluate_claim(CLAIM | {"datasets": ["d1"]}, per_seed)["datasets"][0]
    assert rec["verdict"] == "inconclusive" and rec["seeds_needed"] is None
    assert "would decide it" not in rec["reason"] and rec["clean"]["seeds_needed"] is not None
    few = {"d1": {m: {s: ev for s, ev in runs.items() if s <= 4} for m, runs in _two_modes()["d1"].items()}}
    rec = evaluate_claim(CLAIM | {"datasets": ["d1"]}, few)["datasets"][0]
    assert rec["distribution_free"]["ci95_low"] is None
    assert "the rank check cannot decide with 4 seeds (it needs 6 or more)" in rec["reason"]
    assert "disagree" not in rec["reason"]


def test_a_failed_run_and_a_seed_one_side_lacks_are_counted_not_dropped():
    per_seed = _two_modes()
    failed = {"method": "a", "status": "failed", "reason": "out of memory", "metrics": {}, "unavailable": {}}
    per_seed["d1"]["a"][5] = failed
    del per_seed["d1"]["b"][20]
    rec = evaluate_claim(CLAIM | {"datasets": ["d1"]}, per_seed)["datasets"][0]
    assert rec["n_seeds"] == 18 and rec["outcomes"]["a"]["run_failed"]["n"] == 1
    assert rec["not_comparable"]["text"] == "1 of 19 seeds (5: a failed: out of memory)"
    assert "seeds 20 were run by only some of a, b: left out, unpaired" in rec["reason"]
    assert "failed 1/19" in render.claim_table({"datasets": [rec]})[0]["failures"]


def test_both_hybrid_variants_carry_the_hybrids_claims_and_the_default_names_its_departure(tmp_path):
    claims = {c["id"]: c for c in load_claims()}
    pairs = [
        ("hybrid_trajectory_error_vs_howard", "hybrid_default_trajectory_error_vs_howard"),
        ("hybrid_batch_update_time", "hybrid_default_batch_update_time"),
        ("howard_integration_time", "howard_integration_time_vs_hybrid_default"),
    ]
    for literal, default in pairs:
        a, b = claims[literal], claims[default]
        assert a["source"] == b["source"] and a["datasets"] == b["datasets"] and a["decision"] == b["decision"]
        refs = str(a["measure"]).replace("hybrid_literal.", "hybrid.")
        assert refs == str(b["measure"]) and "departure" not in a and "Algorithm 3" in b["departure"]
    res = evaluate_claim(claims["hybrid_default_trajectory_error_vs_howard"], {})
    md = "\n".join(render.claim_rows(res))
    assert (
        "Departs from the paper: merges checked for aliasing by wall evidence and robot sightings (not in Algorithm 3)"
        in md
    )
    html = render_html.html_page({}, [res], {}, tmp_path, {})
    assert html.count("departs from the paper: merges checked for aliasing") == 1  # the claims table's row
    assert "Departs from the paper: merges checked for aliasing" in html  # the claim's own rows
