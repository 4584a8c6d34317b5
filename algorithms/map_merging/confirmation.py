"""When a successful relativePose is allowed to become a merge.

The seed's Algorithm 3 merges at the first successful relativePose. One
wrong relative pose committed that way is never undone: the joint filter
carries it to the end of the run (docs/methods.md, "Merge safeguard"). With
`confirmations` k > 0 a success is a candidate only, and the merge is
committed when k more successful attempts, each on maps that took in new
scans since the one before, agree with it: their transforms lie within
the gate of the candidate's, the squared Mahalanobis distance under the
sum of both covariances below `gate_chi2` (chi-squared, 3 degrees of
freedom), each covariance widened by `floor_sd` (the stated covariance
describes the fit to one pair of maps; filter-built maps change between
attempts by more than that). A candidate and each confirmation also need
`min_wall_agreement` of their walls confirmed by the other map, and a
confirmation `min_growth` more agreeing wall cells than the attempt it
confirms (maps that did not grow in the overlap give the same answer
again, right or wrong). A success
that disagrees replaces the candidate; a refusal in between leaves it
standing. The transform committed is the latest one (taken from the
largest maps).

Pure bookkeeping: the caller runs relativePose and owns the schedule.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mrslam.core.se2 import wrap

CHI2_3_999 = 16.266236196238129  # chi-squared quantile, 3 dof, 0.999


@dataclass
class Candidate:
    transform: np.ndarray
    covariance: np.ndarray
    t: float
    agreed: int = 0  # later successes that agreed with it
    agreeing: int = 0  # occupied cells agreeing at the last of them
    stated: np.ndarray | None = None  # relativePose's covariance, without the gate's floor


def mahalanobis2(a: np.ndarray, cov_a: np.ndarray, b: np.ndarray, cov_b: np.ndarray) -> float:
    """Squared Mahalanobis distance between two transforms (x, y, theta)
    under the sum of their covariances; inf where that is not usable."""
    d = np.asarray(b, float) - np.asarray(a, float)
    d[2] = wrap(d[2])
    s = np.asarray(cov_a, float) + np.asarray(cov_b, float)
    if not np.all(np.isfinite(s)):
        return float("inf")
    try:
        return float(d @ np.linalg.solve(s, d))
    except np.linalg.LinAlgError:
        return float("inf")


@dataclass
class MergeGate:
    confirmations: int = 1
    gate_chi2: float = CHI2_3_999
    floor_sd: tuple[float, float] = (0.0, 0.0)  # [m], [rad] added to each attempt's sd (below)
    min_wall_agreement: float = 0.0  # of the best hypothesis, for a candidate and each confirmation
    min_growth: float = 0.0  # a confirmation's agreeing walls over the candidate's, minus 1
    candidates: dict[str, Candidate] = field(default_factory=dict)
    rejected: int = 0  # candidates replaced by a disagreeing success

    def __post_init__(self):
        if self.confirmations < 0:
            raise ValueError(f"confirmations must be >= 0, got {self.confirmations}")
        if not self.gate_chi2 > 0:
            raise ValueError(f"gate_chi2 must be > 0, got {self.gate_chi2}")
        if min(self.floor_sd) < 0 or len(self.floor_sd) != 2:
            raise ValueError(f"floor_sd must be two values >= 0, got {self.floor_sd}")
        if not 0.0 <= self.min_wall_agreement <= 1.0:
            raise ValueError(f"min_wall_agreement must be in [0, 1], got {self.min_wall_agreement}")
        if self.min_growth < 0:
            raise ValueError(f"min_growth must be >= 0, got {self.min_growth}")
        t, r = self.floor_sd
        self._floor = np.diag([t * t, t * t, r * r])

    def offer(
        self, key: str, success: bool, transform, covariance, t: float, wall_agreement: float = 1.0, agreeing: int = 0
    ) -> bool:
        """One relativePose outcome for `key` (the pair, or the robot joining
        the joint filter); True when the merge is to be committed now, with
        this outcome's transform."""
        if not success:
            return False
        if self.confirmations == 0:
            return True
        if wall_agreement < self.min_wall_agreement:
            return False
        transform = np.asarray(transform, float)
        stated = np.asarray(covariance, float)
        covariance = stated + self._floor
        cand = self.candidates.get(key)
        if cand is not None and mahalanobis2(cand.transform, cand.covariance, transform, covariance) <= self.gate_chi2:
            return self._agreed(key, cand, agreeing)
        if cand is not None:
            self.rejected += 1
        self.candidates[key] = Candidate(transform, covariance, float(t), agreeing=int(agreeing), stated=stated)
        return False

    def reverify(self, key: str, transform, wall_agreement: float, agreeing: int) -> bool:
        """The pending candidate of `key` scored again on the grown maps, for
        an attempt whose own search found no success (the recheck of
        docs/methods.md, "Merge safeguard"): `transform` is the wall fit started from
        the candidate. It confirms as an agreeing success would, within the
        gate of the candidate's covariance (taken for both), with the walls
        and the growth a success needs; True: commit `transform` now."""
        cand = self.candidates.get(key)
        if cand is None or self.confirmations == 0 or wall_agreement < self.min_wall_agreement:
            return False
        if (
            mahalanobis2(cand.transform, cand.covariance, np.asarray(transform, float), cand.covariance)
            > self.gate_chi2
        ):
            return False
        return self._agreed(key, cand, agreeing)

    def _agreed(self, key: str, cand: Candidate, agreeing: int) -> bool:
        if agreeing < (1.0 + self.min_growth) * cand.agreeing:
            return False  # agrees, but on maps with no new evidence yet
        cand.agreed += 1
        cand.agreeing = agreeing
        if cand.agreed >= self.confirmations:
            del self.candidates[key]
            return True
        return False

    def pending(self, key: str) -> Candidate | None:
        return self.candidates.get(key)
