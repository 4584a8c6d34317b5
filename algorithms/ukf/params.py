"""Parameters of the multi-robot UKF / EKF SLAM, validated once.

The configuration carries each data set's sensor noise (which the paper
leaves to the user) in `per_dataset` entries beside the shared algorithm
settings (`algorithms.params.for_dataset`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrslam.algorithms.ukf.unscented import UTParams, check_ut_params

FILTERS = ("ukf", "ekf")
INITS = ("oracle", "encounter")
ASSOCIATIONS = ("known", "nearest")
DUPLICATES = ("ignore", "fuse")
ENCOUNTER_HEADINGS = ("bearings", "measured")
PRE_MERGE = ("transform", "drop")


@dataclass(frozen=True)
class SlamParams:
    filter: str = "ukf"  # ukf: sigma points (the paper); ekf: the twin with analytic Jacobians
    init: str = "oracle"  # oracle: known initial poses; encounter: unknown, merge at meetings
    association: str = "known"  # known: the data set's landmark ids; nearest: Mahalanobis NN
    duplicates: str = "ignore"  # at a merge, the newcomer's copies of known landmarks (paper: ignore)

    # Unscented transform scaling (applied to the dimension of each step's
    # sigma-point set; see `unscented`).
    ut_alpha: float = 1.0
    ut_beta: float = 2.0
    ut_kappa: float = 0.0

    # Motion noise (see `models`): variance per second, per metre, per radian.
    trans_var_rate: float = 1e-4  # m^2/s
    trans_var_dist: float = 1e-3  # m^2/m
    rot_var_rate: float = 1e-3  # rad^2/s
    rot_var_dist: float = 1e-3  # rad^2/m
    rot_var_turn: float = 1e-3  # rad^2/rad

    # Landmark measurements.
    range_sd: float = 0.1  # m, plus range_sd_per_m times the range
    range_sd_per_m: float = 0.0  # camera ranges (MRCLAM) get worse with distance
    bearing_sd: float = 0.02  # rad
    # Robot-robot detections (None: same as the landmark measurements).
    detection_range_sd: float | None = None
    detection_bearing_sd: float | None = None
    detection_range_sd_per_m: float | None = None
    detection_heading_sd: float = 0.1  # rad, only with encounter_heading: measured

    # Gates are squared Mahalanobis distances of a 2-D innovation.
    outlier_gate: float | None = 16.0  # reject a known-id measurement beyond this (None: never)
    association_gate: float = 9.21  # nearest: accept the best landmark within this (chi2 99 %)
    new_landmark_gate: float = 25.0  # nearest: a new landmark only beyond this from all

    # Encounters (init: encounter).
    pair_window: float = 0.5  # s between the two robots' detections of each other
    range_agreement: float = 3.0  # the two ranges must agree within this many sd
    encounter_heading: str = "bearings"  # bearings: eq. 4-5 (paper); measured: the data set's relative heading

    initial_pose_sd: tuple = (0.0, 0.0, 0.0)  # known initial poses: their uncertainty (x, y [m], theta [rad])
    output_rate: float = 10.0  # Hz of returned poses (at odometry stamps); 0: every stamp
    pre_merge_trajectory: str = "transform"  # a newcomer's poses before its merge: mapped by the merge, or dropped
    psd_check_every: int = 500  # updates between full eigenvalue checks of the covariance

    def __post_init__(self):
        _one_of("filter", self.filter, FILTERS)
        _one_of("init", self.init, INITS)
        _one_of("association", self.association, ASSOCIATIONS)
        _one_of("duplicates", self.duplicates, DUPLICATES)
        _one_of("encounter_heading", self.encounter_heading, ENCOUNTER_HEADINGS)
        _one_of("pre_merge_trajectory", self.pre_merge_trajectory, PRE_MERGE)
        for f in (
            "trans_var_rate",
            "trans_var_dist",
            "rot_var_rate",
            "rot_var_dist",
            "rot_var_turn",
            "pair_window",
            "output_rate",
            "detection_heading_sd",
            "range_sd_per_m",
        ):
            v = getattr(self, f)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{f} must be a finite number >= 0, got {v!r}")
        for f in ("range_sd", "bearing_sd", "association_gate", "new_landmark_gate", "range_agreement"):
            v = getattr(self, f)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{f} must be a finite number > 0, got {v!r}")
        for f in ("detection_range_sd", "detection_bearing_sd", "outlier_gate"):
            v = getattr(self, f)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise ValueError(f"{f} must be None or a finite number > 0, got {v!r}")
        v = self.detection_range_sd_per_m
        if v is not None and not (np.isfinite(v) and v >= 0):
            raise ValueError(f"detection_range_sd_per_m must be None or a finite number >= 0, got {v!r}")
        if self.new_landmark_gate < self.association_gate:
            raise ValueError("new_landmark_gate must be >= association_gate")
        if len(self.initial_pose_sd) != 3 or not all(np.isfinite(v) and v >= 0 for v in self.initial_pose_sd):
            raise ValueError(f"initial_pose_sd must be three numbers >= 0, got {self.initial_pose_sd!r}")
        if self.psd_check_every < 1:
            raise ValueError("psd_check_every must be >= 1")
        check_ut_params(self.ut)

    @property
    def ut(self) -> UTParams:
        return UTParams(self.ut_alpha, self.ut_beta, self.ut_kappa)

    @property
    def motion_q(self) -> np.ndarray:
        return np.array(
            [self.trans_var_rate, self.trans_var_dist, self.rot_var_rate, self.rot_var_dist, self.rot_var_turn]
        )

    def range_var(self, r: float) -> float:
        return (self.range_sd + self.range_sd_per_m * r) ** 2

    def detection_range_var(self, r: float) -> float:
        a = self.range_sd if self.detection_range_sd is None else self.detection_range_sd
        b = self.range_sd_per_m if self.detection_range_sd_per_m is None else self.detection_range_sd_per_m
        return (a + b * r) ** 2

    @property
    def detection_bearing_var(self) -> float:
        return (self.bearing_sd if self.detection_bearing_sd is None else self.detection_bearing_sd) ** 2


def _one_of(name: str, value, allowed) -> None:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(allowed)}; got {value!r}")
