"""Robots on constant-twist arcs among point landmarks, with exact or noisy
range-bearing observations and robot detections: the synthetic world of
the UKF / EKF tests."""

from __future__ import annotations

import numpy as np

from mrslam.core.se2 import compose, wrap
from mrslam.core.streams import (
    Dataset,
    LandmarkMap,
    LandmarkObservations,
    Odometry,
    Poses,
    RobotDetections,
    RobotStreams,
)
from mrslam.datasets.mrclam import integrate_odometry

LANDMARKS = np.array(
    [
        [0.0, 3.5],
        [3.0, 1.0],
        [-3.0, -1.0],
        [0.5, -3.2],
        [-2.5, 2.5],
        [5.0, 3.0],
        [7.5, 1.0],
        [9.0, -2.0],
        [6.0, -3.0],
        [8.5, 3.5],
    ]
)
# exact data: the filter's noise only has to be small, not zero (the prior
# of a landmark comes from its first measurement's noise)
QUIET = {
    "trans_var_rate": 1e-8,
    "trans_var_dist": 1e-7,
    "rot_var_rate": 1e-8,
    "rot_var_dist": 1e-7,
    "rot_var_turn": 1e-7,
    "range_sd": 0.002,
    "bearing_sd": 0.0005,
}


def synthetic(
    starts,
    twists,
    duration=60.0,
    rate=20.0,
    obs_every=4,
    max_range=6.0,
    detect_range=3.0,
    landmarks=LANDMARKS,
    noise=None,
    seed=0,
    with_heading=False,
) -> Dataset:
    """Robots on constant-twist arcs from `starts` (world poses), exact
    odometry, range-bearing observations of every landmark within range in
    the front half-plane, omnidirectional robot detections (with the
    relative heading if `with_heading`); `noise` (range sd, bearing sd,
    odometry twist sd) corrupts them."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / rate)
    ids = np.arange(6, 6 + len(landmarks))
    truth, robots = {}, {}
    for k, (start, (v, w)) in enumerate(zip(starts, twists, strict=True), 1):
        twist = np.tile([v, w], (len(t), 1)).astype(float)
        truth[k] = compose(np.broadcast_to(np.asarray(start, float), (len(t), 3)), integrate_odometry(t, twist))
        if noise is not None:
            twist = twist + noise[2] * rng.standard_normal(twist.shape)
        robots[k] = (twist, integrate_odometry(t, twist))
    out = {}
    for k in truth:
        rows, dets = [], []
        for i in range(0, len(t), obs_every):
            p = truth[k][i]
            d = landmarks - p[:2]
            r = np.hypot(d[:, 0], d[:, 1])
            b = wrap(np.arctan2(d[:, 1], d[:, 0]) - p[2])
            for j in np.flatnonzero((r < max_range) & (np.abs(b) < np.pi / 2)):
                rows.append((t[i], ids[j], r[j], b[j]))
            for o in truth:
                if o == k:
                    continue
                q = truth[o][i]
                dist = np.hypot(*(q[:2] - p[:2]))
                if dist < detect_range:
                    dets.append((t[i], o, dist, wrap(np.arctan2(q[1] - p[1], q[0] - p[0]) - p[2]), wrap(q[2] - p[2])))
        rows, dets = np.array(rows).reshape(-1, 4), np.array(dets).reshape(-1, 5)
        if noise is not None:
            rows[:, 2] += noise[0] * rng.standard_normal(len(rows))
            rows[:, 3] += noise[1] * rng.standard_normal(len(rows))
            dets[:, 2] += noise[0] * rng.standard_normal(len(dets))
            dets[:, 3] += noise[1] * rng.standard_normal(len(dets))
        twist, pose = robots[k]
        name = f"robot{k}"
        out[name] = RobotStreams(
            name=name,
            odom=Odometry(t=t, pose=pose, twist=twist),
            ground_truth=Poses(t=t, pose=truth[k]),
            landmarks=LandmarkObservations(t=rows[:, 0], landmark_id=rows[:, 1], range=rows[:, 2], bearing=rows[:, 3]),
            detections=RobotDetections(
                t=dets[:, 0],
                robot=dets[:, 1],
                range=dets[:, 2],
                bearing=dets[:, 3],
                heading=dets[:, 4] if with_heading else np.full(len(dets), np.nan),
            ),
        )
    return Dataset(
        name="synthetic",
        robots=out,
        landmark_map=LandmarkMap(landmark_id=ids, xy=landmarks, sd=np.zeros_like(landmarks)),
    )


def two_robots(**kw) -> Dataset:
    # robot 1 circles the left cluster, robot 2 the right one; they come
    # within 3 m of each other from 7.4 to 13.5 s (2 m at 10.5 s)
    return synthetic([(0.0, -2.0, 0.0), (6.0, 2.0, np.pi)], [(0.3, 0.15), (0.3, 0.15)], **kw)
