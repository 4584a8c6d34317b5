"""The default merge rule's aliasing test (algorithms/map_merging/wall_evidence.py)
and the hybrid's use of it."""

import numpy as np
import pytest

from mrslam.algorithms.hybrid import method as hybrid_method
from mrslam.algorithms.interface import without_ground_truth
from mrslam.algorithms.map_merging import Hypothesis, MergeParams, MergeResult
from mrslam.algorithms.map_merging.alignment import Agreement
from mrslam.algorithms.map_merging.wall_evidence import WallEvidence, unaliased

from helpers.rbpf_world import room_dataset

P = MergeParams()


def hyp(x, confirmed, contradicted, acceptance=0.95):
    score = Agreement(acceptance, 900, 100, confirmed, walls_confirmed=confirmed, walls_contradicted=contradicted)
    return Hypothesis(transform=np.array([x, 0.0, 0.0]), score=score)


def test_the_log_ratio_rewards_confirmed_walls_and_punishes_contradicted_ones():
    ev = WallEvidence(contradiction_rate=0.1, chance_rate=0.3)
    assert ev.log_ratio(100, 0) == pytest.approx(100 * np.log(0.9 / 0.3))
    assert ev.log_ratio(100, 10) < ev.log_ratio(100, 0) < ev.log_ratio(200, 0)
    assert ev.log_ratio(30, 70) < 0  # mostly contradicted: worse than chance
    with pytest.raises(ValueError, match="chance_rate"):
        WallEvidence(contradiction_rate=0.4, chance_rate=0.3)


def test_a_best_without_a_near_rival_passes():
    ok, why = unaliased([hyp(0.0, 500, 10), hyp(5.0, 120, 60), hyp(0.2, 480, 12)], 0.7, P)
    assert ok and why == ""


def test_a_distinct_hypothesis_with_most_of_the_evidence_is_aliasing():
    # a shelf row further: nearly as many walls confirmed
    ok, why = unaliased([hyp(0.0, 500, 10), hyp(2.4, 420, 15)], 0.7, P)
    assert not ok and why.startswith("aliased: a distinct hypothesis has")
    assert unaliased([hyp(0.0, 500, 10), hyp(2.4, 420, 15)], 0.95, P)[0]  # the share decides


def test_the_best_by_omega_must_also_lead_by_walls():
    # relativePose's best (first) has fewer walls than a distinct one
    ok, why = unaliased([hyp(0.0, 300, 10, acceptance=0.97), hyp(3.0, 600, 20, acceptance=0.95)], 0.7, P)
    assert not ok and "more wall evidence" in why


def test_walls_no_better_than_chance_are_no_evidence():
    ok, why = unaliased([hyp(0.0, 30, 70)], 0.7, P)
    assert not ok and "chance" in why
    assert unaliased([], 0.7, P) == (False, "no hypothesis")


def test_the_hybrid_commits_the_first_unaliased_success_and_counts_the_refused(monkeypatch):
    """relativePose scripted: an aliased success (a rival as good), then a
    clear one. The literal rule merges the first; the default the second."""
    from mrslam.algorithms.hybrid import joint_filter

    cov = np.diag([0.02**2, 0.02**2, np.radians(0.5) ** 2])
    aliased = [hyp(25.0, 400, 10), hyp(27.4, 390, 12)]
    clear = [hyp(0.5, 450, 10), hyp(8.0, 100, 80)]

    def scripted(_a, _b, _p, _carried=()):
        hyps = aliased if scripted.calls == 0 else clear
        scripted.calls += 1
        return MergeResult(hyps[0].transform, cov, True, 0.95, "scripted", hyps)

    ds = room_dataset(robots=2, step=0.3)
    committed = {}
    for rule in ("literal", "evidence"):
        scripted.calls = 0
        monkeypatch.setattr(joint_filter, "relative_pose", scripted)
        res = hybrid_method.run(
            without_ground_truth(ds), {"particles": 4, "merge_interval_s": 1.0, "merge_rule": rule}, seed=0
        )
        committed[rule] = (res.merges[0].start_in_common, res.notes)
    np.testing.assert_allclose(committed["literal"][0], aliased[0].transform)
    np.testing.assert_allclose(committed["evidence"][0], clear[0].transform)
    assert any("1 success(es) refused as aliased" in n for n in committed["evidence"][1])
