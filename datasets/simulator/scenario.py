"""Scenario files: which robots drive where, with which sensors.

`scenario.yaml` (beside the dataset's `dataset.yaml`):

    name: vicon_lab
    world: world.yaml           # relative to this file, see world.py
    duration: 150               # s
    step: 0.01                  # s, integration step of the true motion
    grid_resolution: 0.05       # m, of the ground-truth grid
    laser_sees_robots: true     # other robots' bodies show up in scans
    defaults:                   # merged under every robot's own settings
      radius: 0.2
      motion: {v_max: 0.3, w_max_deg: 60, a_max: 0.5, alpha_max_deg: 120,
               sharp_turn_deg: 35, tolerance: 0.1}
      sensors:
        odometry: {rate: 20, a1: 0.05, a2: 0.01, a3: 0.05, a4: 0.01}
        laser: {rate: 10, fov_deg: 180, beams: 361, range_max: 5.6, range_sd: 0.01}
        landmarks: {rate: 5, fov_deg: 180, range_max: 4, range_sd: 0.03,
                    bearing_sd_deg: 1.5, p_miss: 0.1}
        detector: {rate: 5, fov_deg: 180, range_max: 4, heading_sd_deg: 5}
        ground_truth: {rate: 100, xy_sd: 0.001, yaw_sd_deg: 0.1}
    robots:
      robot1:
        start: [x, y, yaw_deg]
        start_time: 0           # s, stands still before
        route:                  # [x, y] or {xy: [x, y], speed: m/s, wait: s}
          - [2.0, 1.0]
          - {xy: [2.0, 4.0], wait: 3}
        sensors: {laser: null}  # per-robot overrides; null removes a sensor

A generated world (see worldgen.py) instead of a world file:

    world: {generate: office, seed: 3, size: [40, 26]}   # + the kind's parameters

and, in such a world, a route that explores its roadmap instead of
waypoints (the start is then the tour's first node, facing the second;
a tour keeps clear of the robots on tours before it: docs/datasets.md):

        route: {tour: 150, seed: 2}   # metres of roadmap; seed of the walk

Any angle can be given in radians under its own name or in degrees under
`<name>_deg`. Every problem is reported as a ConfigError naming the file
and the key.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

import numpy as np
import yaml

from mrslam.core.streams import robot_names, robot_number
from mrslam.records.errors import ConfigError, MissingFileError

from .routes import MotionLimits, Route, Trajectory, Waypoint, drive
from .sensors import (
    DetectorConfig,
    LandmarkSensorConfig,
    LaserConfig,
    MocapConfig,
    OdometryConfig,
)
from .tours import tour_nodes
from .world import World, WorldError, build_world
from .worldgen import Roadmap, WorldGenError, from_spec

SENSOR_TYPES = {
    "odometry": OdometryConfig,
    "laser": LaserConfig,
    "landmarks": LandmarkSensorConfig,
    "detector": DetectorConfig,
    "ground_truth": MocapConfig,
}
ANGLES = {"fov", "bearing_sd", "heading_sd", "yaw_sd", "w_max", "alpha_max", "sharp_turn"}


@dataclass(frozen=True)
class RobotSpec:
    name: str
    radius: float
    route: Route
    limits: MotionLimits
    odometry: OdometryConfig
    laser: LaserConfig | None = None
    landmarks: LandmarkSensorConfig | None = None
    detector: DetectorConfig | None = None
    ground_truth: MocapConfig | None = None

    @property
    def index(self) -> int:
        return robot_number(self.name)


@dataclass(frozen=True)
class Scenario:
    name: str
    world: World
    duration: float
    step: float
    robots: tuple[RobotSpec, ...]
    grid_resolution: float = 0.05
    laser_sees_robots: bool = True

    def robot(self, name: str) -> RobotSpec:
        return next(r for r in self.robots if r.name == name)


def _merge(base, over):
    """Deep merge of plain mappings; `None` in `over` deletes the key."""
    if not isinstance(base, Mapping) or not isinstance(over, Mapping):
        return over
    out = dict(base)
    for k, v in over.items():
        if v is None:
            out.pop(k, None)
        else:
            out[k] = _merge(out.get(k), v) if k in out else v
    return out


class _Reader:
    """Reads typed values out of the scenario mapping, naming the key on error."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, problem: str) -> NoReturn:
        raise ConfigError(self.source, f"{key}: {problem}")

    def number(self, mapping: Mapping, key: str, path: str, default=None, positive=False, unit=1.0):
        where = f"{path}.{key}" if path else key
        if key not in mapping:
            if default is None:
                self.fail(where, "missing")
            return default
        value = mapping[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(where, f"expected a number, got {value!r}")
        value = float(value) * unit
        if not math.isfinite(value) or value < 0 or (positive and value == 0):
            self.fail(where, f"must be {'> 0' if positive else '>= 0'}, got {mapping[key]!r}")
        return value

    def point(self, value, key: str, n: int = 2) -> tuple[float, ...]:
        if (
            not isinstance(value, (list, tuple))
            or len(value) != n
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        ):
            self.fail(key, f"expected a list of {n} numbers, got {value!r}")
        return tuple(float(v) for v in value)

    def config(self, cls, mapping, path: str):
        if not isinstance(mapping, Mapping):
            self.fail(path, f"expected a mapping, got {mapping!r}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        values = {}
        for key, raw in mapping.items():
            name, unit = key, 1.0
            if key.endswith("_deg") and key[:-4] in ANGLES:
                name, unit = key[:-4], math.pi / 180.0
            if name not in fields:
                self.fail(f"{path}.{key}", f"unknown setting (known: {', '.join(sorted(fields))})")
            kind = fields[name].type
            if kind in ("int", int):
                low = 2 if name == "beams" else 1
                if isinstance(raw, bool) or not isinstance(raw, int) or raw < low:
                    self.fail(f"{path}.{key}", f"expected an integer >= {low}, got {raw!r}")
                values[name] = raw
            elif kind in ("bool", bool):
                if not isinstance(raw, bool):
                    self.fail(f"{path}.{key}", f"expected true or false, got {raw!r}")
                values[name] = raw
            else:
                values[name] = self.number(
                    mapping,
                    key,
                    path,
                    unit=unit,
                    positive=name in ("rate", "range_max", "v_max", "w_max", "a_max", "alpha_max", "tolerance"),
                )
        for name in ("p_miss", "dropout"):
            if values.get(name, 0.0) > 1.0:
                self.fail(f"{path}.{name}", "a probability must be <= 1")
        if "fov" in values and values["fov"] > 2 * math.pi + 1e-9:
            self.fail(f"{path}.fov", "field of view wider than 360 degrees")
        cfg = cls(**values)
        if hasattr(cfg, "range_min") and hasattr(cfg, "range_max") and cfg.range_min >= cfg.range_max:
            self.fail(f"{path}.range_min", "must be below range_max")
        return cfg


def _route(r: _Reader, spec: Mapping, path: str, roadmap: Roadmap | None, team: _Team, body: _Body) -> Route:
    if isinstance(spec.get("route"), Mapping):
        return _tour(r, spec, path, roadmap, team, body)
    if "start" not in spec:
        r.fail(f"{path}.start", "missing")
    x, y, yaw_deg = r.point(spec["start"], f"{path}.start", 3)
    raw = spec.get("route")
    if not isinstance(raw, list) or not raw:
        r.fail(f"{path}.route", "expected a non-empty list of waypoints")
    wps = []
    for i, item in enumerate(raw):
        key = f"{path}.route[{i}]"
        if isinstance(item, Mapping):
            unknown = set(item) - {"xy", "speed", "wait"}
            if unknown:
                r.fail(key, f"unknown keys {sorted(unknown)}")
            wx, wy = r.point(item.get("xy"), f"{key}.xy")
            speed = r.number(item, "speed", key, default=-1.0, positive=True) if "speed" in item else None
            wps.append(Waypoint(wx, wy, speed=speed, wait=r.number(item, "wait", key, default=0.0)))
        else:
            wps.append(Waypoint(*r.point(item, key)))
    start_time = r.number(spec, "start_time", path, default=0.0)
    return Route(start=(x, y, math.radians(yaw_deg)), waypoints=tuple(wps), start_time=start_time)


_TOUR_DRAWS = 50  # tours drawn for one robot before the scenario is refused


@dataclass(frozen=True)
class _Body:
    """How a robot drives and how wide it is."""

    limits: MotionLimits
    radius: float


@dataclass
class _Team:
    """What a tour must keep clear of: the roadmap nodes the scenario's
    earlier tours start on, and those robots' true motion and radii."""

    duration: float
    step: float
    starts: set[int] = dataclasses.field(default_factory=set)
    driven: list[tuple[Trajectory, float]] = dataclasses.field(default_factory=list)

    def clear_of(self, route: Route, body: _Body) -> Trajectory | None:
        """The motion of a robot of `body` on `route` if it never lies on
        an earlier tour robot's body, else None."""
        motion = drive(route, body.limits, self.duration, self.step)
        for other, radius in self.driven:
            gap = np.hypot(*(motion.pose[:, :2] - other.pose[:, :2]).T)
            if np.any(gap < body.radius + radius):
                return None
        return motion


def _tour(r: _Reader, spec: Mapping, path: str, roadmap: Roadmap | None, team: _Team, body: _Body) -> Route:
    """The route of a tour that keeps clear of the team's earlier robots:
    its start node not one of theirs, and its body never on one of theirs
    (robots do not drive through each other), else drawn again with seed
    + 1000, + 2000, ... (docs/datasets.md, "Simulated scenarios")."""
    raw, key = spec["route"], f"{path}.route"
    unknown = set(raw) - {"tour", "seed"}
    if unknown:
        r.fail(key, f"unknown keys {sorted(unknown)} (a tour takes tour and seed)")
    if roadmap is None:
        r.fail(key, "a tour needs a generated world (world: {generate: ...})")
    if "start" in spec:
        r.fail(f"{path}.start", "a tour starts at its first roadmap node: leave start out")
    length = r.number(raw, "tour", key, positive=True)
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        r.fail(f"{key}.seed", f"expected an integer >= 0, got {seed!r}")
    start_time = r.number(spec, "start_time", path, default=0.0)
    for draw in range(_TOUR_DRAWS):
        try:
            ids = tour_nodes(roadmap, length, seed + 1000 * draw, avoid=team.starts)
        except WorldGenError as err:
            r.fail(key, str(err))
        nodes = [(float(px), float(py)) for px, py in roadmap.nodes[ids]]
        (x, y), (nx, ny) = nodes[0], nodes[1]
        route = Route(
            start=(x, y, math.atan2(ny - y, nx - x)),
            waypoints=tuple(Waypoint(px, py) for px, py in nodes[1:]),
            start_time=start_time,
        )
        motion = team.clear_of(route, body)
        if motion is not None:
            team.starts.add(ids[0])
            team.driven.append((motion, body.radius))
            return route
    r.fail(key, f"no tour of {_TOUR_DRAWS} drawn from seed {seed} keeps clear of the other robots")


def build_scenario(
    spec: Mapping, world: World, *, source: str = "scenario.yaml", roadmap: Roadmap | None = None
) -> Scenario:
    """A `Scenario` from its parsed mapping and its world (and the roadmap
    of a generated world, which tours follow)."""
    r = _Reader(source)
    if not isinstance(spec, Mapping):
        r.fail("scenario", "expected a mapping at the top level")
    known = {
        "name",
        "world",
        "duration",
        "step",
        "grid_resolution",
        "laser_sees_robots",
        "defaults",
        "robots",
        "description",
    }
    for key in spec:
        if key not in known:
            r.fail(key, f"unknown key (known: {', '.join(sorted(known))})")
    name = spec.get("name")
    if not isinstance(name, str) or not name:
        r.fail("name", "missing or not a string")
    duration = r.number(spec, "duration", "", positive=True)
    step = r.number(spec, "step", "", default=0.01, positive=True)
    robots_spec = spec.get("robots")
    if not isinstance(robots_spec, Mapping) or not robots_spec:
        r.fail("robots", "expected a mapping robotK -> settings")
    defaults = spec.get("defaults") or {}
    names = list(robots_spec)
    for n in names:
        if not (isinstance(n, str) and n.startswith("robot") and n[5:].isdigit() and int(n[5:]) >= 1):
            r.fail(f"robots.{n}", "robot names must be robot1, robot2, ...")
    want = robot_names(len(names))
    if sorted(names, key=lambda s: int(s[5:])) != want:
        r.fail("robots", f"robots must be numbered {want[0]}..{want[-1]} without gaps, got {names}")

    robots = []
    team = _Team(duration, step)
    for n in want:
        own = robots_spec[n]
        if not isinstance(own, Mapping):
            r.fail(f"robots.{n}", "expected a mapping")
        merged = _merge(defaults, own)
        path = f"robots.{n}"
        unknown = set(merged) - {"radius", "motion", "sensors", "start", "start_time", "route"}
        if unknown:
            r.fail(path, f"unknown keys {sorted(unknown)}")
        sensors = merged.get("sensors") or {}
        for key in sensors:
            if key not in SENSOR_TYPES:
                r.fail(f"{path}.sensors.{key}", f"unknown sensor (known: {', '.join(SENSOR_TYPES)})")
        if "odometry" not in sensors:
            r.fail(f"{path}.sensors.odometry", "every robot needs odometry")
        cfgs = {k: r.config(SENSOR_TYPES[k], v, f"{path}.sensors.{k}") for k, v in sensors.items()}
        body = _Body(
            r.config(MotionLimits, merged.get("motion") or {}, f"{path}.motion"),
            r.number(merged, "radius", path, default=0.2, positive=True),
        )
        robots.append(
            RobotSpec(
                name=n,
                radius=body.radius,
                route=_route(r, merged, path, roadmap, team, body),
                limits=body.limits,
                **cfgs,
            )
        )
    laser_sees = spec.get("laser_sees_robots", True)
    if not isinstance(laser_sees, bool):
        r.fail("laser_sees_robots", "expected true or false")
    return Scenario(
        name=name,
        world=world,
        duration=duration,
        step=step,
        robots=tuple(robots),
        grid_resolution=r.number(spec, "grid_resolution", "", default=0.05, positive=True),
        laser_sees_robots=laser_sees,
    )


# ---------------------------------------------------------------------------
# files


def read_yaml(path: Path):
    if not path.is_file():
        raise MissingFileError(path, "no such file")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        raise ConfigError(
            path, f"not valid YAML: {getattr(err, 'problem', err)}", line=None if mark is None else mark.line + 1
        ) from None


def load_world(path: str | Path) -> World:
    path = Path(path)
    try:
        return build_world(read_yaml(path))
    except WorldError as err:
        raise ConfigError(path, str(err)) from None


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario file and the world it names (a file, or a mapping
    that generates one)."""
    path = Path(path)
    spec = read_yaml(path)
    world_spec = spec.get("world") if isinstance(spec, Mapping) else None
    if isinstance(world_spec, Mapping) and "generate" in world_spec:
        try:
            generated = from_spec(world_spec)
            world = build_world(generated.spec)
        except (WorldGenError, WorldError) as err:
            raise ConfigError(path, f"world: {err}") from None
        return build_scenario(spec, world, source=str(path), roadmap=generated.roadmap)
    if not isinstance(world_spec, str):
        raise ConfigError(
            path, "world: missing (the world file, relative to the scenario, or {generate: KIND, seed: S})"
        )
    world = load_world(path.parent / world_spec)
    return build_scenario(spec, world, source=str(path))


def dataset_scenario(dataset_dir: str | Path) -> tuple[dict, Scenario]:
    """The dataset.yaml of a simulated dataset and the scenario it names."""
    dataset_dir = Path(dataset_dir)
    desc_path = dataset_dir / "dataset.yaml"
    desc = read_yaml(desc_path)
    if not isinstance(desc, Mapping):
        raise ConfigError(desc_path, "expected a mapping at the top level")
    if not isinstance(desc.get("simulate"), str):
        raise ConfigError(desc_path, "simulate: missing (this dataset is not simulated)")
    return dict(desc), load_scenario(dataset_dir / desc["simulate"])
