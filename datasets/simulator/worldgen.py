"""Procedural worlds: offices, warehouses and outdoor blocks drawn from a
seed and a few parameters, so that tests and benchmarks can use worlds
nobody tuned on (README, "Generated worlds").

`generate_world(kind, seed, **params)` returns the world as the same plain
mapping a world.yaml holds (`world.build_world` reads it) and a roadmap: nodes
in free space, at least a robot radius from anything solid, and the edges
a robot can drive along between them. `tour` turns the roadmap into a
route that explores it.

    office     corridors (horizontal, joined at both ends by vertical
               ones) with rooms on both sides, one door each, some desks
    warehouse  rows of shelves along aisles, cross aisles at both ends and
               in the middle, pallets on the floor
    outdoor    a grid of blocks divided by streets, a building or a small
               park with trees per block, a fence with gaps around it

Same kind, seed and parameters give the same world.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

KINDS = ("office", "warehouse", "outdoor")
WALL = 0.15  # wall thickness [m]


class WorldGenError(ValueError):
    """Parameters a generator cannot build a world from; the text names the key."""


@dataclass(frozen=True)
class Roadmap:
    nodes: np.ndarray  # (N, 2)
    edges: tuple[tuple[int, int], ...]

    def neighbours(self, i: int) -> list[int]:
        return sorted({b for a, b in self.edges if a == i} | {a for a, b in self.edges if b == i})


@dataclass(frozen=True)
class GeneratedWorld:
    kind: str
    seed: int
    spec: dict  # a world.yaml mapping
    roadmap: Roadmap


class _Builder:
    def __init__(self) -> None:
        self.walls: list[dict] = []
        self.boxes: list[dict] = []
        self.circles: list[dict] = []
        self.nodes: list[tuple[float, float]] = []
        self.edges: set[tuple[int, int]] = set()

    def wall(self, points, thickness: float = WALL):
        self.walls.append(
            {"points": [[round(float(x), 3), round(float(y), 3)] for x, y in points], "thickness": thickness}
        )

    def gapped(self, a, b, gaps: list[tuple[float, float]]):
        """A straight wall from a to b, open over the `gaps` (distances along it)."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        length = float(np.hypot(*(b - a)))
        u = (b - a) / length
        start = 0.0
        for g0, g1 in sorted(gaps):
            if g0 > start + 0.05:
                self.wall([a + u * start, a + u * g0])
            start = max(start, g1)
        if length > start + 0.05:
            self.wall([a + u * start, b])

    def box(self, cx, cy, length, width, yaw_deg: float = 0.0):
        self.boxes.append(
            {
                "center": [round(float(cx), 3), round(float(cy), 3)],
                "size": [round(float(length), 3), round(float(width), 3)],
                "yaw_deg": round(float(yaw_deg), 2),
            }
        )

    def circle(self, cx, cy, radius):
        self.circles.append({"center": [round(float(cx), 3), round(float(cy), 3)], "radius": float(radius)})

    def node(self, x, y) -> int:
        for i, (nx, ny) in enumerate(self.nodes):
            if math.hypot(nx - x, ny - y) < 0.05:
                return i
        self.nodes.append((float(x), float(y)))
        return len(self.nodes) - 1

    def path(self, points) -> list[int]:
        ids = [self.node(x, y) for x, y in points]
        for a, b in zip(ids[:-1], ids[1:], strict=True):
            if a != b:
                self.edges.add((min(a, b), max(a, b)))
        return ids

    def line(self, points):
        """Nodes along a straight run, joined in order of position."""
        pts = sorted(set((round(x, 3), round(y, 3)) for x, y in points))
        return self.path(pts)

    def finish(self, bounds) -> tuple[dict, Roadmap]:
        """The world mapping (name and description aside) and the roadmap."""
        spec = {"bounds": [float(v) for v in bounds], "walls": self.walls, "boxes": self.boxes, "circles": self.circles}
        return spec, Roadmap(np.array(self.nodes, float).reshape(-1, 2), tuple(sorted(self.edges)))


class _Params:
    """Typed reads of the generator's keyword parameters, naming the key."""

    def __init__(self, kind: str, params: Mapping[str, Any], defaults: Mapping[str, Any]):
        unknown = set(params) - set(defaults)
        if unknown:
            raise WorldGenError(f"{kind}: unknown parameters {sorted(unknown)} (known: {', '.join(sorted(defaults))})")
        self.kind, self.values = kind, dict(defaults) | dict(params)

    def number(self, key: str, low: float) -> float:
        v = self.values[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= low:
            raise WorldGenError(f"{self.kind}.{key}: expected a number >= {low}, got {v!r}")
        return float(v)

    def integer(self, key: str, low: int) -> int:
        v = self.values[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise WorldGenError(f"{self.kind}.{key}: expected an integer >= {low}, got {v!r}")
        return v

    def span(self, key: str, low: float) -> tuple[float, float]:
        v = self.values[key]
        if (
            not isinstance(v, (list, tuple))
            or len(v) != 2
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
            or not low <= v[0] <= v[1]
        ):
            raise WorldGenError(f"{self.kind}.{key}: expected [min, max] with {low} <= min <= max, got {v!r}")
        return float(v[0]), float(v[1])

    def pair(self, key: str, low: float) -> tuple[float, float]:
        v = self.values[key]
        if (
            not isinstance(v, (list, tuple))
            or len(v) != 2
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and x >= low for x in v)
        ):
            raise WorldGenError(f"{self.kind}.{key}: expected [width, height], each >= {low}, got {v!r}")
        return float(v[0]), float(v[1])

    def probability(self, key: str) -> float:
        v = self.number(key, 0.0)
        if v > 1.0:
            raise WorldGenError(f"{self.kind}.{key}: a probability must be <= 1, got {v}")
        return v


def _split(rng, total: float, span: tuple[float, float]) -> list[float]:
    """Widths in `span` that add up to `total` (the last one absorbs the rest)."""
    out, left = [], total
    while left > span[1]:
        w = float(rng.uniform(*span))
        if left - w < span[0]:
            w = left / 2.0 if left / 2.0 >= span[0] else left
        out.append(w)
        left -= w
    if left > 1e-6:
        out.append(left)
    return out


# ---------------------------------------------------------------- office

OFFICE = {
    "size": [40.0, 26.0],
    "corridors": 2,
    "corridor_width": 2.0,
    "room_width": [3.0, 6.0],
    "door_width": 1.0,
    "desks": 0.6,
}


def _office(rng, p: _Params) -> tuple[dict, Roadmap]:
    width, height = p.pair("size", 8.0)
    n_corr = p.integer("corridors", 1)
    cw, door = p.number("corridor_width", 1.0), p.number("door_width", 0.7)
    room_w, desk_p = p.span("room_width", door + 0.6), p.probability("desks")
    if height < n_corr * (cw + 4.0) or width < 2 * cw + 2 * room_w[1]:
        raise WorldGenError(
            f"office.size: {width:g} x {height:g} m is too small for {n_corr} corridors "
            f"of {cw:g} m with rooms of {room_w[1]:g} m"
        )
    b = _Builder()
    b.wall([(0, 0), (width, 0), (width, height), (0, height), (0, 0)])
    # Horizontal corridors at evenly spaced heights, vertical ones at both
    # ends; bands of rooms between them, split in two where a band lies
    # between two corridors (each half opens onto its own corridor).
    ys = [height * (k + 1) / (n_corr + 1) for k in range(n_corr)]
    x0, x1 = cw, width - cw
    cuts = [0.0] + [e for y in ys for e in (y - cw / 2, y + cw / 2)] + [height]
    halves = []  # (y0, y1, corridor, side of it)
    for k in range(n_corr + 1):
        y0, y1 = cuts[2 * k], cuts[2 * k + 1]
        b.wall([(x0, y0), (x0, y1)])
        b.wall([(x1, y0), (x1, y1)])
        if 0 < k < n_corr:
            mid = (y0 + y1) / 2
            b.wall([(x0, mid), (x1, mid)])
            halves += [(y0, mid, k - 1, 1), (mid, y1, k, -1)]
        else:
            halves.append((y0, y1, 0, -1) if k == 0 else (y0, y1, k - 1, 1))
    doors: dict[tuple[int, int], list[tuple[float, float]]] = {}
    stops: dict[int, list[float]] = {}
    for h0, h1, corr, side in halves:
        xs = np.cumsum([x0] + _split(rng, x1 - x0, room_w))
        face = h0 if side == 1 else h1  # the corridor wall its doors are in
        for xa, xb in zip(xs[:-1], xs[1:], strict=True):
            if xb < x1 - 1e-6:
                b.wall([(xb, h0), (xb, h1)])
            dx = float(rng.uniform(xa + 0.3 + door / 2, xb - 0.3 - door / 2))
            doors.setdefault((corr, side), []).append((dx - x0 - door / 2, dx - x0 + door / 2))
            stops.setdefault(corr, []).append(dx)
            b.path([(dx, ys[corr]), (dx, face + side * 0.6), ((xa + xb) / 2, (h0 + h1) / 2)])
            if rng.random() < desk_p and (xb - xa) > 2.4 and (h1 - h0) > 3.0:
                far = h1 - 0.6 if side == 1 else h0 + 0.6
                b.box(float(rng.uniform(xa + 0.8, xb - 0.8)), far, 1.2, 0.6)
    for corr, y in enumerate(ys):
        for side in (-1, 1):
            wy = y + side * cw / 2
            b.gapped((x0, wy), (x1, wy), doors.get((corr, side), []))
        b.line([(cw / 2, y), (width - cw / 2, y)] + [(x, y) for x in stops.get(corr, [])])
    for x in (cw / 2, width - cw / 2):
        b.line([(x, y) for y in ys])
    return b.finish([-1.0, -1.0, width + 1.0, height + 1.0])


# ---------------------------------------------------------------- warehouse

WAREHOUSE = {
    "size": [36.0, 28.0],
    "aisle_width": 2.4,
    "shelf_depth": 1.0,
    "cross_aisle": 3.0,
    "gap": 0.15,
    "pallets": 6,
}


def _warehouse(rng, p: _Params) -> tuple[dict, Roadmap]:
    width, height = p.pair("size", 10.0)
    aisle, depth = p.number("aisle_width", 1.2), p.number("shelf_depth", 0.3)
    cross, gap_p, pallets = p.number("cross_aisle", 1.5), p.probability("gap"), p.integer("pallets", 0)
    pitch = aisle + depth
    n_shelves = int((width - 2 * cross) // pitch)
    if n_shelves < 2 or height < 3 * cross + 4.0:
        raise WorldGenError(
            f"warehouse.size: {width:g} x {height:g} m is too small for two shelf rows "
            f"with aisles of {aisle:g} m and cross aisles of {cross:g} m"
        )
    b = _Builder()
    door = float(rng.uniform(cross, width - cross - 3.0))
    b.gapped((0, 0), (width, 0), [(door, door + 3.0)])  # loading door
    b.wall([(width, 0), (width, height), (0, height), (0, 0)])
    left = (width - n_shelves * pitch + aisle) / 2  # centres the rows
    mid = height / 2
    runs = [(cross, mid - cross / 2), (mid + cross / 2, height - cross)]
    aisle_xs = [left - aisle / 2] + [left + k * pitch + depth + aisle / 2 for k in range(n_shelves)]
    for k in range(n_shelves):
        cx = left + k * pitch + depth / 2
        for y0, y1 in runs:
            # a shelf row in bays of 2-3 m; a missing bay now and then
            bays = _split(rng, y1 - y0, (2.0, 3.0))
            y = y0
            for bay in bays:
                if rng.random() >= gap_p:
                    b.box(cx, y + bay / 2, depth, bay - 0.1)
                y += bay
    ys = [cross / 2, mid, height - cross / 2]
    for x in aisle_xs:
        if 0.5 < x < width - 0.5:
            b.line([(x, y) for y in ys])
    for y in ys:
        b.line([(x, y) for x in aisle_xs if 0.5 < x < width - 0.5])
    for _ in range(pallets):
        # along the north and south walls, clear of the loading door and the cross aisles' centre lines
        y = 0.5 if rng.random() < 0.5 else height - 0.5
        x = float(rng.uniform(1.5, width - 1.5))
        if not (y == 0.5 and door - 1.0 < x < door + 4.0):
            b.box(x, y, 1.2, 0.6, float(rng.uniform(-5, 5)))
    return b.finish([-1.0, -1.0, width + 1.0, height + 1.0])


# ---------------------------------------------------------------- outdoor

OUTDOOR = {"blocks": [4, 3], "block_size": [9.0, 14.0], "street_width": 5.0, "park": 0.2, "trees": 8}


def _outdoor(rng, p: _Params) -> tuple[dict, Roadmap]:
    nb = p.values["blocks"]
    if (
        not isinstance(nb, (list, tuple))
        or len(nb) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in nb)
        or nb[0] * nb[1] < 2
    ):
        raise WorldGenError(
            f"outdoor.blocks: expected [columns, rows] of integers >= 1, two blocks at least, got {nb!r}"
        )
    size, street = p.span("block_size", 3.0), p.number("street_width", 2.0)
    park_p, trees = p.probability("park"), p.integer("trees", 0)
    widths = [float(rng.uniform(*size)) for _ in range(nb[0])]
    heights = [float(rng.uniform(*size)) for _ in range(nb[1])]
    xs = np.cumsum([street] + [w + street for w in widths])  # street centres between blocks
    ys = np.cumsum([street] + [h + street for h in heights])
    width, height = float(xs[-1]), float(ys[-1])
    b = _Builder()
    # Fence around, with a gap on each side.
    for a, c in (
        ((0, 0), (width, 0)),
        ((width, 0), (width, height)),
        ((width, height), (0, height)),
        ((0, height), (0, 0)),
    ):
        length = math.hypot(c[0] - a[0], c[1] - a[1])
        g = float(rng.uniform(0.2, 0.7)) * length
        b.gapped(a, c, [(g, g + 3.0)])
    sx = [xs[0] / 2] + [x - street / 2 for x in xs[1:]]  # street centre lines
    sy = [ys[0] / 2] + [y - street / 2 for y in ys[1:]]
    for i in range(nb[0]):
        for j in range(nb[1]):
            bx0, by0 = float(xs[i]), float(ys[j])
            bw, bh = widths[i], heights[j]
            if rng.random() < park_p:
                for _ in range(max(trees // 2, 2)):
                    b.circle(
                        float(rng.uniform(bx0 + 1, bx0 + bw - 1)),
                        float(rng.uniform(by0 + 1, by0 + bh - 1)),
                        float(rng.uniform(0.2, 0.5)),
                    )
                continue
            fw, fh = float(rng.uniform(0.5, 0.85)) * bw, float(rng.uniform(0.5, 0.85)) * bh
            cx = bx0 + float(rng.uniform(fw / 2, bw - fw / 2))
            cy = by0 + float(rng.uniform(fh / 2, bh - fh / 2))
            if rng.random() < 0.3 and fw > 4 and fh > 4:
                # an L-shaped building: two boxes
                b.box(cx, cy - fh / 4, fw, fh / 2)
                b.box(cx - fw / 4, cy + fh / 4, fw / 2, fh / 2)
            else:
                b.box(cx, cy, fw, fh)
    placed = 0
    while placed < trees:
        # trees along the streets, off the centre lines (and off the crossings)
        off = float(rng.choice([-1, 1])) * street * 0.35
        if rng.random() < 0.5:
            x, y = float(rng.uniform(1, width - 1)), float(rng.choice(sy)) + off
        else:
            x, y = float(rng.choice(sx)) + off, float(rng.uniform(1, height - 1))
        if min(abs(x - v) for v in sx) > 1.2 and min(abs(y - v) for v in sy) > 1.2:
            b.circle(x, y, float(rng.uniform(0.2, 0.4)))
            placed += 1
    for y in sy:
        b.line([(x, y) for x in sx])
    for x in sx:
        b.line([(x, y) for y in sy])
    return b.finish([-3.0, -3.0, width + 3.0, height + 3.0])


GENERATORS: dict[str, tuple[Callable, dict]] = {
    "office": (_office, OFFICE),
    "warehouse": (_warehouse, WAREHOUSE),
    "outdoor": (_outdoor, OUTDOOR),
}


def generate_world(kind: str, seed: int, **params) -> GeneratedWorld:
    """The world of `kind` drawn with `seed` (see the module docstring for
    the kinds; the parameters and their defaults: `GENERATORS[kind][1]`)."""
    if kind not in GENERATORS:
        raise WorldGenError(f"generate: unknown kind {kind!r} (known: {', '.join(KINDS)})")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise WorldGenError(f"{kind}.seed: expected an integer >= 0, got {seed!r}")
    build, defaults = GENERATORS[kind]
    rng = np.random.default_rng(np.random.SeedSequence([seed, KINDS.index(kind), 4242]))
    spec, roadmap = build(rng, _Params(kind, params, defaults))
    spec = {
        "name": f"{kind}_{seed}",
        "description": f"generated: {kind}, seed {seed}" + "".join(f", {k} {v}" for k, v in sorted(params.items())),
    } | spec
    return GeneratedWorld(kind, seed, spec, roadmap)


def from_spec(spec: Mapping[str, Any]) -> GeneratedWorld:
    """The world a scenario's `world: {generate: KIND, seed: S, ...}` names."""
    spec = dict(spec)
    kind = spec.pop("generate")
    if "seed" not in spec:
        raise WorldGenError("world.seed: missing (a generated world needs one)")
    return generate_world(kind, spec.pop("seed"), **spec)


def tour(roadmap: Roadmap, length: float, seed: int, start: int | None = None) -> list[tuple[float, float]]:
    """Roadmap nodes a robot visits on a walk of about `length` metres that
    explores: from `start` (drawn with `seed` if None), each step along an
    edge it has not driven yet where there is one (drawn with `seed`), else
    towards the nearest node with such an edge; never straight back unless
    at a dead end."""
    if len(roadmap.nodes) < 2 or not roadmap.edges:
        raise WorldGenError("tour: the world's roadmap has no edges")
    rng = np.random.default_rng(np.random.SeedSequence([seed, 77]))
    here = int(rng.integers(len(roadmap.nodes))) if start is None else int(start)
    nbrs = {i: roadmap.neighbours(i) for i in range(len(roadmap.nodes))}
    driven: set[tuple[int, int]] = set()
    out, prev, total = [here], None, 0.0
    while total < length:
        fresh = [j for j in nbrs[here] if (min(here, j), max(here, j)) not in driven]
        if fresh:
            nxt = int(rng.choice(fresh))
        else:
            hop = _towards_fresh(here, nbrs, driven)
            if hop is None:  # everything driven: wander on
                driven.clear()
                choices = [j for j in nbrs[here] if j != prev] or nbrs[here]
                nxt = int(rng.choice(choices))
            else:
                nxt = hop
        driven.add((min(here, nxt), max(here, nxt)))
        total += float(np.hypot(*(roadmap.nodes[nxt] - roadmap.nodes[here])))
        prev, here = here, nxt
        out.append(here)
    return [(float(x), float(y)) for x, y in roadmap.nodes[out]]


def _towards_fresh(here: int, nbrs: dict[int, list[int]], driven: set) -> int | None:
    """First hop of a shortest (in hops) path to a node with an undriven edge."""
    seen: dict[int, int] = {here: here}  # the node each was reached from
    frontier = [here]
    while frontier:
        nxt_frontier = []
        for i in frontier:
            for j in nbrs[i]:
                if j in seen:
                    continue
                seen[j] = i
                if any((min(j, k), max(j, k)) not in driven for k in nbrs[j]):
                    while seen[j] != here:
                        j = seen[j]
                    return j
                nxt_frontier.append(j)
        frontier = nxt_frontier
    return None
