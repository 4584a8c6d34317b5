"""Multi-robot simulator with exact ground truth.

    scenario = load_scenario("datasets/entries/vicon_lab/scenario.yaml")
    result = simulate(scenario, seed=1)          # pure: no file I/O
    result.to_dataset()                           # streams.Dataset
    generate(Path("datasets/entries/vicon_lab"), out)     # raw files, as dataset.yaml lists them

Modules: world (geometry, ground-truth grid), raycast (numba kernels),
routes (waypoint driving), sensors (noise models), scenario (files),
simulation (the run), variation (sensitivity variants), export (raw
formats).
"""

from .export import generate, write_raw
from .scenario import Scenario, build_scenario, dataset_scenario, load_scenario, load_world
from .simulation import RobotRun, SimulationResult, simulate, stream_rng
from .variation import Variation, vary
from .world import World, build_world, ground_truth_grid


def scenario_grid(dataset_dir, resolution: float | None = None):
    """The ground-truth occupancy grid (`streams.GridMap`) of a simulated
    dataset folder, without simulating: occupancy[row, col], 1 occupied,
    0 free; `origin` is the lower-left corner of cell (0, 0)."""
    _, scenario = dataset_scenario(dataset_dir)
    return ground_truth_grid(scenario.world, resolution or scenario.grid_resolution)


__all__ = [
    "RobotRun",
    "Scenario",
    "SimulationResult",
    "World",
    "build_scenario",
    "build_world",
    "dataset_scenario",
    "generate",
    "ground_truth_grid",
    "load_scenario",
    "load_world",
    "Variation",
    "scenario_grid",
    "simulate",
    "stream_rng",
    "vary",
    "write_raw",
]
