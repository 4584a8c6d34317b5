"""Statistics over seeds: mean, sample standard deviation, Student-t 95%
confidence interval of the mean, and paired comparisons between methods."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class Summary:
    n: int
    mean: float
    std: float
    ci95_low: float
    ci95_high: float

    def as_dict(self) -> dict[str, float | int]:
        return {
            "n_seeds": self.n,
            "mean": self.mean,
            "std": self.std,
            "ci95_low": self.ci95_low,
            "ci95_high": self.ci95_high,
        }


def summarize(values) -> Summary | None:
    """None when there is no finite value. With one value the interval is
    that value (no spread can be estimated), flagged by n_seeds = 1."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return None
    if np.all(v == v[0]):
        # exact, so that a deterministic metric shows no spurious spread
        x = float(v[0])
        return Summary(len(v), x, 0.0, x, x)
    mean = float(v.mean())
    std = float(v.std(ddof=1))
    low, high = stats.t.interval(0.95, df=len(v) - 1, loc=mean, scale=std / np.sqrt(len(v)))
    return Summary(len(v), mean, std, float(low), float(high))


@dataclass(frozen=True)
class Paired:
    n: int
    mean_difference: float
    ratio_of_means: float
    t_statistic: float
    p_value: float


def paired(a, b) -> Paired | None:
    """Paired t-test on per-seed values of two methods (same seeds, same
    order); None with fewer than two pairs."""
    pairs = [
        (x, y)
        for x, y in zip(a, b, strict=True)
        if x is not None and y is not None and np.isfinite(x) and np.isfinite(y)
    ]
    if len(pairs) < 2:
        return None
    x, y = np.array(pairs).T
    d = x - y
    # differences at rounding level are no difference (e.g. the same
    # trajectory aligned from another start frame)
    d[np.abs(d) <= 1e-9 * np.maximum(np.abs(x), np.abs(y))] = 0.0
    if np.all(d == d[0]):
        # scipy returns NaN for zero variance; the difference is exact then
        p = 1.0 if d[0] == 0 else 0.0
        t = 0.0 if d[0] == 0 else float(np.sign(d[0]) * np.inf)
    else:
        res = stats.ttest_rel(x, y)
        t, p = float(res.statistic), float(res.pvalue)
    ratio = float(x.mean() / y.mean()) if y.mean() != 0 else float("nan")
    return Paired(len(pairs), float(d.mean()), ratio, t, p)


def half_width(std: float, n: int, level: float = 0.95) -> float:
    """Half-width of the Student-t interval of a mean of n values."""
    if n < 2:
        return float("inf")
    return float(stats.t.ppf(0.5 + level / 2, df=n - 1) * std / np.sqrt(n))


def t_test_power(effect: float, std: float, n: int, alpha: float = 0.05) -> float:
    """Power of the two-sided one-sample (or paired) t-test at level alpha
    with n values, when the true mean differs from the tested value by
    `effect` and the values' standard deviation is `std`: the probability
    that the 95 % interval excludes the tested value, from the noncentral t
    distribution."""
    if n < 2:
        return 0.0
    crit = stats.t.ppf(1 - alpha / 2, df=n - 1)
    nc = effect / std * np.sqrt(n)
    return float(stats.nct.sf(crit, n - 1, nc) + stats.nct.cdf(-crit, n - 1, nc))


def seeds_needed(
    effect: float, std: float, power: float = 0.8, alpha: float = 0.05, n_max: int = 100_000
) -> int | None:
    """The fewest values n >= 2 for which `t_test_power` reaches `power`:
    how many paired seeds would show, at that power, an effect of the size
    measured to be on one side of the rule. None when there is no effect
    (effect 0) or it takes more than n_max; 2 with zero spread."""
    if not np.isfinite(effect) or effect == 0.0:
        return None
    if std == 0.0:
        return 2
    if t_test_power(effect, std, n_max, alpha) < power:
        return None
    lo, hi = 2, 2
    while t_test_power(effect, std, hi, alpha) < power:
        lo, hi = hi, min(hi * 2, n_max)
    while lo < hi:  # power grows with n
        mid = (lo + hi) // 2
        if t_test_power(effect, std, mid, alpha) >= power:
            hi = mid
        else:
            lo = mid + 1
    return lo


def binomial_ci(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Clopper-Pearson (exact) interval of a proportion of k in n."""
    if n == 0:
        return 0.0, 1.0
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    return float(ci.low), float(ci.high)


def _signed_rank_cdf(n: int) -> np.ndarray:
    """P(T <= t), t = 0..n(n+1)/2, of the Wilcoxon signed-rank statistic T
    of n values under the null (each rank's sign a fair coin), exactly."""
    counts = np.zeros(n * (n + 1) // 2 + 1)
    counts[0] = 1.0
    for rank in range(1, n + 1):
        counts[rank:] = counts[rank:] + counts[:-rank].copy()
    return np.cumsum(counts) / 2.0**n


@dataclass(frozen=True)
class RankInterval:
    """Hodges-Lehmann estimate of the centre of n values and its
    distribution-free interval, the one the Wilcoxon signed-rank test
    inverts: the values inside are those the two-sided test at 1 - level
    does not reject. Unbounded (-inf, inf) when n is too small for any
    value to be rejected (n < 6 at 95 %)."""

    n: int
    estimate: float
    low: float
    high: float


def hodges_lehmann(values, level: float = 0.95) -> RankInterval | None:
    """None when there is no finite value."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    n = len(v)
    if n == 0:
        return None
    i, j = np.triu_indices(n)
    walsh = np.sort((v[i] + v[j]) / 2.0)
    estimate = float(np.median(walsh))
    cdf = _signed_rank_cdf(n)
    # c: the largest t with P(T <= t) <= (1 - level) / 2; the interval is
    # the (c+1)-th smallest to the (c+1)-th largest Walsh average
    below = np.nonzero(cdf <= (1 - level) / 2)[0]
    if not len(below):
        return RankInterval(n, estimate, float("-inf"), float("inf"))
    c = int(below[-1])
    return RankInterval(n, estimate, float(walsh[c]), float(walsh[len(walsh) - 1 - c]))
