"""Statistics over seeds, checked against scipy on known samples."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from mrslam.evaluation.statistics import paired, summarize

SAMPLE = [0.142, 0.151, 0.138, 0.160, 0.147, 0.155]


def test_summary_matches_scipy_t_interval():
    s = summarize(SAMPLE)
    x = np.array(SAMPLE)
    low, high = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    assert s.n == 6
    assert s.mean == pytest.approx(x.mean())
    assert s.std == pytest.approx(x.std(ddof=1))
    assert (s.ci95_low, s.ci95_high) == pytest.approx((low, high))


def test_summary_known_values():
    # mean 2, sample sd 1, n 3: half width t_{0.975,2} * 1/sqrt(3) = 4.302653 / 1.732051
    s = summarize([1.0, 2.0, 3.0])
    assert s.ci95_high - 2.0 == pytest.approx(4.302652729911275 / np.sqrt(3))


def test_summary_ignores_missing_values_and_handles_constants():
    assert summarize([None, float("nan")]) is None
    s = summarize([0.3, 0.3, 0.3, None])
    assert (s.n, s.mean, s.std, s.ci95_low, s.ci95_high) == (3, 0.3, 0.0, 0.3, 0.3)
    one = summarize([1.5])
    assert one.n == 1 and one.ci95_low == one.ci95_high == 1.5


def test_paired_matches_scipy_ttest_rel():
    a = [0.31, 0.29, 0.35, 0.30, 0.33]
    b = [0.33, 0.30, 0.36, 0.33, 0.34]
    res = paired(a, b)
    ref = stats.ttest_rel(a, b)
    assert res.t_statistic == pytest.approx(ref.statistic)
    assert res.p_value == pytest.approx(ref.pvalue)
    assert res.mean_difference == pytest.approx(np.mean(np.subtract(a, b)))
    assert res.ratio_of_means == pytest.approx(np.mean(a) / np.mean(b))


def test_paired_differences_at_rounding_level_are_no_difference():
    a = [1.0, 2.0, 3.0]
    b = [1.0 + 1e-15, 2.0 - 1e-15, 3.0]
    res = paired(a, b)
    assert res.p_value == 1.0 and res.mean_difference == 0.0
    assert paired([1.0], [2.0]) is None
