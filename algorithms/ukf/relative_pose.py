"""The relative pose of two robots at an encounter (eq. 4-6 of the paper).

Robot i (already in the common frame) and the newcomer j see each other:
i measures the range and the bearing of j, j the range and the bearing of
i (eq. 4). The two ranges measure the same distance independently, so they
are averaged into rho_m with half the variance; with the two bearings they
form the measurement Z = (rho_m, b_ij, b_ji) of eq. 5. The compound vector
of eq. 6 stacks i's pose in the common frame, j's pose in its own frame
(each with its filter's covariance; the filters are independent before the
merge) and Z with its noise:

    a = (pose_i, pose_j, rho_m, b_ij, b_ji),   Cov(a) = diag(P_i, P_j, R_Z).

j's pose in the common frame follows from the geometry,

    p_j = p_i + rho_m (cos(th_i + b_ij), sin(th_i + b_ij)),
    th_j = th_i + b_ij + pi - b_ji,

and the pose of j's own start frame in the common frame is
T = pose_j^common (+) (pose_j^own)^-1, which is what the merge applies to
j's map and what the evaluator checks. The unscented transform of a gives T
and its covariance (the EKF twin linearises the same function).

Option `encounter_heading: measured` uses, where the data set has it, the
relative heading h_ij that i measured instead of the second bearing:
th_j = th_i + h_ij, Z = (rho_m, b_ij, h_ij).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.algorithms.ukf.linearize import linearize
from mrslam.algorithms.ukf.models import (
    compose_jacobians,
    compose_rows,
    inverse_jacobian,
    inverse_rows,
)
from mrslam.algorithms.ukf.unscented import UTParams
from mrslam.core.se2 import wrap


@dataclass(frozen=True)
class RelativePose:
    """T (x, y, theta): pose of the newcomer's start frame in the common
    frame; cov its covariance; A (3x9) its linearisation in the compound
    vector a = (pose_i, pose_j, Z); Q the part of cov that A does not explain."""

    T: np.ndarray
    cov: np.ndarray
    A: np.ndarray
    Q: np.ndarray
    Z: np.ndarray
    R: np.ndarray


def _newcomer_pose(a: np.ndarray, measured_heading: bool) -> np.ndarray:
    ti = a[:, 2]
    rho, bij, third = a[:, 6], a[:, 7], a[:, 8]
    heading = ti + third if measured_heading else ti + bij + np.pi - third
    return np.column_stack([a[:, 0] + rho * np.cos(ti + bij), a[:, 1] + rho * np.sin(ti + bij), wrap(heading)])


def start_frame(a: np.ndarray, measured_heading: bool = False) -> np.ndarray:
    """T for compound vectors a (N, 9)."""
    return compose_rows(_newcomer_pose(a, measured_heading), inverse_rows(a[:, 3:6]))


def start_frame_jacobian(a: np.ndarray, measured_heading: bool = False) -> np.ndarray:
    """d T / d a (3x9) at one compound vector."""
    ti, rho, bij = a[2], a[6], a[7]
    c, s = np.cos(ti + bij), np.sin(ti + bij)
    # newcomer pose in the common frame w.r.t. (pose_i, rho, bij, third)
    E = np.zeros((3, 9))
    E[:, 0:3] = [[1.0, 0.0, -rho * s], [0.0, 1.0, rho * c], [0.0, 0.0, 1.0]]
    E[:, 6] = [c, s, 0.0]
    E[:, 7] = [-rho * s, rho * c, 0.0 if measured_heading else 1.0]
    E[:, 8] = [0.0, 0.0, 1.0 if measured_heading else -1.0]
    pj = _newcomer_pose(a[None, :], measured_heading)[0]
    inv = inverse_rows(a[None, 3:6])[0]
    Ja, Jb = compose_jacobians(pj, inv)
    J = Ja @ E
    J[:, 3:6] += Jb @ inverse_jacobian(a[3:6])
    return J


def combine_ranges(r_ij: float, r_ji: float, var_ij: float, var_ji: float) -> tuple[float, float]:
    """rho_m and its variance from the two independent range measurements
    (their inverse-variance weighted mean; the plain mean for equal variances)."""
    w = var_ji / (var_ij + var_ji)
    return w * r_ij + (1.0 - w) * r_ji, var_ij * var_ji / (var_ij + var_ji)


def relative_pose(
    kind: str, pose_i, P_i, pose_j, P_j, Z, R, ut: UTParams, measured_heading: bool = False
) -> RelativePose:
    """Eq. 6: T and its covariance from the compound Gaussian."""
    mean = np.concatenate([pose_i, pose_j, Z])
    cov = np.zeros((9, 9))
    cov[0:3, 0:3] = P_i
    cov[3:6, 3:6] = P_j
    cov[6:9, 6:9] = R
    T, A, Q = linearize(
        kind,
        lambda a: start_frame(a, measured_heading),
        lambda a: start_frame_jacobian(a, measured_heading),
        mean,
        cov,
        ut,
        angles_out=(2,),
    )
    full = A @ cov @ A.T + Q
    return RelativePose(T=T, cov=0.5 * (full + full.T), A=A, Q=Q, Z=np.asarray(Z, float), R=np.asarray(R, float))
