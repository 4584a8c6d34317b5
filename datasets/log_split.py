"""The multi-robot protocol for single-robot logs.

A RADISH log comes from one robot. Split into K consecutive segments, it
becomes K robots:
- each segment is expressed in its own start frame: its odometry starts at
  (0, 0, 0), so the relative poses between robots are unknown to the
  methods; the ground truth stays in the log's frame (`world`), so the
  evaluator knows them;
- segments run concurrently (each shifted to start at time 0) unless
  `concurrent: false`, which keeps the log's own time axis;
- where the log has no raw odometry (the corrected RADISH logs) odometry is
  simulated from the reference increments with the seeded odometry motion
  model of `mrslam.core.motion_model`;
- robot detections are synthesised from the ground truth and the laser line
  of sight (`detections.py`); if the robots never meet, there are none.
"""

from __future__ import annotations

import json

import numpy as np

from mrslam.core.motion_model import OdometryNoise, simulate_odometry
from mrslam.core.se2 import between
from mrslam.core.streams import Odometry, Poses, RobotStreams, Scans, robot_name
from mrslam.records.errors import ConfigError, FormatError

from .detections import DetectionSensor, synthesize

ROBOT_SEED_OFFSET = 0  # robot k's odometry noise: SeedSequence([seed, k])
DETECTION_STREAM = 1000  # detection noise: SeedSequence([seed, 1000])


def scan_times(
    t: np.ndarray, policy: str, rate_hz: float | None, path, config=None, lines: np.ndarray | None = None
) -> tuple[np.ndarray, str]:
    """Scan times under the dataset's `scan_times` policy, and a note for
    the metadata. Several corrected RADISH logs print stamps with 6
    significant digits, so some repeat or step back (intel: 4 of 910) or
    collapse entirely (csail: 2 distinct stamps over 406 scans). `path` is
    the log, `config` the dataset.yaml, both named in errors; `lines`, the
    log line of each scan (`CarmenLaser.line`), lets an error name the line."""
    t = np.asarray(t, dtype=float)
    bad = np.flatnonzero(np.diff(t) <= 0) + 1
    if policy == "synthesize":
        if not rate_hz:
            raise ConfigError(config, "key 'protocol.scan_rate_hz': needed with scan_times: synthesize")
        return t[0] + np.arange(len(t)) / rate_hz, f"synthesised at {rate_hz} Hz (the log's stamps are unusable)"
    if len(bad) == 0:
        return t, "as logged"
    if policy == "log":
        line = None if lines is None or not lines[bad[0]] else int(lines[bad[0]])
        raise FormatError(
            path,
            f"FLASER scan {bad[0] + 1} time {t[bad[0]]:.6f} does not increase "
            f"(previous {t[bad[0] - 1]:.6f}); {len(bad)} such scans; set "
            "protocol.scan_times to repair or synthesize",
            line=line,
        )
    good = np.ones(len(t), bool)
    # a stamp is kept only if it exceeds every earlier kept one
    running = -np.inf
    for k, v in enumerate(t):
        if v > running:
            running = v
        else:
            good[k] = False
    fixed = t.copy()
    fixed[~good] = np.interp(np.flatnonzero(~good), np.flatnonzero(good), t[good])
    # interpolation onto equal neighbours can still tie; spread ties evenly
    for j in np.flatnonzero(np.diff(fixed) <= 0) + 1:
        fixed[j] = np.nextafter(fixed[j - 1], np.inf) if j + 1 >= len(fixed) else 0.5 * (fixed[j - 1] + fixed[j + 1])
    if np.any(np.diff(fixed) <= 0):
        raise FormatError(path, "scan times cannot be repaired (too many equal stamps); use scan_times: synthesize")
    return fixed, f"{int((~good).sum())} non-increasing stamps repaired by interpolation"


# A robot's odometry needs a first pose and at least one increment.
MIN_SEGMENT_SCANS = 2


def _segment_index(n: int, segments: int, boundaries: list[float] | None, config=None) -> list[tuple[int, int]]:
    """Scan index ranges [start, stop) of the segments, some possibly short."""
    if boundaries is None:
        boundaries = list(np.linspace(0.0, 1.0, segments + 1))
    if len(boundaries) != segments + 1:
        raise ConfigError(
            config, f"key 'protocol.split.boundaries': needs {segments + 1} values, got {len(boundaries)}"
        )
    if any(b1 <= b0 for b0, b1 in zip(boundaries[:-1], boundaries[1:], strict=True)):
        raise ConfigError(config, "key 'protocol.split.boundaries': values must increase")
    idx = [int(round(b * n)) for b in boundaries]
    return list(zip(idx[:-1], idx[1:], strict=True))


def segment_bounds(n: int, segments: int, boundaries: list[float] | None, config=None) -> list[tuple[int, int]]:
    """Scan index ranges [start, stop) of the segments; each has at least
    `MIN_SEGMENT_SCANS` scans. `config` (the dataset.yaml) is named in errors."""
    bounds = _segment_index(n, segments, boundaries, config)
    if any(stop - start < MIN_SEGMENT_SCANS for start, stop in bounds):
        raise ConfigError(
            config, f"key 'protocol.split': a segment has fewer than {MIN_SEGMENT_SCANS} of the {n} scans"
        )
    return bounds


def _check_segments(bounds: list[tuple[int, int]], n: int, log, config) -> None:
    """Every segment has enough scans to be a robot; the error names the log
    whose scans fell short and the segment that did."""
    for r, (start, stop) in enumerate(bounds, start=1):
        if stop - start < MIN_SEGMENT_SCANS:
            where = f" in {config}" if config is not None else ""
            raise FormatError(
                log,
                f"segment {r} of {len(bounds)} (robot{r}) gets {stop - start} of the log's "
                f"{n} scans; a robot needs at least {MIN_SEGMENT_SCANS}: set fewer segments or "
                f"other boundaries (protocol.split{where}) or use a longer log",
            )


def split_log(
    t: np.ndarray,
    reference: np.ndarray,
    scans: Scans,
    protocol: dict,
    seed: int,
    recorded_odometry: np.ndarray | None = None,
    *,
    log=None,
    config=None,
) -> tuple[dict[str, RobotStreams], dict]:
    """Split one robot's scans and reference poses into K robots.

    `t`, `reference` (N, 3) and `scans` share their rows. Returns the robots
    and the metadata entries that describe what was done. `log` (the split
    file) and `config` (its dataset.yaml) are named in errors; a segment with
    fewer than `MIN_SEGMENT_SCANS` scans is an error naming the log."""
    split = protocol.get("split", {})
    k = split.get("segments", 2)
    concurrent = split.get("concurrent", True)
    odo = protocol.get("odometry", {})
    source = odo.get("source", "simulated")
    if source == "recorded" and recorded_odometry is None:
        raise ConfigError(config, "key 'protocol.odometry.source': 'recorded', but the log has no odometry")
    noise = OdometryNoise(**odo.get("noise", {}))
    bounds = _segment_index(len(t), k, split.get("boundaries"), config)
    _check_segments(bounds, len(t), log, config)
    robots: dict[str, RobotStreams] = {}
    shifts = []
    for r, (start, stop) in enumerate(bounds, start=1):
        shift = t[start] if concurrent else t[0]
        shifts.append(float(shift))
        ts = t[start:stop] - shift
        ref = reference[start:stop]
        if source == "simulated":
            rng = np.random.default_rng(np.random.SeedSequence([seed, ROBOT_SEED_OFFSET + r]))
            pose = simulate_odometry(ref, noise, rng)
        else:
            assert recorded_odometry is not None  # checked above for source "recorded"
            pose = between(recorded_odometry[start], recorded_odometry[start:stop])
        name = robot_name(r)
        robots[name] = RobotStreams(
            name=name,
            odom=Odometry(t=ts, pose=pose, twist=np.full((len(ts), 2), np.nan)),
            scans=Scans(
                t=ts,
                ranges=scans.ranges[start:stop],
                angle_min=scans.angle_min,
                angle_increment=scans.angle_increment,
                range_min=scans.range_min,
                range_max=scans.range_max,
            ),
            ground_truth=Poses(t=ts, pose=ref),
        )
    meta = {
        "protocol.split": f"{k} segments of one log, {'concurrent' if concurrent else 'on the log time axis'}",
        "protocol.segment_time_shift_s": ",".join(f"{s:.6f}" for s in shifts),
        "protocol.odometry": (
            f"simulated from the reference increments, odometry motion model "
            f"a1..a4={noise.a1},{noise.a2},{noise.a3},{noise.a4}, "
            f"min_trans={noise.min_trans}, seed={seed}"
        )
        if source == "simulated"
        else "recorded (log odometry, relative to each segment start)",
    }
    add_detections(robots, protocol, seed, meta)
    return robots, meta


def add_detections(robots: dict[str, RobotStreams], protocol: dict, seed: int, meta: dict) -> None:
    """Synthesise robot detections in place (see detections.py)."""
    cfg = dict(protocol.get("detections", {}))
    if not cfg.pop("enabled", True) or len(robots) < 2:
        meta["protocol.detections"] = "none"
        return
    sensor = DetectionSensor(**cfg)
    observers = {}
    for rs in robots.values():
        assert rs.scans is not None and rs.ground_truth is not None, f"{rs.name}: detections need scans and truth"
        observers[rs.index] = (rs.scans, rs.ground_truth)
    rng = np.random.default_rng(np.random.SeedSequence([seed, DETECTION_STREAM]))
    for i, det in synthesize(observers, sensor, rng).items():
        robots[robot_name(i)].detections = det
    meta["protocol.detections"] = (
        f"synthesised from ground truth with laser line of sight: max_range={sensor.max_range} m, "
        f"sigma range={sensor.range_sigma} m, bearing={sensor.bearing_sigma} rad, "
        f"heading={sensor.heading_sigma} rad, clearance={sensor.clearance} m"
    )
    # the same, for a method that reads the detector (the hybrid's sighting check)
    meta["protocol.detector"] = json.dumps(
        {
            "model": "laser line of sight",
            "max_range": sensor.max_range,
            "clearance": sensor.clearance,
            "beam_window": sensor.beam_window,
        }
    )
