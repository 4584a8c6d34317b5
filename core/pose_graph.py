"""A 2-D pose graph as plain arrays: what the g2o reader
(`datasets.g2o`) returns and the pose-graph back end
(`algorithms.posegraph.backend`) optimises."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PoseGraph2D:
    """Vertices (ids in file order, initial poses) and edges (endpoints by
    vertex id, measurement, 3x3 information)."""

    vertex_id: np.ndarray
    vertex_pose: np.ndarray
    edge_from: np.ndarray
    edge_to: np.ndarray
    edge_measurement: np.ndarray
    edge_information: np.ndarray
    fixed: np.ndarray

    @property
    def n_vertices(self) -> int:
        return len(self.vertex_id)

    @property
    def n_edges(self) -> int:
        return len(self.edge_from)
