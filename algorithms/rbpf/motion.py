"""GMapping's odometry proposal: the odometry increment, corrupted with
zero-mean Gaussian noise whose spread grows with the motion, applied to
each particle in its own frame."""

from __future__ import annotations

import numpy as np

from mrslam.core.se2 import compose

from .params import RBPFParams


def sample_motion(poses: np.ndarray, increment, params: RBPFParams, rng: np.random.Generator) -> np.ndarray:
    """Poses (N, 3) moved by the odometry `increment` (dx, dy, dtheta in the
    frame of the previous odometry pose), with one noise draw per particle.

    Standard deviations, as in GMapping's MotionModel::drawFromMotion:
      along track   srr |dx| + str |dtheta| + sxy |dy|
      across track  srr |dy| + str |dtheta| + sxy |dx|
      heading       stt |dtheta| + srt sqrt(dx^2 + dy^2)
    with sxy = sideways_ratio * srr (srr trans_per_trans, str trans_per_rot,
    srt rot_per_trans, stt rot_per_rot: GMapping's names, as its code uses them)."""
    dx, dy, dth = (float(v) for v in increment)
    p = params
    sxy = p.sideways_ratio * p.trans_per_trans
    sd = np.array(
        [
            p.trans_per_trans * abs(dx) + p.trans_per_rot * abs(dth) + sxy * abs(dy),
            p.trans_per_trans * abs(dy) + p.trans_per_rot * abs(dth) + sxy * abs(dx),
            p.rot_per_rot * abs(dth) + p.rot_per_trans * np.hypot(dx, dy),
        ]
    )
    noisy = np.array([dx, dy, dth]) + sd * rng.standard_normal((len(poses), 3))
    return compose(poses, noisy)
