"""Run a scenario: true motion of every robot, then every sensor stream.

Randomness: each (robot, sensor) pair has its own generator, seeded by
`SeedSequence(seed, spawn_key=(robot index, crc32(sensor name)))` — the
same mechanism as `SeedSequence.spawn`, but keyed by name instead of by
order, so that adding or removing a sensor or a robot leaves every other
stream's noise exactly as it was. The true motion itself is noise-free.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mrslam.core.streams import (
    Dataset,
    GridMap,
    LandmarkMap,
    LandmarkObservations,
    Odometry,
    Poses,
    RobotDetections,
    RobotStreams,
    Scans,
    robot_name,
    robot_number,
)

from .routes import Trajectory, drive
from .scenario import Scenario
from .sensors import (
    landmark_sensor,
    laser,
    motion_capture,
    odometry,
    robot_detector,
    sample_times,
)
from .world import ground_truth_grid


def stream_rng(seed: int, robot: int, stream: str) -> np.random.Generator:
    """The generator of one robot's one sensor."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(int(robot), zlib.crc32(stream.encode())))
    return np.random.Generator(np.random.PCG64(ss))


@dataclass(frozen=True)
class RobotRun:
    """One robot's exact motion and what its sensors recorded."""

    name: str
    trajectory: Trajectory
    odom: Odometry
    scans: Scans | None = None
    true_ranges: np.ndarray | None = None
    landmarks: LandmarkObservations | None = None
    detections: RobotDetections | None = None
    ground_truth: Poses | None = None

    @property
    def index(self) -> int:
        return robot_number(self.name)

    def true_poses(self, t: np.ndarray | None = None) -> Poses:
        """Exact poses at the integration step, or at the given times."""
        if t is None:
            return Poses(t=self.trajectory.t, pose=self.trajectory.pose)
        return Poses(t=t, pose=self.trajectory.at(t))


@dataclass(frozen=True)
class SimulationResult:
    scenario: Scenario
    seed: int
    robots: dict[str, RobotRun]
    grid: GridMap
    landmark_map: LandmarkMap
    metadata: dict[str, str] = field(default_factory=dict)

    def robot_names(self) -> list[str]:
        return sorted(self.robots, key=robot_number)

    def to_dataset(self, name: str | None = None) -> Dataset:
        """The recorded streams as a `Dataset` (ground truth as the motion
        capture recorded it), with the world grid and landmark map."""
        robots = {
            r: RobotStreams(
                name=r,
                odom=run.odom,
                scans=run.scans,
                ground_truth=run.ground_truth,
                landmarks=run.landmarks,
                detections=run.detections,
            )
            for r, run in self.robots.items()
        }
        lm = self.landmark_map if len(self.landmark_map) else None
        return Dataset(
            name=name or self.scenario.name,
            robots=robots,
            landmark_map=lm,
            grid_map=self.grid,
            metadata=dict(self.metadata),
        )

    def encounters(self) -> list[tuple[float, str, str]]:
        """(time, observer, observed) of every robot detection, in time order."""
        out = []
        for r, run in self.robots.items():
            if run.detections is not None:
                out += [
                    (float(t), r, robot_name(k)) for t, k in zip(run.detections.t, run.detections.robot, strict=True)
                ]
        return sorted(out)


def simulate(scenario: Scenario, seed: int) -> SimulationResult:
    """Simulate every robot of `scenario` with the noise drawn from `seed`."""
    world = scenario.world
    trajs = {spec.name: drive(spec.route, spec.limits, scenario.duration, scenario.step) for spec in scenario.robots}
    radius = {spec.name: spec.radius for spec in scenario.robots}
    runs = {}
    for spec in scenario.robots:
        traj = trajs[spec.name]
        others = [o for o in scenario.robots if o.name != spec.name]

        def rng(stream: str) -> np.random.Generator:
            return stream_rng(seed, spec.index, stream)  # noqa: B023 -- called within this iteration only

        def timed(cfg):
            t = sample_times(cfg.rate, scenario.duration)
            return t, traj.at(t)  # noqa: B023 -- called within this iteration only

        t, p = timed(spec.odometry)
        streams: dict[str, Any] = {"odom": odometry(t, p, spec.odometry, rng("odometry"))}
        if spec.laser is not None:
            t, p = timed(spec.laser)
            moving = np.zeros((len(t), 0, 3))
            if scenario.laser_sees_robots and others:
                moving = np.stack(
                    [np.column_stack([trajs[o.name].at(t)[:, :2], np.full(len(t), radius[o.name])]) for o in others],
                    axis=1,
                )
            streams["scans"], streams["true_ranges"] = laser(t, p, spec.laser, world, rng("laser"), moving)
        if spec.landmarks is not None and len(world.landmark_ids):
            t, p = timed(spec.landmarks)
            streams["landmarks"] = landmark_sensor(t, p, spec.landmarks, world, rng("landmarks"))
        if spec.detector is not None and others:
            t, p = timed(spec.detector)
            seen = {o.index: trajs[o.name].at(t) for o in others}
            streams["detections"] = robot_detector(t, p, seen, spec.detector, world, rng("detector"))
        if spec.ground_truth is not None:
            t, p = timed(spec.ground_truth)
            streams["ground_truth"] = motion_capture(t, p, spec.ground_truth, rng("ground_truth"))
        runs[spec.name] = RobotRun(name=spec.name, trajectory=traj, **streams)
    return SimulationResult(
        scenario=scenario,
        seed=int(seed),
        robots=runs,
        grid=ground_truth_grid(world, scenario.grid_resolution),
        landmark_map=world.landmark_map,
        metadata={
            "simulated": "true",
            "scenario": scenario.name,
            "seed": str(int(seed)),
            "time_origin": "simulation start (t = 0 s)",
        },
    )
