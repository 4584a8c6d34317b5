"""The harder generated layouts (office_symmetric, warehouse_aisles,
corridor, outdoor_sparse): reproducible, drivable, connected, the
robots of the merge benchmark starting in free space, and as hard as
they claim (the symmetric office symmetric, the aisles identical, the
corridor bare, the sparse objects far apart); and the kinds that were
there before them unchanged, byte for byte."""

from __future__ import annotations

import hashlib
import json
from collections import Counter

import numpy as np
import pytest

from mrslam.datasets.simulator import load_scenario
from mrslam.datasets.simulator.world import build_world, occupied
from mrslam.datasets.simulator.worldgen import (
    JITTER,
    OUTDOOR_SPARSE,
    WorldGenError,
    generate_world,
)

from helpers.merge_bench import connected, load_merge_bench

NEW = ("office_symmetric", "warehouse_aisles", "corridor", "outdoor_sparse")
ROBOT_RADIUS = 0.3

# sha256 of each world (spec and roadmap) as the generator drew it before the
# new layouts were added: the benchmark's sources must keep naming the same worlds.
BEFORE = {
    ("office", 1, ()): "16022fb7b104462e89be7870675330ad1c04f699796cc49ec94064739caad171",
    ("office", 4, ()): "17bb7290e6c4192dfa468f8bbb459f2abf3617989d1e75f15936794b9e0efc84",
    ("office", 101, ()): "6c5ef04e48f5dd2391b21d2b985a89c12f8054f9963ddb6a0627113b43801c84",
    ("warehouse", 1, ()): "654a4c2ce5a6ae3140140ad370a3b6ddb3cd8a2dda9ad14e89ec2e1114ab987b",
    ("warehouse", 4, ()): "a0884c792d61d3c88e296c7581ef7463cf73361a19f21a0a895244dcb9a9cee4",
    ("warehouse", 101, ()): "66e7858874c9d9851168dc279d5a0c8e4a4481b32395f95b381f00182252142d",
    ("outdoor", 1, ()): "b32707994ca6187442ddf5a95dde5e523f13afc978b470935f0bef9768ef6a90",
    ("outdoor", 4, ()): "d02a1be4e6dd50785963dc0dc1290ba2c785bceb34cfc0b63a7184db754f69f2",
    ("outdoor", 101, ()): "3f856a9156e64ca18ba782cb6b4bd0073a427e73b474b82c814c1736a31b5ded",
    ("office", 1, (("corridors", 1), ("size", (24.0, 14.0)))): (
        "5aa1d5f148d9fadd9908cc0a4e9001852aefe3c5431949d68ed178db4a75d7ec"
    ),
    ("outdoor", 1, (("blocks", (2, 2)), ("park", 0.0))): (
        "b7240d69edc5fa32d462ed600dcf4c06760f157dea2800c16561fb2802b601ae"
    ),
    ("warehouse", 2, (("gap", 0.5), ("pallets", 3))): (
        "209ae7467b3788b5cc8f7942d0c0bf0198e30d8211b46a2848447e2031ce5a87"
    ),
}


def _digest(g) -> str:
    blob = json.dumps({"spec": g.spec, "nodes": g.roadmap.nodes.tolist(), "edges": g.roadmap.edges}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


@pytest.mark.parametrize("kind, seed, params", list(BEFORE))
def test_the_kinds_there_before_draw_the_same_worlds(kind, seed, params):
    g = generate_world(kind, seed, **{k: list(v) if isinstance(v, tuple) else v for k, v in params})
    assert _digest(g) == BEFORE[kind, seed, params]


def _clear_along(world, a, b) -> bool:
    pts = a + np.linspace(0.0, 1.0, 40)[:, None] * (b - a)
    return not occupied(world, pts, inflate=ROBOT_RADIUS).any()


@pytest.mark.parametrize("kind", NEW)
@pytest.mark.parametrize("seed", [1, 20, 101, 120])  # the ends of the benchmark's two ranges
def test_new_layouts_are_drivable_andconnected(kind, seed):
    g = generate_world(kind, seed)
    world = build_world(g.spec)
    nodes = g.roadmap.nodes
    assert not occupied(world, nodes, inflate=ROBOT_RADIUS).any()
    assert [(a, b) for a, b in g.roadmap.edges if not _clear_along(world, nodes[a], nodes[b])] == []
    assert connected(g.roadmap)


@pytest.mark.parametrize("kind", NEW)
def test_new_layouts_are_deterministic_from_their_seed(kind):
    assert _digest(generate_world(kind, 7)) == _digest(generate_world(kind, 7))
    assert _digest(generate_world(kind, 7)) != _digest(generate_world(kind, 8))


@pytest.fixture(scope="module")
def bench():
    return load_merge_bench()


@pytest.mark.parametrize("kind", NEW)
def test_the_benchmark_robots_start_in_free_space(tmp_path, bench, kind):
    path = tmp_path / "scenario.yaml"
    path.write_text(bench.generated_scenario(kind, 3))
    sc = load_scenario(path)
    starts = np.array([r.route.start[:2] for r in sc.robots])
    assert len(starts) == bench.GENERATED_SETTINGS[kind][0]
    assert not occupied(sc.world, starts, inflate=ROBOT_RADIUS).any()


def _segments(spec) -> Counter:
    out = Counter()
    for wall in spec["walls"]:
        for p, q in zip(wall["points"][:-1], wall["points"][1:], strict=True):
            out[tuple(sorted((tuple(p), tuple(q))))] += 1
    return out


def _reflect(spec, fx, fy) -> dict:
    """The spec's walls and boxes mapped by (x, y) -> (fx(x), fy(y))."""

    def pt(p):
        return [round(fx(p[0]), 3), round(fy(p[1]), 3)]

    return {
        "walls": [{"points": [pt(p) for p in w["points"]]} for w in spec["walls"]],
        "boxes": sorted((*pt(b["center"]), *b["size"]) for b in spec["boxes"]),
    }


@pytest.mark.parametrize("seed", [1, 2, 101])
def test_the_symmetric_office_is_mirror_symmetric_about_both_centre_lines(seed):
    g = generate_world("office_symmetric", seed)
    width, height = g.spec["bounds"][2] - 1.0, g.spec["bounds"][3] - 1.0
    boxes = sorted((*b["center"], *b["size"]) for b in g.spec["boxes"])
    nodes = g.roadmap.nodes
    for fx, fy in ((lambda x: width - x, lambda y: y), (lambda x: x, lambda y: height - y)):
        mirrored = _reflect(g.spec, fx, fy)
        assert _segments(mirrored) == _segments(g.spec)
        assert mirrored["boxes"] == boxes
        image = np.column_stack([fx(nodes[:, 0]), fy(nodes[:, 1])])
        assert np.hypot(*(image[:, None, :] - nodes[None, :, :]).transpose(2, 0, 1)).min(axis=1).max() < 1e-6
    plain = generate_world("office", seed)
    assert _reflect(plain.spec, lambda x: 40.0 - x, lambda y: y)["boxes"] != sorted(
        (*b["center"], *b["size"]) for b in plain.spec["boxes"]
    )  # the plain office is not


def test_the_symmetric_office_mirrors_one_axis_on_request():
    g = generate_world("office_symmetric", 3, mirror="x")
    width = g.spec["bounds"][2] - 1.0
    assert _segments(_reflect(g.spec, lambda x: width - x, lambda y: y)) == _segments(g.spec)
    with pytest.raises(WorldGenError, match="office_symmetric.mirror"):
        generate_world("office_symmetric", 3, mirror="z")


@pytest.mark.parametrize("seed", [1, 101])
def test_warehouse_aisles_are_identical_rows(seed):
    boxes = generate_world("warehouse_aisles", seed).spec["boxes"]
    rows = {b["center"][0] for b in boxes}
    assert len(rows) >= 4
    assert len(_row_layouts(boxes)) == 1  # every row the same bays, none missing
    assert np.ptp(np.diff(sorted(rows))) < 2e-3  # evenly spaced
    assert len(_row_layouts(generate_world("warehouse", seed).spec["boxes"])) > 1  # the plain kind's differ


def _row_layouts(boxes) -> set:
    rows: dict[float, list] = {}
    for b in boxes:
        rows.setdefault(b["center"][0], []).append((b["center"][1], *b["size"]))
    return {tuple(sorted(r)) for r in rows.values()}


@pytest.mark.parametrize("seed", [1, 101])
def test_the_corridor_is_long_and_bare(seed):
    g = generate_world("corridor", seed)
    length = g.spec["bounds"][2] - 1.0
    assert length >= 40.0
    assert g.spec["boxes"] == [] and g.spec["circles"] == []
    # four outer sides, two of them split by their recesses, the recesses and the block in the middle
    assert len(g.spec["walls"]) == 4 + 2 * 2 + 1
    assert len(generate_world("corridor", seed, recesses=0).spec["walls"]) == 5


@pytest.mark.parametrize("seed", [1, 101])
def test_sparse_outdoor_objects_are_few_small_and_far_apart(seed):
    spec = generate_world("outdoor_sparse", seed).spec
    centres = np.array([b["center"] for b in spec["boxes"]] + [c["center"] for c in spec["circles"]])
    assert len(spec["boxes"]) == OUTDOOR_SPARSE["objects"] and len(spec["circles"]) == OUTDOOR_SPARSE["trees"]
    assert max(max(b["size"]) for b in spec["boxes"]) <= OUTDOOR_SPARSE["object_size"][1]
    gaps = np.hypot(*(centres[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(gaps, np.inf)
    assert gaps.min() >= OUTDOOR_SPARSE["lane_spacing"] - 2 * JITTER - 1e-9


@pytest.mark.parametrize(
    "kind, params, key",
    [
        ("warehouse_aisles", {"identical_rows": 1}, "warehouse_aisles.identical_rows"),
        ("corridor", {"recesses": 99}, "corridor.recesses"),
        ("corridor", {"separation": [4.0, 4.0]}, "corridor.separation"),
        ("outdoor_sparse", {"objects": 99}, "outdoor_sparse.objects"),
        ("outdoor_sparse", {"object_size": [0.4, 6.0]}, "outdoor_sparse.object_size"),
    ],
)
def test_bad_parameters_of_the_new_layouts_name_the_key(kind, params, key):
    with pytest.raises(WorldGenError, match=key):
        generate_world(kind, 1, **params)
