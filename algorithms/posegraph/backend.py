"""Noise models, graph building from a g2o pose graph, and the two solvers.

`Smoother` keeps every factor added so far and a current estimate, and
solves either in batch (Levenberg-Marquardt over the whole graph each time
`optimize()` is called) or incrementally (iSAM2: each `optimize()` hands
only the new factors and variables to the Bayes tree). Front ends call
`optimize()` as often as they need a fresh estimate; in batch mode that is
the expensive choice, so they call it rarely.

GTSAM's `error()` is half the sum of squared whitened residuals; `chi2`
below is twice that, the figure g2o prints.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from mrslam.core.pose_graph import PoseGraph2D

from .keys import pose_key

SOLVERS = ("batch", "isam2")
KERNELS = (None, "none", "huber", "cauchy")


@dataclass(frozen=True)
class SolverParams:
    max_iterations: int = 100
    relative_error_tol: float = 1e-6
    absolute_error_tol: float = 1e-6
    # iSAM2: relinearise a variable when its update exceeds this (rad, m),
    # checking every `relinearize_skip` updates; on M3500 0.05 / 5 ends at
    # chi2 146.09 (0.01 / 1: 146.08) in half the time
    relinearize_threshold: float = 0.05
    relinearize_skip: int = 5
    # iSAM2 runs one Gauss-Newton step per update; a final solve repeats
    # empty updates until the error stops falling, at most this many times
    final_isam2_updates: int = 10


def diagonal(sigmas) -> gtsam.noiseModel.Base:
    return gtsam.noiseModel.Diagonal.Sigmas(np.asarray(sigmas, dtype=float))


def gaussian(covariance=None, information=None) -> gtsam.noiseModel.Base:
    if information is not None:
        return gtsam.noiseModel.Gaussian.Information(np.asarray(information, dtype=float))
    return gtsam.noiseModel.Gaussian.Covariance(np.asarray(covariance, dtype=float))


def robust(noise: gtsam.noiseModel.Base, kernel: str | None, k: float) -> gtsam.noiseModel.Base:
    """`noise` under an M-estimator: residuals beyond `k` (in whitened units,
    i.e. standard deviations) weigh less, so one wrong constraint cannot pull
    the whole graph; Cauchy gives up on gross outliers more than Huber."""
    if kernel in (None, "none"):
        return noise
    if kernel == "huber":
        return gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(k), noise)
    if kernel == "cauchy":
        return gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Cauchy.Create(k), noise)
    raise ValueError(f"robust kernel {kernel!r} is not one of {KERNELS}")


def pose2(p) -> gtsam.Pose2:
    return gtsam.Pose2(float(p[0]), float(p[1]), float(p[2]))


def as_array(p: gtsam.Pose2) -> np.ndarray:
    return np.array([p.x(), p.y(), p.theta()])


def poses_of(values: gtsam.Values, keys) -> np.ndarray:
    return np.array([as_array(values.atPose2(k)) for k in keys]).reshape(-1, 3)


def chi2(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values) -> float:
    return 2.0 * graph.error(values)


def graph_from_g2o(
    pg: PoseGraph2D, robot: int = 1, kernel: str | None = None, k: float = 1.345, prior_sigma: float = 1e-6
) -> tuple[gtsam.NonlinearFactorGraph, gtsam.Values, list[int]]:
    """Factor graph, initial values and keys (in vertex order) of a g2o
    graph; the FIX vertices, or else the first vertex, get a tight prior
    at their initial pose to fix the gauge."""
    index = {int(v): i for i, v in enumerate(pg.vertex_id)}
    keys = [pose_key(robot, i) for i in range(pg.n_vertices)]
    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    for key, p in zip(keys, pg.vertex_pose, strict=True):
        values.insert(key, pose2(p))
    anchors = [index[int(v)] for v in pg.fixed] or [0]
    for i in anchors:
        graph.add(gtsam.PriorFactorPose2(keys[i], pose2(pg.vertex_pose[i]), diagonal([prior_sigma] * 3)))
    for a, b, z, info in zip(pg.edge_from, pg.edge_to, pg.edge_measurement, pg.edge_information, strict=True):
        graph.add(
            gtsam.BetweenFactorPose2(
                keys[index[int(a)]], keys[index[int(b)]], pose2(z), robust(gaussian(information=info), kernel, k)
            )
        )
    return graph, values, keys


@dataclass
class BatchReport:
    iterations: int
    error_initial: float
    error_final: float


def optimize_batch(
    graph: gtsam.NonlinearFactorGraph, initial: gtsam.Values, settings: SolverParams = SolverParams()
) -> tuple[gtsam.Values, BatchReport]:
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(settings.max_iterations)
    params.setRelativeErrorTol(settings.relative_error_tol)
    params.setAbsoluteErrorTol(settings.absolute_error_tol)
    optimizer = gtsam.LevenbergMarquardtOptimizer(graph, initial, params)
    e0 = graph.error(initial)
    result = optimizer.optimize()
    return result, BatchReport(iterations=optimizer.iterations(), error_initial=e0, error_final=graph.error(result))


def isam2(settings: SolverParams = SolverParams()) -> gtsam.ISAM2:
    params = gtsam.ISAM2Params()
    params.setRelinearizeThreshold(settings.relinearize_threshold)
    params.relinearizeSkip = settings.relinearize_skip
    return gtsam.ISAM2(params)


class Smoother:
    """All factors so far and the current estimate, solved in `mode`
    ("batch" or "isam2"). New factors and variables wait in a queue until
    `optimize()`; `pose()` sees queued variables too."""

    def __init__(self, mode: str = "batch", settings: SolverParams = SolverParams()):
        if mode not in SOLVERS:
            raise ValueError(f"solver {mode!r} is not one of {SOLVERS}")
        self.mode = mode
        self.settings = settings
        self.graph = gtsam.NonlinearFactorGraph()
        self._new_factors = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._values = gtsam.Values()  # batch: the estimate
        self._isam = isam2(settings) if mode == "isam2" else None
        self._cache: gtsam.Values | None = None
        self._memo: dict[int, gtsam.Pose2] = {}
        self._n_solved = 0
        self.optimizations = 0

    def add(self, factors: gtsam.NonlinearFactorGraph | None = None, values: gtsam.Values | None = None) -> None:
        if factors is not None and factors.size():
            self.graph.push_back(factors)
            self._new_factors.push_back(factors)
        if values is not None and values.size():
            self._new_values.insert(values)

    @property
    def size(self) -> int:
        """Variables, solved and queued."""
        return self._n_solved + self._new_values.size()

    def add_factor(self, factor) -> None:
        self.graph.add(factor)
        self._new_factors.add(factor)

    def insert(self, key: int, value) -> None:
        self._new_values.insert(key, value)

    def exists(self, key: int) -> bool:
        return self._new_values.exists(key) or self._solved_exists(key)

    def _solved_exists(self, key: int) -> bool:
        return self._isam.valueExists(key) if self._isam is not None else self._values.exists(key)

    @property
    def pending(self) -> bool:
        return bool(self._new_factors.size() or self._new_values.size())

    def pose(self, key: int) -> gtsam.Pose2:
        if self._new_values.exists(key):
            return self._new_values.atPose2(key)
        if self._isam is not None:
            if self._cache is not None:
                return self._cache.atPose2(key)
            # a full back-substitution costs as much as thousands of these,
            # and a front end asks for few keys between updates
            if key not in self._memo:
                self._memo[key] = self._isam.calculateEstimatePose2(key)
            return self._memo[key]
        return self._values.atPose2(key)

    def poses(self, keys) -> np.ndarray:
        """Current estimates (N, 3) of many pose keys at once."""
        if self._isam is not None and self._cache is None:
            self._cache = self._isam.calculateEstimate()
        solved = self._cache if self._isam is not None else self._values
        assert solved is not None
        out = np.empty((len(keys), 3))
        for n, k in enumerate(keys):
            p = self._new_values.atPose2(k) if self._new_values.exists(k) else solved.atPose2(k)
            out[n] = (p.x(), p.y(), p.theta())
        return out

    def point(self, key: int) -> np.ndarray:
        if self._new_values.exists(key):
            return np.asarray(self._new_values.atPoint2(key))
        if self._isam is not None:
            if self._cache is not None:
                return np.asarray(self._cache.atPoint2(key))
            return np.asarray(self._isam.calculateEstimatePoint2(key))
        return np.asarray(self._values.atPoint2(key))

    def optimize(self, final: bool = False) -> None:
        """Bring the estimate up to date with everything added; `final`
        lets iSAM2 iterate to convergence."""
        if not self.pending and not final:
            return
        self.optimizations += 1
        self._n_solved += self._new_values.size()
        if self._isam is None:
            self._values.insert(self._new_values)
            self._values, _ = optimize_batch(self.graph, self._values, self.settings)
        else:
            self._isam.update(self._new_factors, self._new_values)
            if final:
                # force: relinearise now rather than at the next multiple
                # of relinearize_skip
                last = self._isam.getFactorsUnsafe().error(self._isam.calculateEstimate())
                for _ in range(self.settings.final_isam2_updates):
                    self._isam.update(force_relinearize=True)
                    err = self._isam.getFactorsUnsafe().error(self._isam.calculateEstimate())
                    if last - err <= self.settings.relative_error_tol * max(last, 1e-12):
                        break
                    last = err
        self._new_factors = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._cache = None
        self._memo = {}

    def estimate(self) -> gtsam.Values:
        """Every variable's current value (queued ones at their initial guess)."""
        if self._isam is None:
            out = gtsam.Values(self._values)
        else:
            if self._cache is None:
                self._cache = self._isam.calculateEstimate()
            out = gtsam.Values(self._cache)
        out.insert(self._new_values)
        return out

    def error(self) -> float:
        return self.graph.error(self.estimate())

    def marginal_covariance(self, key: int) -> np.ndarray:
        self.optimize()
        if self._isam is not None:
            return self._isam.marginalCovariance(key)
        return gtsam.Marginals(self.graph, self._values).marginalCovariance(key)


def replay_incrementally(
    graph: gtsam.NonlinearFactorGraph, initial: gtsam.Values, keys: list[int], settings: SolverParams = SolverParams()
) -> Smoother:
    """Solve a pose graph the way a robot would build it: with iSAM2, one
    pose (in `keys` order) at a time together with the factors to earlier
    poses, each new pose placed by chaining its odometry factor (the one
    from the previous key) from the current estimate."""
    index = {k: i for i, k in enumerate(keys)}
    by_last: dict[int, list] = {}
    for f in range(graph.size()):
        factor = graph.at(f)
        by_last.setdefault(max(index[k] for k in factor.keys()), []).append(factor)
    sm = Smoother("isam2", settings)
    for i, key in enumerate(keys):
        guess = initial.atPose2(key)
        for factor in by_last.get(i, []):
            sm.add_factor(factor)
            if i and list(factor.keys()) == [keys[i - 1], key] and hasattr(factor, "measured"):
                guess = sm.pose(keys[i - 1]).compose(factor.measured())
        sm.insert(key, guess)
        sm.optimize()
    sm.optimize(final=True)
    return sm
