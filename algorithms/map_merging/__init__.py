"""Map merging by Hough spectra and Hough peak matching: the relative pose
of two occupancy maps, its covariance and whether to trust it (the step
`relativePose` of the hybrid method)."""

from .confirmation import MergeGate
from .hough import OccupancyImage, hough_transform, occupancy_image
from .merge import (
    Evidence,
    Hypothesis,
    MergeParams,
    MergeResult,
    carried_forward,
    evidence_at,
    recheck,
    relative_pose,
    transform_error,
)

__all__ = [
    "Evidence",
    "Hypothesis",
    "MergeGate",
    "MergeParams",
    "MergeResult",
    "OccupancyImage",
    "carried_forward",
    "evidence_at",
    "recheck",
    "hough_transform",
    "occupancy_image",
    "relative_pose",
    "transform_error",
]
