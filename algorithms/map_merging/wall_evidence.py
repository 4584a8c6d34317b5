"""The walls' likelihood ratio of a relativePose hypothesis, and the
aliasing test of the hybrid's default merge rule (docs/methods.md,
"Merge safeguard").

Under the right transform a wall cell of one map lands on (or next to) a
wall of the other except with probability `contradiction_rate`; under an
unrelated placement it does so by chance, with probability `chance_rate`.
A hypothesis with C walls confirmed and K contradicted then has the log
likelihood ratio C log((1 - e) / q) + K log(e / (1 - q)) against "the maps
do not overlap". Neighbouring cells of one wall do not err independently,
so the value is not a calibrated probability; the test below only
compares hypotheses of one attempt with it, which that correlation does
not change.

The acceptance index counts free cells too, which agree under most
placements, and relativePose's own rival rule compares those. In a
self-similar world (a row of identical shelves, a corridor, a street
grid) another placement explains the walls almost as well as the best:
`unaliased` asks that relativePose's best hypothesis also lead by wall
evidence, and that no distinct hypothesis reach `share` of its
evidence.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .merge import Hypothesis, MergeParams, _close


@dataclass(frozen=True)
class WallEvidence:
    contradiction_rate: float = 0.1
    chance_rate: float = 0.3

    def __post_init__(self):
        if not 0.0 < self.contradiction_rate < self.chance_rate < 1.0:
            raise ValueError(
                f"need 0 < contradiction_rate < chance_rate < 1, got {self.contradiction_rate} and {self.chance_rate}"
            )

    def log_ratio(self, confirmed: int, contradicted: int) -> float:
        e, q = self.contradiction_rate, self.chance_rate
        return float(confirmed * np.log((1 - e) / q) + contradicted * np.log(e / (1 - q)))

    def of(self, h: Hypothesis) -> float:
        if h.score is None:
            return float("-inf")
        return self.log_ratio(h.score.walls_confirmed, h.score.walls_contradicted)


def unaliased(
    hypotheses: list[Hypothesis], share: float, params: MergeParams, evidence: WallEvidence | None = None
) -> tuple[bool, str]:
    """Whether the first of relativePose's `hypotheses` (its best) has more
    wall evidence than chance and no distinct hypothesis above `share` of
    it; and why not."""
    ev = evidence or WallEvidence()
    if not hypotheses:
        return False, "no hypothesis"
    best = hypotheses[0]
    own = ev.of(best)
    rival = max(
        (
            ev.of(h)
            for h in hypotheses[1:]
            if not _close(h.transform, best.transform, params.distinct_translation, params.distinct_rotation)
        ),
        default=float("-inf"),
    )
    if rival > own:
        return False, "another hypothesis has more wall evidence"
    if own <= 0.0:
        return False, "its walls are no better than chance"
    if rival > share * own:
        return False, f"aliased: a distinct hypothesis has {rival / own:.0%} of its wall evidence"
    return True, ""
