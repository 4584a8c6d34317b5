"""One SLAM filter (unscented or extended) over some robots and their map.

The known-initial-poses run has one filter for the team; the unknown case
has one per robot until the robots merge into the common one. A filter
holds the joint Gaussian (`joint_gaussian`), each robot's odometry cursor,
and the landmarks by key (the data set's id with `association: known`,
else a key of its own).

Prediction: a robot is advanced along its own odometry to the time of the
next event, one odometry interval at a time (a partial interval when the
event falls inside one), in a numba loop that also records the pose and
its covariance at the output stamps. Robots of one filter are all brought
to the time of each event before it is applied, so the filter processes
the data in time order; predictions of different robots commute exactly
(each touches its own block and the cross-covariances through its own
linearisation), so doing each robot's pending intervals in one call
changes nothing.
"""

from __future__ import annotations

import itertools
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from mrslam.algorithms.ukf import ekf_slam, ukf_slam
from mrslam.algorithms.ukf.association import nearest_landmark
from mrslam.algorithms.ukf.filter_steps import BAD_TERMS, REJECTED, UPDATED, measurement_update, predict_run
from mrslam.algorithms.ukf.joint_gaussian import JointState, append_block
from mrslam.algorithms.ukf.params import SlamParams
from mrslam.algorithms.ukf.unscented import CovarianceError

KINDS = {"ukf": 0, "ekf": 1}


class FilterError(ArithmeticError):
    """The filter cannot go on (indefinite covariance, non-finite numbers)."""


@dataclass
class RobotTrack:
    """A robot's odometry cursor and the poses recorded at output stamps.
    Commands twist[k] hold from t[k] to t[k + 1]; the cursor is at t_cur
    inside interval k."""

    name: str
    t: np.ndarray
    twist: np.ndarray
    stride: int
    k: int = 0
    t_cur: float = 0.0
    slot: int = -1
    # the records, allocated by __post_init__
    rec_t: np.ndarray = field(init=False, repr=False)
    rec_pose: np.ndarray = field(init=False, repr=False)
    rec_cov: np.ndarray = field(init=False, repr=False)
    count: int = 0
    # records [0, local_until) were made in the robot's own frame, before
    # its merge; start_in_common maps them to the common frame
    local_until: int = 0
    start_in_common: np.ndarray | None = None

    def __post_init__(self):
        self.t_cur = float(self.t[0])
        size = (len(self.t) - 1) // self.stride + 3
        self.rec_t = np.empty(size)
        self.rec_pose = np.empty((size, 3))
        self.rec_cov = np.empty((size, 3, 3))


class SlamFilter:
    def __init__(self, kind: str, params: SlamParams, keys: itertools.count | None = None):
        if kind not in KINDS:
            raise ValueError(f"filter kind must be one of {', '.join(KINDS)}, got {kind!r}")
        self.kind = kind
        self.code = KINDS[kind]
        self.params = params
        self.state = JointState()
        self.robots: dict[str, RobotTrack] = {}
        self.landmarks: dict[int, int] = {}  # key -> start index in the state
        self.origin: dict[int, str] = {}  # key -> robot that initialised it
        self.seen_ids: dict[int, Counter] = {}  # key -> data-set ids of its observations
        self.counts: Counter = Counter()
        self.keys = keys if keys is not None else itertools.count(1_000_000)
        self.motion_q = params.motion_q
        self.ut_array = params.ut.as_array()
        self.bearing_var = params.bearing_sd**2
        self._since_check = 0

    # -- robots ---------------------------------------------------------------

    def add_robot(self, track: RobotTrack, pose, cov) -> None:
        track.slot = self.state.add_block(np.asarray(pose, float), np.asarray(cov, float), heading=2)
        self.robots[track.name] = track
        if track.count == 0 and track.k == 0:
            _record(track, self.state)

    def predict_to(self, name: str, t: float) -> None:
        tr = self.robots[name]
        if t <= tr.t_cur or tr.k + 1 >= len(tr.t):
            return
        s = self.state
        k, t_cur, count, ok = predict_run(
            self.code,
            s.x,
            s.P,
            s.n,
            tr.slot,
            tr.t,
            tr.twist,
            tr.k,
            tr.t_cur,
            float(t),
            self.motion_q,
            self.ut_array,
            tr.stride,
            tr.rec_t,
            tr.rec_pose,
            tr.rec_cov,
            tr.count,
        )
        tr.k, tr.t_cur, tr.count = int(k), float(t_cur), int(count)
        if not ok:
            raise FilterError(
                f"{self.kind}: prediction of {name} at t={tr.t_cur:.3f} s: its pose covariance "
                f"is not positive semi-definite or the result is not finite"
            )

    def predict_all(self, t: float) -> None:
        for name in self.robots:
            self.predict_to(name, t)

    def finish(self) -> None:
        """Predict every robot to its last odometry stamp."""
        for name, tr in self.robots.items():
            self.predict_to(name, float(tr.t[-1]))

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        i = self.robots[name].slot
        return self.state.x[i : i + 3].copy(), self.state.P[i : i + 3, i : i + 3].copy()

    # -- landmarks ------------------------------------------------------------

    def observe(self, name: str, landmark_id: int, r: float, b: float, t: float) -> str:
        """Associate, then update or initialise; returns what happened."""
        tr = self.robots[name]
        z = np.array([r, b])
        p = self.params
        key: int | None
        if p.association == "known":
            key = int(landmark_id)
            if key not in self.landmarks:
                self._initialise(tr, key, z, t)
                self._note_id(key, landmark_id)
                return "initialised"
        else:
            key, verdict = nearest_landmark(self, tr.slot, z)
            if verdict == "new":
                key = next(self.keys)
                self._initialise(tr, key, z, t)
                self._note_id(key, landmark_id)
                return "initialised"
            if verdict == "ambiguous":
                self.counts["ambiguous"] += 1
                return "ambiguous"
            assert key is not None  # verdict "match"
        s = self.state
        gate = p.outlier_gate if (p.association == "known" and p.outlier_gate is not None) else np.inf
        outcome, d2 = measurement_update(
            self.code,
            s.x,
            s.P,
            s.n,
            tr.slot,
            self.landmarks[key],
            r,
            b,
            p.range_var(r),
            self.bearing_var,
            self.ut_array,
            gate,
            s.heading_index,
        )
        if outcome == REJECTED:
            self.counts["rejected"] += 1
            return "rejected"
        if outcome != UPDATED:
            why = (
                "the pose-landmark covariance is not positive semi-definite or not finite"
                if outcome == BAD_TERMS
                else "the innovation covariance is not positive definite"
            )
            raise FilterError(f"{self.kind}: update of {name} with landmark {landmark_id} at t={t:.3f} s: {why}")
        self.counts["updates"] += 1
        self.counts["nis_sum"] += d2
        self._note_id(key, landmark_id)
        self._maybe_check(t)
        return "updated"

    def _initialise(self, tr: RobotTrack, key: int, z: np.ndarray, t: float) -> None:
        s = self.state
        s.reserve(2)
        i = tr.slot
        mean, A, cov = np.empty(2), np.empty((2, 3)), np.empty((2, 2))
        pose = s.x[i : i + 3].copy()
        P = np.ascontiguousarray(s.P[i : i + 3, i : i + 3])
        step = ukf_slam.landmark_init if self.code == 0 else ekf_slam.landmark_init
        if not step(pose, P, z[0], z[1], self.params.range_var(z[0]), self.bearing_var, self.ut_array, mean, A, cov):
            raise FilterError(
                f"{self.kind}: new landmark {key} from {tr.name} at t={t:.3f} s: pose covariance "
                f"not positive semi-definite or result not finite"
            )
        self.landmarks[key] = s.n
        s.n = append_block(s.x, s.P, s.n, i, mean, A, cov)
        self.origin[key] = tr.name
        self.counts["landmarks_initialised"] += 1

    def _note_id(self, key: int, landmark_id: int) -> None:
        self.seen_ids.setdefault(key, Counter())[int(landmark_id)] += 1

    def _maybe_check(self, t: float) -> None:
        self._since_check += 1
        if self._since_check >= self.params.psd_check_every:
            self.check(t)

    def check(self, t: float) -> None:
        self._since_check = 0
        try:
            self.counts["psd_repairs"] += self.state.check_psd()
        except CovarianceError as exc:
            raise FilterError(f"{self.kind} at t={t:.3f} s: {exc}") from None

    def landmark_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Keys, positions (K, 2) and standard deviations (K, 2)."""
        keys = np.array(sorted(self.landmarks), dtype=np.int64)
        idx = np.array([self.landmarks[k] for k in keys], dtype=np.int64)
        x, P = self.state.x, self.state.P
        xy = np.column_stack([x[idx], x[idx + 1]]) if len(idx) else np.zeros((0, 2))
        var = np.column_stack([P[idx, idx], P[idx + 1, idx + 1]]) if len(idx) else np.zeros((0, 2))
        return keys, xy, np.sqrt(np.maximum(var, 0.0))


def _record(tr: RobotTrack, state: JointState) -> None:
    i = tr.slot
    tr.rec_t[tr.count] = tr.t[tr.k]
    tr.rec_pose[tr.count] = state.x[i : i + 3]
    tr.rec_cov[tr.count] = state.P[i : i + 3, i : i + 3]
    tr.count += 1
