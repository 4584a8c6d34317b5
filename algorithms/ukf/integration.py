"""The merge: a newcomer's pose and map join the common filter.

Given the relative pose T of the newcomer's start frame (`relative_pose`,
eq. 6), every block b of the newcomer's own filter (its pose, each
landmark) is mapped into the common frame, y_b = T (+) b. T is correlated
with robot i's pose in the common filter and with the newcomer's pose in
its own (it was computed from both), so the joint Gaussian of
s = (common state, T, newcomer state) is built first: Cov(common, T) =
P_c,i A_i^T and Cov(T, newcomer) = A_j P_j,newcomer, from T's linearisation
A = (A_i, A_j, A_Z). Each y_b is then linearised in (T, b) as every step of
the filter is (sigma points over the 5 or 6 numbers of (T, b), or the
Jacobian), and the new state (common state, y_pose, y_landmarks) = M s with
covariance M Cov(s) M^T plus each block's residual. Residuals between
blocks (the second-order effect of the same uncertain rotation on two
landmarks) are not carried: the one approximation beyond the filter's own.

Duplicates, landmarks both maps hold (same id with `association: known`;
otherwise pairs within `association_gate` of each other, Mahalanobis
distance of their difference): `ignore` drops the newcomer's copy (the
paper); `fuse` first applies the constraint "both copies are one point" as
a noise-free linear measurement, then drops the copy, so the common
landmark gains what the newcomer knew about it.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from mrslam.algorithms.ukf.association import match_duplicates
from mrslam.algorithms.ukf.linearize import linearize
from mrslam.algorithms.ukf.models import (
    compose_jacobians,
    compose_rows,
    transform_point_jacobians,
    transform_points_rows,
)
from mrslam.algorithms.ukf.relative_pose import RelativePose
from mrslam.algorithms.ukf.slam_filter import SlamFilter
from mrslam.core.se2 import wrap


@dataclass
class IntegrationResult:
    transformed: list[int] = field(default_factory=list)  # newcomer keys now in the common map
    duplicates: list[tuple[int, int]] = field(default_factory=list)  # (newcomer key, common key)


def _pose_block(a):
    return compose_rows(a[:, 0:3], a[:, 3:6])


def _pose_block_jac(a):
    Ja, Jb = compose_jacobians(a[0:3], a[3:6])
    return np.hstack([Ja, Jb])


def _point_block(a):
    return transform_points_rows(a[:, 0:3], a[:, 3:5])


def _point_block_jac(a):
    JT, Jm = transform_point_jacobians(a[0:3], a[3:5])
    return np.hstack([JT, Jm])


def integrate(
    common: SlamFilter, local: SlamFilter, robot: str, newcomer: str, rel: RelativePose, duplicates: str
) -> IntegrationResult:
    kind, ut = common.kind, common.params.ut
    nc, nl = common.state.n, local.state.n
    xc, Pc = common.state.mean().copy(), common.state.cov().copy()
    xl, Pl = local.state.mean().copy(), local.state.cov().copy()
    si, sj = common.robots[robot].slot, local.robots[newcomer].slot

    # joint Gaussian of s = (common, T, newcomer)
    N = nc + 3 + nl
    S = np.zeros((N, N))
    S[:nc, :nc] = Pc
    S[nc : nc + 3, nc : nc + 3] = rel.cov
    S[nc + 3 :, nc + 3 :] = Pl
    C_cT = Pc[:, si : si + 3] @ rel.A[:, 0:3].T
    C_Tl = rel.A[:, 3:6] @ Pl[sj : sj + 3, :]
    S[:nc, nc : nc + 3], S[nc : nc + 3, :nc] = C_cT, C_cT.T
    S[nc : nc + 3, nc + 3 :], S[nc + 3 :, nc : nc + 3] = C_Tl, C_Tl.T

    blocks = [(None, sj, 3)] + [(key, local.landmarks[key], 2) for key in sorted(local.landmarks)]
    means, As, Qs = [], [], []
    for key, l0, d in blocks:
        sl = np.r_[nc : nc + 3, nc + 3 + l0 : nc + 3 + l0 + d]
        mean = np.concatenate([rel.T, xl[l0 : l0 + d]])
        if key is None:
            y, A, Q = linearize(kind, _pose_block, _pose_block_jac, mean, S[np.ix_(sl, sl)], ut, angles_out=(2,))
        else:
            y, A, Q = linearize(kind, _point_block, _point_block_jac, mean, S[np.ix_(sl, sl)], ut)
        means.append(y)
        As.append((sl, A))
        Qs.append(Q)

    rows = nc + sum(d for _, _, d in blocks)
    M = np.zeros((rows, N))
    M[:nc, :nc] = np.eye(nc)
    x_new = np.concatenate([xc] + means)
    resid = np.zeros((rows, rows))
    r0 = nc
    for (sl, A), Q, (_, _, d) in zip(As, Qs, blocks, strict=True):
        M[r0 : r0 + d, sl] = A
        resid[r0 : r0 + d, r0 : r0 + d] = Q
        r0 += d
    P_new = M @ S @ M.T + resid
    P_new = 0.5 * (P_new + P_new.T)

    # new layout: common state, newcomer pose at nc, landmarks after it
    new_slots = {}
    r0 = nc + 3
    for key, _, d in blocks[1:]:
        assert key is not None  # blocks[0] is the newcomer's pose, the rest landmarks
        new_slots[key] = r0
        r0 += d
    x_new[nc + 2] = wrap(x_new[nc + 2])

    result = IntegrationResult()
    pairs = _duplicates(common, local, new_slots, x_new, P_new)
    drop = []
    for new_key, common_key in pairs:
        if duplicates == "fuse":
            x_new, P_new = _fuse(x_new, P_new, common.landmarks[common_key], new_slots[new_key])
            common.seen_ids.setdefault(common_key, Counter()).update(local.seen_ids.get(new_key, {}))
        drop.append(new_slots[new_key])
        result.duplicates.append((new_key, common_key))
    keep = np.ones(len(x_new), dtype=bool)
    for i in drop:
        keep[i : i + 2] = False
    index_after = np.cumsum(keep) - 1
    x_new, P_new = x_new[keep], P_new[np.ix_(keep, keep)]

    tr = local.robots.pop(newcomer)
    headings = np.append(common.state.heading_index, nc + 2)
    common.state.set(x_new, P_new, headings)
    common.state.x[headings] = wrap(common.state.x[headings])
    tr.slot = nc
    tr.local_until = tr.count
    tr.start_in_common = rel.T.copy()
    common.robots[newcomer] = tr
    dup_keys = {k for k, _ in pairs}
    for key, slot in new_slots.items():
        if key in dup_keys:
            continue
        common.landmarks[key] = int(index_after[slot])
        common.origin[key] = local.origin[key]
        common.seen_ids[key] = local.seen_ids.get(key, Counter())
        result.transformed.append(key)
    return result


def _duplicates(
    common: SlamFilter, local: SlamFilter, new_slots: dict, x: np.ndarray, P: np.ndarray
) -> list[tuple[int, int]]:
    if common.params.association == "known":
        return [(k, k) for k in sorted(new_slots) if k in common.landmarks]
    new_keys, old_keys = sorted(new_slots), sorted(common.landmarks)
    d2 = np.full((len(new_keys), len(old_keys)), np.inf)
    for a, nk in enumerate(new_keys):
        i = new_slots[nk]
        for b, ok in enumerate(old_keys):
            j = common.landmarks[ok]
            delta = x[i : i + 2] - x[j : j + 2]
            C = P[i : i + 2, i : i + 2] + P[j : j + 2, j : j + 2] - P[i : i + 2, j : j + 2] - P[j : j + 2, i : i + 2]
            try:
                d2[a, b] = float(delta @ np.linalg.solve(C, delta))
            except np.linalg.LinAlgError:
                continue
    return [(new_keys[a], old_keys[b]) for a, b in match_duplicates(d2, common.params.association_gate)]


def _fuse(x: np.ndarray, P: np.ndarray, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
    """Condition on x[i:i+2] == x[j:j+2] (a noise-free linear measurement)."""
    n = len(x)
    H = np.zeros((2, n))
    H[:, i : i + 2] = np.eye(2)
    H[:, j : j + 2] = -np.eye(2)
    PHt = P @ H.T
    S = H @ PHt
    K = np.linalg.solve(S, PHt.T).T
    x = x - K @ (H @ x)
    P = P - K @ S @ K.T
    return x, 0.5 * (P + P.T)
