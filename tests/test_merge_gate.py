"""The merge safeguard: a success merges only once a later attempt agrees."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mrslam.algorithms.hybrid.method import parse_params
from mrslam.algorithms.map_merging import MergeParams, recheck, relative_pose
from mrslam.algorithms.map_merging.confirmation import CHI2_3_999, MergeGate, mahalanobis2
from mrslam.algorithms.params import ParamError

from helpers.synthetic_maps import OFFICE, synthetic_map

COV = np.diag([0.05**2, 0.05**2, np.radians(1.0) ** 2])
T = np.array([3.0, -1.0, 0.5])


def test_paper_literal_commits_the_first_success():
    gate = MergeGate(confirmations=0)
    assert not gate.offer("b", False, T, COV, 10.0)
    assert gate.offer("b", True, T, COV, 20.0)


def test_a_success_waits_for_an_agreeing_one():
    gate = MergeGate(confirmations=1)
    assert not gate.offer("b", True, T, COV, 10.0)
    assert not gate.offer("b", False, T, COV, 20.0)  # a refusal leaves the candidate standing
    assert gate.offer("b", True, T + [0.05, 0.0, 0.01], COV, 30.0)
    assert gate.pending("b") is None


def test_a_disagreeing_success_replaces_the_candidate():
    gate = MergeGate(confirmations=1)
    wrong = np.array([25.0, 3.0, 0.5])  # rotation right, translation far off
    assert not gate.offer("b", True, wrong, COV, 10.0)
    assert not gate.offer("b", True, T, COV, 20.0)
    assert gate.rejected == 1
    np.testing.assert_allclose(gate.pending("b").transform, T)
    assert gate.offer("b", True, T, COV, 30.0)


def test_keys_are_independent_and_two_confirmations_need_two():
    gate = MergeGate(confirmations=2)
    assert not gate.offer("a+b", True, T, COV, 10.0)
    assert not gate.offer("a+c", True, -T, COV, 10.0)
    assert not gate.offer("a+b", True, T, COV, 20.0)
    assert gate.offer("a+b", True, T, COV, 30.0)
    assert gate.pending("a+c") is not None


def test_the_gate_is_the_mahalanobis_distance_under_both_covariances():
    # 0.3 m apart in x with sd 0.05 each: d^2 = 0.09 / 0.005 = 18 > 16.27
    far = T + [0.3, 0.0, 0.0]
    assert mahalanobis2(T, COV, far, COV) == pytest.approx(18.0)
    gate = MergeGate(confirmations=1, gate_chi2=CHI2_3_999)
    gate.offer("b", True, T, COV, 10.0)
    assert not gate.offer("b", True, far, COV, 20.0)
    # rotation wraps: -pi+e and pi-e are 2e apart
    a, b = np.array([0, 0, np.pi - 0.001]), np.array([0, 0, -np.pi + 0.001])
    assert mahalanobis2(a, COV, b, COV) < 1.0
    assert mahalanobis2(T, np.diag([np.inf] * 3), T, COV) == np.inf


def test_a_floor_widens_the_gate_for_maps_that_change_between_attempts():
    moved = T + [0.4, 0.2, np.radians(2.0)]  # 0.45 m: the drift of filter maps between two attempts
    tight = MergeGate(confirmations=1)
    tight.offer("b", True, T, COV, 10.0)
    assert not tight.offer("b", True, moved, COV, 20.0)
    loose = MergeGate(confirmations=1, floor_sd=(0.3, np.radians(3.0)))
    loose.offer("b", True, T, COV, 10.0)
    assert loose.offer("b", True, moved, COV, 20.0)
    far = MergeGate(confirmations=1, floor_sd=(0.3, np.radians(3.0)))
    far.offer("b", True, T, COV, 10.0)
    assert not far.offer("b", True, T + [2.5, 0.0, 0.0], COV, 20.0)  # a street further: no agreement


def test_a_candidate_and_its_confirmation_need_their_walls_confirmed():
    gate = MergeGate(confirmations=1, min_wall_agreement=0.6)
    assert not gate.offer("b", True, T, COV, 10.0, wall_agreement=0.5)
    assert gate.pending("b") is None  # too few walls confirmed: not even a candidate
    assert not gate.offer("b", True, T, COV, 20.0, wall_agreement=0.8)
    assert not gate.offer("b", True, T, COV, 30.0, wall_agreement=0.55)
    assert gate.offer("b", True, T, COV, 40.0, wall_agreement=0.9)
    literal = MergeGate(confirmations=0, min_wall_agreement=0.6)
    assert literal.offer("b", True, T, COV, 10.0, wall_agreement=0.5)  # the paper-literal rule has no gate


def test_a_confirmation_needs_new_evidence_in_the_overlap():
    gate = MergeGate(confirmations=1, min_growth=0.1)
    assert not gate.offer("b", True, T, COV, 10.0, agreeing=380)
    assert not gate.offer("b", True, T, COV, 20.0, agreeing=383)  # same maps, same answer: no confirmation
    assert gate.pending("b").agreeing == 380
    assert gate.offer("b", True, T, COV, 30.0, agreeing=420)


def test_the_hybrid_reads_the_safeguard_and_rejects_bad_values():
    assert (parse_params({}).merge_rule, parse_params({}).merge_alias_share) == ("evidence", 0.7)
    assert parse_params({"merge_rule": "confirmed", "merge_confirmations": 2}).merge_confirmations == 2
    confirmed = {"merge_rule": "confirmed"}
    with pytest.raises((ParamError, ValueError), match="merge_confirmations"):
        parse_params(confirmed | {"merge_confirmations": -1})
    with pytest.raises((ParamError, ValueError), match="merge_gate_chi2"):
        parse_params(confirmed | {"merge_gate_chi2": 0.0})
    with pytest.raises((ParamError, ValueError), match="merge_gate_wall"):
        parse_params(confirmed | {"merge_gate_wall": 1.5})
    with pytest.raises((ParamError, ValueError), match="merge_gate_floor"):
        parse_params(confirmed | {"merge_gate_floor_m": -0.1})
    with pytest.raises((ParamError, ValueError), match="merge_gate_growth"):
        parse_params(confirmed | {"merge_gate_growth": -0.5})
    with pytest.raises((ParamError, ValueError), match="merge_rule"):
        parse_params({"merge_rule": "vote"})
    with pytest.raises((ParamError, ValueError), match="merge_alias_share"):
        parse_params({"merge_alias_share": 0.0})


@pytest.mark.parametrize(
    "params, key",
    [
        ({"merge_confirmations": 0}, "merge_confirmations"),
        ({"merge_gate_wall": 0.5}, "merge_gate_wall"),
        ({"merge_rule": "literal", "merge_alias_share": 0.5}, "merge_alias_share"),
    ],
)
def test_a_key_of_another_merge_rule_is_an_error_naming_it(params, key):
    with pytest.raises(ParamError) as err:
        parse_params(params)
    assert err.value.key == key and "applies to merge_rule" in str(err.value)
    with pytest.raises(ValueError, match="floor_sd"):
        MergeGate(floor_sd=(-1.0, 0.0))


def test_a_recheck_confirms_the_candidate_like_an_agreeing_success():
    gate = MergeGate(confirmations=1, floor_sd=(0.3, np.radians(3.0)), min_wall_agreement=0.6, min_growth=0.1)
    assert not gate.reverify("b", T, 0.9, 500)  # nothing pending
    assert not gate.offer("b", True, T, COV, 10.0, wall_agreement=0.8, agreeing=400)
    assert not gate.reverify("b", T + [2.0, 0.0, 0.0], 0.9, 500)  # outside the gate
    assert not gate.reverify("b", T, 0.5, 500)  # too few walls confirmed
    assert not gate.reverify("b", T, 0.9, 420)  # maps that did not grow in the overlap
    np.testing.assert_allclose(gate.pending("b").stated, COV)  # kept for the merge, without the floor
    assert gate.reverify("b", T + [0.1, 0.0, 0.01], 0.9, 450)
    assert gate.pending("b") is None
    literal = MergeGate(confirmations=0)
    assert not literal.reverify("b", T, 1.0, 1000)  # Algorithm 3 never waits, so never rechecks


def test_recheck_scores_the_candidate_on_the_maps_and_refuses_a_rival():
    rng = np.random.default_rng(3)
    map_a = synthetic_map(OFFICE, (0.0, 0.0, 0.0), centre=(6.0, 5.0), radius=8.0, rng=rng)
    truth = np.array([5.0, 3.0, 0.7])
    map_b = synthetic_map(OFFICE, truth, centre=(11.0, 6.0), radius=7.0, rng=rng)
    p = MergeParams()
    search = relative_pose(map_a, map_b, p)
    ev = recheck(map_a, map_b, truth + [0.1, -0.1, 0.01], search, p)
    assert ev is not None and np.hypot(*(ev.transform[:2] - truth[:2])) < 0.1  # the wall fit pulls it in
    assert recheck(map_a, map_b, truth + [4.0, 2.0, 1.0], search, p) is None  # the maps refuse it
    # a search that holds a distinct hypothesis as good as the truth: ambiguous, the recheck fails
    rival = dataclasses.replace(search.hypotheses[0], transform=truth + [3.0, 0.0, 0.0])
    tied = dataclasses.replace(search, hypotheses=[rival, *search.hypotheses])
    assert recheck(map_a, map_b, truth, tied, p) is None
