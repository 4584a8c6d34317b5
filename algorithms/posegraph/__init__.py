"""GTSAM pose-graph smoothing for multi-robot data: the back end (`backend`:
noise models, batch Levenberg-Marquardt, iSAM2), the key convention
(`keys`), and the graph builders for laser (`laser_graph`) and landmark
(`landmark_graph`) data sets and the method's parameters (`params`); the
method `posegraph` is the adapter `method.py`."""

from .backend import Smoother, SolverParams, chi2, graph_from_g2o, optimize_batch, robust
from .keys import landmark_key, pose_key
from .landmark_graph import LandmarkGraph
from .laser_graph import LaserGraph
from .params import PosegraphParams
from .registration import ate_rmse, fit_se2

__all__ = [
    "LandmarkGraph",
    "LaserGraph",
    "PosegraphParams",
    "Smoother",
    "SolverParams",
    "ate_rmse",
    "chi2",
    "fit_se2",
    "graph_from_g2o",
    "landmark_key",
    "optimize_batch",
    "pose_key",
    "robust",
]
