"""Variations of a scenario for sensitivity studies, from a few parameters
(docs/evaluation.md, "Report and claims"): no scenario file is copied.

    detector_noise         multiple of every robot's detector range and
                           heading standard deviations (0: exact)
    detector_off_before_s  no robot detection before this time (s): with the
                           time of the robots' first meeting, the robots no
                           longer glimpse each other before they meet

The world, the routes and every other sensor stay as they are; the noise is
drawn exactly as without the variation (`sensors.robot_detector` draws for
every sample before it drops any), so two variants of one seed differ only
in what the variation changes.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from mrslam.records.errors import ConfigError

from .scenario import Scenario


@dataclass(frozen=True)
class Variation:
    detector_noise: float = 1.0
    detector_off_before_s: float = 0.0

    @classmethod
    def from_dict(cls, data: dict, where: str = "variation") -> Variation:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(None, f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})")
        values = {}
        for k, v in data.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(None, f"{where}: key {k!r}: expected a number >= 0, got {v!r}")
            values[k] = float(v)
        return cls(**values)

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def vary(scenario: Scenario, variation: Variation) -> Scenario:
    robots = []
    for spec in scenario.robots:
        det = spec.detector
        if det is not None:
            det = dataclasses.replace(
                det,
                range_sd=det.range_sd * variation.detector_noise,
                heading_sd=det.heading_sd * variation.detector_noise,
                off_before=max(det.off_before, variation.detector_off_before_s),
            )
        robots.append(dataclasses.replace(spec, detector=det))
    return dataclasses.replace(scenario, robots=tuple(robots))
