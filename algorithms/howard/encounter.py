"""Robot encounters: the relative pose a robot-robot detection gives, and
the list of detections that can start one.

A detection by observer o of target g holds range r, bearing b (in o's
frame) and g's heading relative to o's heading h; g's pose in o's frame is
then (r cos b, r sin b, h). Howard (IJRR 2006) treats that relative pose as
exact; `sample_relative_poses` draws one per particle from the measurement
noise instead (the option `encounter_noise`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.core.se2 import inverse, wrap
from mrslam.core.streams import Dataset

# Detection noise assumed when the data set's protocol does not state it:
# the synthesised detections' defaults (datasets/detections.py).
DEFAULT_SIGMA = (0.05, 0.02, 0.05)  # range [m], bearing [rad], heading [rad]


def relative_pose(distance, bearing, heading) -> np.ndarray:
    """The target's pose (x, y, theta) in the observer's frame."""
    r, b, h = (np.asarray(v, dtype=float) for v in (distance, bearing, heading))
    return np.stack([r * np.cos(b), r * np.sin(b), wrap(h)], axis=-1)


def measurement_of(relative) -> tuple[float, float, float]:
    """(range, bearing, heading) that `relative_pose` maps back to `relative`."""
    x, y, th = (float(v) for v in relative)
    return float(np.hypot(x, y)), float(np.arctan2(y, x)), float(wrap(th))


def sample_relative_poses(distance, bearing, heading, sigma, n: int, rng: np.random.Generator) -> np.ndarray:
    """n relative poses (n, 3) from measurements corrupted with zero-mean
    Gaussian noise of standard deviations `sigma` = (range, bearing, heading)."""
    s = np.asarray(sigma, dtype=float)
    z = np.array([distance, bearing, heading], dtype=float) + s * rng.standard_normal((n, 3))
    return relative_pose(np.maximum(z[:, 0], 0.0), z[:, 1], z[:, 2])


def mutual_heading(bearing_og: float, bearing_go: float) -> float:
    """The target's heading relative to the observer's from the two
    bearings of a mutual sighting: o sees g at b_og, g sees o at b_go."""
    return float(wrap(bearing_og - bearing_go + np.pi))


@dataclass(frozen=True)
class Detection:
    """One usable robot-robot detection, by `observer` of `target` (robot names)."""

    t: float
    observer: str
    target: str
    range: float
    bearing: float
    heading: float

    def involves(self, robot: str) -> bool:
        return robot in (self.observer, self.target)

    def other(self, robot: str) -> str:
        return self.target if robot == self.observer else self.observer

    def delta(self, anchor: str) -> np.ndarray:
        """The other robot's pose in `anchor`'s frame."""
        rel = relative_pose(self.range, self.bearing, self.heading)
        return rel if anchor == self.observer else inverse(rel)

    def sample_deltas(self, anchor: str, sigma, n: int, rng: np.random.Generator) -> np.ndarray:
        """n draws (n, 3) of the other robot's pose in `anchor`'s frame, the
        noise drawn on the measurement as the observer made it."""
        rel = sample_relative_poses(self.range, self.bearing, self.heading, sigma, n, rng)
        return rel if anchor == self.observer else inverse(rel)


@dataclass
class DetectionLog:
    detections: list[Detection]
    rejected: dict[str, int]

    def involving(self, robot: str) -> list[Detection]:
        return [d for d in self.detections if d.involves(robot)]


MUTUAL_WINDOW = 0.25  # s: how close in time two opposite sightings must be to count as mutual


def collect_detections(dataset: Dataset) -> DetectionLog:
    """Every detection that names another existing robot, in time order.
    A detection without a heading takes it from the target's sighting of
    the observer within MUTUAL_WINDOW, if there is one; otherwise it cannot
    give a relative pose and is dropped. Dropped detections are counted by
    reason (a bad id must not stop the filter)."""
    names = {rs.index: name for name, rs in dataset.robots.items()}
    rejected = {"unknown robot": 0, "self": 0, "no heading": 0, "not finite": 0}
    raw: list[Detection] = []
    for name in dataset.robot_names():
        det = dataset.robots[name].detections
        if det is None:
            continue
        for t, j, r, b, h in zip(det.t, det.robot, det.range, det.bearing, det.heading, strict=True):
            target = names.get(int(j))
            if target is None:
                rejected["unknown robot"] += 1
            elif target == name:
                rejected["self"] += 1
            elif not (np.isfinite(t) and np.isfinite(r) and np.isfinite(b) and r >= 0):
                rejected["not finite"] += 1
            else:
                raw.append(Detection(float(t), name, target, float(r), float(b), float(h)))
    out = []
    for d in raw:
        if np.isfinite(d.heading):
            out.append(d)
            continue
        back = [e for e in raw if e.observer == d.target and e.target == d.observer and abs(e.t - d.t) <= MUTUAL_WINDOW]
        if back:
            e = min(back, key=lambda e: abs(e.t - d.t))
            out.append(Detection(d.t, d.observer, d.target, d.range, d.bearing, mutual_heading(d.bearing, e.bearing)))
        else:
            rejected["no heading"] += 1
    out.sort(key=lambda d: (d.t, dataset.robots[d.observer].index))
    return DetectionLog(out, {k: v for k, v in rejected.items() if v})


def protocol_sigma(dataset: Dataset) -> tuple[float, float, float] | None:
    """The detection noise a data set's protocol states (split logs and
    simulated CARMEN logs synthesise detections with known noise), or None."""
    import json

    try:
        det = json.loads(dataset.metadata.get("protocol", "{}") or "{}").get("detections", {})
        return (float(det["range_sigma"]), float(det["bearing_sigma"]), float(det["heading_sigma"]))
    except (ValueError, KeyError, TypeError, AttributeError):
        return None
