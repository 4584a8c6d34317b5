"""Howard's multi-robot particle filter SLAM (IJRR 2006), the baseline of
the hybrid paper, on the grid RBPF engine `rbpf`: known initial poses, or
robots joining at their first encounter with causal and acausal (backward
replayed) queues."""

from .encounter import (
    DEFAULT_SIGMA,
    Detection,
    DetectionLog,
    collect_detections,
    mutual_heading,
    protocol_sigma,
    relative_pose,
    sample_relative_poses,
)
from .filter import ENGINE_DEFAULTS, INTERLEAVE, HowardFilter, HowardFilterParams, Member
from .queues import AcausalQueue, CausalQueue, RobotLog

__all__ = [
    "DEFAULT_SIGMA",
    "ENGINE_DEFAULTS",
    "INTERLEAVE",
    "AcausalQueue",
    "CausalQueue",
    "Detection",
    "DetectionLog",
    "HowardFilter",
    "HowardFilterParams",
    "Member",
    "RobotLog",
    "collect_detections",
    "mutual_heading",
    "protocol_sigma",
    "relative_pose",
    "sample_relative_poses",
]
