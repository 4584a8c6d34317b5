"""Generated worlds: valid, reproducible, drivable, and usable from a
scenario file; plus their errors."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.datasets.simulator import load_scenario, simulate
from mrslam.datasets.simulator import scenario as scenario_module
from mrslam.datasets.simulator.routes import drive
from mrslam.datasets.simulator.tours import tour
from mrslam.datasets.simulator.world import build_world, occupied
from mrslam.datasets.simulator.worldgen import KINDS, WorldGenError, generate_world
from mrslam.records.errors import ConfigError

from helpers.merge_bench import connected

ROBOT_RADIUS = 0.3


def _clear_along(world, a, b) -> bool:
    pts = a + np.linspace(0.0, 1.0, 60)[:, None] * (b - a)
    return not occupied(world, pts, inflate=ROBOT_RADIUS).any()


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", [0, 1, 7])
def test_every_roadmap_edge_is_drivable_and_the_roadmapconnected(kind, seed):
    g = generate_world(kind, seed)
    world = build_world(g.spec)
    nodes = g.roadmap.nodes
    assert len(world.polygons) > 10 and len(nodes) > 5
    assert not occupied(world, nodes, inflate=ROBOT_RADIUS).any()
    bad = [(a, b) for a, b in g.roadmap.edges if not _clear_along(world, nodes[a], nodes[b])]
    assert bad == []
    assert connected(g.roadmap)
    xmin, ymin, xmax, ymax = world.bounds
    assert np.all((nodes[:, 0] > xmin) & (nodes[:, 0] < xmax) & (nodes[:, 1] > ymin) & (nodes[:, 1] < ymax))


@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_same_world_and_another_seed_another(kind):
    assert generate_world(kind, 3).spec == generate_world(kind, 3).spec
    assert generate_world(kind, 3).spec != generate_world(kind, 4).spec


def test_parameters_shape_the_world():
    small = build_world(generate_world("office", 1, size=[24.0, 14.0], corridors=1).spec)
    large = build_world(generate_world("office", 1, size=[60.0, 40.0], corridors=3).spec)
    assert small.bounds[2] < large.bounds[2] and len(small.polygons) < len(large.polygons)
    blocks = generate_world("outdoor", 1, blocks=[2, 2], park=0.0)
    assert len(blocks.spec["boxes"]) >= 4


def test_a_tour_follows_roadmap_edges_and_explores():
    g = generate_world("warehouse", 2)
    nodes = [tuple(n) for n in g.roadmap.nodes]
    path = tour(g.roadmap, 150.0, seed=5)
    ids = [nodes.index(p) for p in path]
    edges = set(g.roadmap.edges)
    assert all((min(a, b), max(a, b)) in edges for a, b in zip(ids[:-1], ids[1:], strict=True))
    assert sum(np.hypot(*(np.array(q) - np.array(p))) for p, q in zip(path[:-1], path[1:], strict=True)) >= 150.0
    assert len(set(ids)) > len(ids) // 2  # explores rather than pacing back and forth
    assert tour(g.roadmap, 150.0, seed=5) == path


@pytest.mark.parametrize(
    "params, key",
    [
        ({"size": [5.0, 5.0]}, "office.size"),
        ({"rooms": 3}, "unknown parameters"),
        ({"corridors": 0}, "office.corridors"),
        ({"room_width": [6.0, 3.0]}, "office.room_width"),
        ({"desks": 2.0}, "office.desks"),
    ],
)
def test_bad_parameters_name_the_key(params, key):
    with pytest.raises(WorldGenError, match=key):
        generate_world("office", 1, **params)


def test_unknown_kind_and_bad_seed():
    with pytest.raises(WorldGenError, match="unknown kind 'castle'"):
        generate_world("castle", 1)
    with pytest.raises(WorldGenError, match="seed"):
        generate_world("office", -1)


SCENARIO = """name: gen
world: {world}
duration: 60
step: 0.01
grid_resolution: 0.1
defaults:
  radius: 0.25
  motion: {{v_max: 0.8, w_max_deg: 60, a_max: 0.5, alpha_max_deg: 90, sharp_turn_deg: 35, tolerance: 0.2}}
  sensors:
    odometry: {{rate: 10, a1: 0.05, a2: 0.02, a3: 0.05, a4: 0.01}}
    laser: {{rate: 5, fov_deg: 180, beams: 91, range_max: 10.0, range_sd: 0.02}}
    ground_truth: {{rate: 10, xy_sd: 0.0, yaw_sd: 0.0}}
robots:
  robot1: {robot1}
  robot2: {{route: {{tour: 40, seed: 2}}}}
"""


def _scenario(tmp_path, world="{generate: office, seed: 2}", robot1="{route: {tour: 40, seed: 1}}"):
    path = tmp_path / "scenario.yaml"
    path.write_text(SCENARIO.format(world=world, robot1=robot1))
    return path


def test_a_scenario_file_names_a_generated_world_and_its_robots_tour_it(tmp_path):
    sc = load_scenario(_scenario(tmp_path))
    assert sc.world.bounds == build_world(generate_world("office", 2).spec).bounds
    result = simulate(sc, seed=1)
    ds = result.to_dataset()
    for name in ("robot1", "robot2"):
        gt = ds.robots[name].ground_truth.pose
        assert not occupied(sc.world, gt[:, :2], inflate=0.2).any()  # no collision
        assert np.sum(np.hypot(*np.diff(gt[:, :2], axis=0).T)) > 10.0  # it drove
        assert len(ds.robots[name].scans.t) == 301


def test_tours_of_one_scenario_start_on_distinct_nodes(tmp_path):
    # Walks 5 and 26 of office world 2 draw the same first node (of 102).
    g = generate_world("office", 2)
    alone = [tour(g.roadmap, 40.0, seed=s) for s in (5, 26)]
    assert alone[0][0] == alone[1][0]
    path = _scenario(tmp_path, robot1="{route: {tour: 40, seed: 5}}").read_text()
    (tmp_path / "scenario.yaml").write_text(path.replace("seed: 2}}", "seed: 26}}"))
    sc = load_scenario(tmp_path / "scenario.yaml")
    first, second = (sc.robot(n).route for n in ("robot1", "robot2"))
    assert first.start[:2] == alone[0][0] and first.waypoints[0].x == alone[0][1][0]  # the first tour as drawn
    assert second.start[:2] != first.start[:2]  # the second drawn again, elsewhere
    with pytest.raises(WorldGenError, match="all other robots' starts"):
        tour(g.roadmap, 40.0, seed=5, avoid=range(len(g.roadmap.nodes)))


def test_a_tour_that_would_drive_through_an_earlier_robot_is_drawn_again(tmp_path, monkeypatch):
    # In office world 2, walk 3 of 40 m crosses walk 1's robot (0.02 m apart at one moment).
    path = tmp_path / "scenario.yaml"
    path.write_text(SCENARIO.format(world="{generate: office, seed: 2}", robot1="{route: {tour: 40, seed: 1}}"))
    path.write_text(path.read_text().replace("seed: 2}}", "seed: 3}}"))
    sc = load_scenario(path)
    g = generate_world("office", 2)
    first, second = sc.robots
    assert first.route.start[:2] == tour(g.roadmap, 40.0, seed=1)[0]  # robot1 drives its walk as drawn
    taken = {[tuple(n) for n in g.roadmap.nodes].index(first.route.start[:2])}
    walk = [second.route.start[:2], *((w.x, w.y) for w in second.route.waypoints)]
    assert walk != tour(g.roadmap, 40.0, seed=3, avoid=taken)  # not walk 3 ...
    assert walk == tour(g.roadmap, 40.0, seed=1003, avoid=taken)  # ... but the next draw, which keeps clear
    a, b = (drive(r.route, r.limits, sc.duration, sc.step) for r in sc.robots)
    assert np.hypot(*(a.pose[:, :2] - b.pose[:, :2]).T).min() >= first.radius + second.radius
    monkeypatch.setattr(scenario_module, "_TOUR_DRAWS", 1)
    with pytest.raises(ConfigError, match="robots.robot2.route: no tour of 1 drawn from seed 3 keeps clear"):
        load_scenario(path)


@pytest.mark.parametrize(
    "world, robot1, match",
    [
        ("{generate: office}", "{route: {tour: 40}}", "world.seed: missing"),
        ("{generate: office, seed: 1, size: [3, 3]}", "{route: {tour: 40}}", "office.size"),
        ("{generate: office, seed: 1}", "{start: [1, 1, 0], route: {tour: 40}}", "robots.robot1.start"),
        ("{generate: office, seed: 1}", "{route: {tour: 40, speed: 2}}", "robots.robot1.route: unknown keys"),
        ("{generate: office, seed: 1}", "{route: {tour: -5}}", "robots.robot1.route.tour"),
    ],
)
def test_generated_world_errors_name_file_and_key(tmp_path, world, robot1, match):
    with pytest.raises(ConfigError, match=match) as err:
        load_scenario(_scenario(tmp_path, world, robot1))
    assert "scenario.yaml" in str(err.value)


def test_a_tour_in_a_world_file_scenario_is_an_error(tmp_path):
    (tmp_path / "world.yaml").write_text("bounds: [0, 0, 10, 10]\nwalls: [{points: [[0, 0], [10, 0]]}]\n")
    with pytest.raises(ConfigError, match="a tour needs a generated world"):
        load_scenario(_scenario(tmp_path, "world.yaml"))
