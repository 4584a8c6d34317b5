"""The numba loops that run either filter's block steps on the joint state:
`code` 0 is the unscented filter (`ukf_slam`), 1 the EKF (`ekf_slam`).

Kernels are cached on disk (numba `cache=True`). Numba's cache follows a
function's own file, not the files of the jitted functions it calls: after
editing `models`, `unscented`, `ukf_slam`, `ekf_slam` or `joint_gaussian`,
delete `algorithms/ukf/__pycache__` or the loops here keep the old code.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from mrslam.algorithms.ukf import ekf_slam, ukf_slam
from mrslam.algorithms.ukf.joint_gaussian import kalman_update, replace_block
from mrslam.algorithms.ukf.models import wrap_angle


@nb.njit(cache=True)
def _motion(code, x, P, n, i0, v, w, dt, q, ut, pose, Pb, mean, A, cov):
    for a in range(3):
        pose[a] = x[i0 + a]
        for b in range(3):
            Pb[a, b] = P[i0 + a, i0 + b]
    if code == 0:
        ok = ukf_slam.motion_step(pose, Pb, v, w, dt, q, ut, mean, A, cov)
    else:
        ok = ekf_slam.motion_step(pose, Pb, v, w, dt, q, ut, mean, A, cov)
    if ok:
        replace_block(x, P, n, i0, mean, A, cov)
    return ok


@nb.njit(cache=True)
def predict_run(code, x, P, n, i0, t, twist, k, t_cur, t_target, q, ut, stride, rec_t, rec_pose, rec_cov, count):
    """Advance one robot from t_cur to t_target; returns (k, t_cur, count, ok)."""
    N = t.shape[0]
    pose, mean = np.empty(3), np.empty(3)
    Pb, A, cov = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    while k + 1 < N and t[k + 1] <= t_target:
        dt = t[k + 1] - t_cur
        if dt > 0.0:
            if not _motion(code, x, P, n, i0, twist[k, 0], twist[k, 1], dt, q, ut, pose, Pb, mean, A, cov):
                return k, t_cur, count, False
        t_cur = t[k + 1]
        k += 1
        if k % stride == 0 or k == N - 1:
            rec_t[count] = t[k]
            for a in range(3):
                rec_pose[count, a] = x[i0 + a]
                for b in range(3):
                    rec_cov[count, a, b] = P[i0 + a, i0 + b]
            count += 1
    if k + 1 < N and t_target > t_cur:
        if not _motion(code, x, P, n, i0, twist[k, 0], twist[k, 1], t_target - t_cur, q, ut, pose, Pb, mean, A, cov):
            return k, t_cur, count, False
        t_cur = t_target
    return k, t_cur, count, True


@nb.njit(cache=True)
def observation_terms(code, x, P, ir, im, var_r, var_b, ut, zhat, H, S):
    idx = np.array([ir, ir + 1, ir + 2, im, im + 1])
    a = np.empty(5)
    Pa = np.empty((5, 5))
    for u in range(5):
        a[u] = x[idx[u]]
        for v in range(5):
            Pa[u, v] = P[idx[u], idx[v]]
    if code == 0:
        return ukf_slam.observation(a, Pa, var_r, var_b, ut, zhat, H, S)
    return ekf_slam.observation(a, Pa, var_r, var_b, ut, zhat, H, S)


@nb.njit(cache=True)
def innovation_distances(code, x, P, ir, slots, z0, z1, var_r, var_b, ut):
    """Squared Mahalanobis distance of z to each landmark at `slots` (inf
    where the terms cannot be computed)."""
    out = np.empty(slots.shape[0])
    zhat, H, S = np.empty(2), np.empty((2, 5)), np.empty((2, 2))
    for j in range(slots.shape[0]):
        if not observation_terms(code, x, P, ir, slots[j], var_r, var_b, ut, zhat, H, S):
            out[j] = np.inf
            continue
        n0 = z0 - zhat[0]
        n1 = wrap_angle(z1 - zhat[1])
        det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
        if not det > 0.0:
            out[j] = np.inf
            continue
        out[j] = (S[1, 1] * n0 * n0 - 2.0 * S[0, 1] * n0 * n1 + S[0, 0] * n1 * n1) / det
    return out


# outcomes of `measurement_update`
UPDATED, REJECTED, BAD_TERMS, BAD_INNOVATION = 0, 1, 2, 3


@nb.njit(cache=True)
def measurement_update(code, x, P, n, ir, im, z0, z1, var_r, var_b, ut, gate, headings):
    """Update with (range z0, bearing z1) of the landmark at im seen from the
    robot at ir, unless its squared Mahalanobis distance exceeds `gate`
    (inf: no gate). Returns (outcome, distance)."""
    zhat, H, S = np.empty(2), np.empty((2, 5)), np.empty((2, 2))
    if not observation_terms(code, x, P, ir, im, var_r, var_b, ut, zhat, H, S):
        return BAD_TERMS, np.nan
    nu = np.empty(2)
    nu[0] = z0 - zhat[0]
    nu[1] = wrap_angle(z1 - zhat[1])
    det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
    if not (det > 0.0 and S[0, 0] > 0.0):
        return BAD_INNOVATION, np.nan
    d2 = (S[1, 1] * nu[0] * nu[0] - 2.0 * S[0, 1] * nu[0] * nu[1] + S[0, 0] * nu[1] * nu[1]) / det
    if d2 > gate:
        return REJECTED, d2
    idx = np.array([ir, ir + 1, ir + 2, im, im + 1])
    if not kalman_update(x, P, n, idx, H, S, nu, headings):
        return BAD_INNOVATION, d2
    return UPDATED, d2
