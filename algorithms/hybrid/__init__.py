"""The hybrid multi-robot particle filter of Saeedi, Trentini and Li:
independent single-robot grid RBPFs until map merging finds a relative
pose, then particle regeneration (Algorithm 1) and batch update
(Algorithm 2) into one joint filter (Algorithm 3)."""

from .batch_update import BatchResult, batch_update, joint_weights, pair, populate
from .grids import blur_grid, warp_grid
from .joint_filter import HybridParams, HybridSLAM, MergeEvent
from .regeneration import LUP_OPTIONS, RegeneratedParticles, regenerate, sample_poses, transform_jacobian
from .tracked import TrackedFilter

__all__ = [
    "BatchResult",
    "HybridParams",
    "HybridSLAM",
    "LUP_OPTIONS",
    "MergeEvent",
    "RegeneratedParticles",
    "TrackedFilter",
    "batch_update",
    "blur_grid",
    "joint_weights",
    "pair",
    "populate",
    "regenerate",
    "sample_poses",
    "transform_jacobian",
    "warp_grid",
]
