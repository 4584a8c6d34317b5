"""The models both filters share: unicycle motion driven by odometry, and
range-bearing observation of point landmarks, with their analytic
Jacobians (the EKF's linearisation; the UKF never calls them).

Motion. Odometry reports a twist (v, omega) held over each interval dt.
The filter's motion noise enters the increments it integrates, the
travelled arc s = v dt + e_s and the turn phi = omega dt + e_phi, so the
noise is part of the state the sigma points span (the paper's augmented
state, eq. 1-2), not an additive term on the pose. The pose moves along
the arc, exactly as `mrslam.datasets.mrclam.integrate_odometry` integrates
the same twist:

    x' = x + s sinc(phi / 2) cos(theta + phi / 2)
    y' = y + s sinc(phi / 2) sin(theta + phi / 2)
    theta' = theta + phi

The increment variances grow linearly with time, distance and turn, so
that the noise a trajectory accumulates does not depend on the odometry
rate (variances that grow with the square of the increment, as in the
textbook odometry model, vanish as the rate goes up):

    var(e_s)   = trans_var_rate dt + trans_var_dist |v dt|
    var(e_phi) = rot_var_rate dt + rot_var_dist |v dt| + rot_var_turn |omega dt|

Observation. z = (range, bearing) of landmark m from pose x, plus white
Gaussian noise; bearings relative to the heading. The range's standard
deviation may grow with the range (range_sd + range_sd_per_m * range, set
from the measured range): MRCLAM's camera ranges are ~5 cm good at 1 m and
~25 cm at 5 m.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from mrslam.core.se2 import wrap

_TWO_PI = 2.0 * math.pi


@nb.njit(cache=True)
def wrap_angle(a):
    """To [-pi, pi): the jitted twin of `se2.wrap`, with its guard against
    the modulo rounding a tiny negative angle up to exactly pi."""
    w = (a + math.pi) % _TWO_PI - math.pi
    return w - _TWO_PI if w >= math.pi else w


@nb.njit(cache=True)
def _sinc(u):
    """sin(u) / u and its derivative, with the series where u -> 0."""
    if abs(u) < 1e-4:
        return 1.0 - u * u / 6.0, -u / 3.0
    s = math.sin(u)
    return s / u, (u * math.cos(u) - s) / (u * u)


@nb.njit(cache=True)
def motion(x, y, th, s, phi):
    """Pose after travelling arc `s` while turning by `phi`."""
    k, _ = _sinc(0.5 * phi)
    chord = s * k
    a = th + 0.5 * phi
    return x + chord * math.cos(a), y + chord * math.sin(a), wrap_angle(th + phi)


@nb.njit(cache=True)
def motion_jacobians(th, s, phi, F, G):
    """F = d pose' / d pose (3x3) and G = d pose' / d (s, phi) (3x2), in place."""
    k, dk = _sinc(0.5 * phi)
    chord = s * k
    dchord = 0.5 * s * dk
    a = th + 0.5 * phi
    c, sn = math.cos(a), math.sin(a)
    F[:, :] = 0.0
    F[0, 0] = 1.0
    F[1, 1] = 1.0
    F[2, 2] = 1.0
    F[0, 2] = -chord * sn
    F[1, 2] = chord * c
    G[0, 0] = k * c
    G[1, 0] = k * sn
    G[2, 0] = 0.0
    G[0, 1] = dchord * c - 0.5 * chord * sn
    G[1, 1] = dchord * sn + 0.5 * chord * c
    G[2, 1] = 1.0


@nb.njit(cache=True)
def motion_noise(v, w, dt, q):
    """Variances of (e_s, e_phi) over one interval; q = (trans_var_rate,
    trans_var_dist, rot_var_rate, rot_var_dist, rot_var_turn)."""
    dist = abs(v * dt)
    var_s = q[0] * dt + q[1] * dist
    var_phi = q[2] * dt + q[3] * dist + q[4] * abs(w * dt)
    return var_s, var_phi


@nb.njit(cache=True)
def observe(x, y, th, mx, my):
    """(range, bearing) of landmark (mx, my) from pose (x, y, th)."""
    dx = mx - x
    dy = my - y
    return math.hypot(dx, dy), wrap_angle(math.atan2(dy, dx) - th)


@nb.njit(cache=True)
def observe_jacobian(x, y, th, mx, my, H):
    """H = d (range, bearing) / d (x, y, th, mx, my) (2x5), in place."""
    dx = mx - x
    dy = my - y
    q = dx * dx + dy * dy
    r = math.sqrt(q)
    H[0, 0] = -dx / r
    H[0, 1] = -dy / r
    H[0, 2] = 0.0
    H[0, 3] = dx / r
    H[0, 4] = dy / r
    H[1, 0] = dy / q
    H[1, 1] = -dx / q
    H[1, 2] = -1.0
    H[1, 3] = -dy / q
    H[1, 4] = dx / q


@nb.njit(cache=True)
def inverse_observe(x, y, th, r, b):
    """The landmark position that (range r, bearing b) from pose (x, y, th) puts it at."""
    a = th + b
    return x + r * math.cos(a), y + r * math.sin(a)


@nb.njit(cache=True)
def inverse_observe_jacobians(th, r, b, Gx, Gz):
    """Gx = d m / d pose (2x3), Gz = d m / d (r, b) (2x2), in place."""
    a = th + b
    c, s = math.cos(a), math.sin(a)
    Gx[0, 0] = 1.0
    Gx[0, 1] = 0.0
    Gx[0, 2] = -r * s
    Gx[1, 0] = 0.0
    Gx[1, 1] = 1.0
    Gx[1, 2] = r * c
    Gz[0, 0] = c
    Gz[0, 1] = -r * s
    Gz[1, 0] = s
    Gz[1, 1] = r * c


# ---------------------------------------------------------------------------
# Rigid-frame geometry of the merge step (numpy, vectorised over rows: the
# unscented transform evaluates them at all sigma points at once).


def compose_rows(a, b):
    """a (+) b for (N, 3) rows."""
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    return np.column_stack(
        [a[:, 0] + c * b[:, 0] - s * b[:, 1], a[:, 1] + s * b[:, 0] + c * b[:, 1], wrap(a[:, 2] + b[:, 2])]
    )


def compose_jacobians(a, b):
    """d (a (+) b) / d a and / d b at single poses a, b (each 3x3)."""
    c, s = np.cos(a[2]), np.sin(a[2])
    Ja = np.array([[1.0, 0.0, -s * b[0] - c * b[1]], [0.0, 1.0, c * b[0] - s * b[1]], [0.0, 0.0, 1.0]])
    Jb = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return Ja, Jb


def inverse_rows(a):
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    return np.column_stack([-c * a[:, 0] - s * a[:, 1], s * a[:, 0] - c * a[:, 1], wrap(-a[:, 2])])


def inverse_jacobian(a):
    c, s = np.cos(a[2]), np.sin(a[2])
    return np.array([[-c, -s, s * a[0] - c * a[1]], [s, -c, c * a[0] + s * a[1]], [0.0, 0.0, -1.0]])


def transform_points_rows(T, m):
    """Points m (N, 2) given in frame T (N, 3), in T's parent frame."""
    c, s = np.cos(T[:, 2]), np.sin(T[:, 2])
    return np.column_stack([T[:, 0] + c * m[:, 0] - s * m[:, 1], T[:, 1] + s * m[:, 0] + c * m[:, 1]])


def transform_point_jacobians(T, m):
    """d (T * m) / d T (2x3) and / d m (2x2) at a single T, m."""
    c, s = np.cos(T[2]), np.sin(T[2])
    JT = np.array([[1.0, 0.0, -s * m[0] - c * m[1]], [0.0, 1.0, c * m[0] - s * m[1]]])
    Jm = np.array([[c, -s], [s, c]])
    return JT, Jm
