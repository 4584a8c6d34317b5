"""Procedural worlds: offices, warehouses and outdoor blocks drawn from a
seed and a few parameters, so that tests and benchmarks can use worlds
nobody tuned on (docs/datasets.md, "Generated worlds"); and harder layouts of the
same families, self-similar on purpose, for the map-merge benchmark.

`generate_world(kind, seed, **params)` returns the world as the same plain
mapping a world.yaml holds (`world.build_world` reads it) and a roadmap: nodes
in free space, at least a robot radius from anything solid, and the edges
a robot can drive along between them. `tours.tour` turns the roadmap into
a route that explores it.

    office     corridors (horizontal, joined at both ends by vertical
               ones) with rooms on both sides, one door each, some desks
    warehouse  rows of shelves along aisles, cross aisles at both ends and
               in the middle, pallets on the floor
    outdoor    a grid of blocks divided by streets, a building or a small
               park with trees per block, a fence with gaps around it

Harder layouts (the kinds above stay as they were: same kind, seed and
parameters, same world as before these were added):

    office_symmetric  an office mirror-symmetric about its vertical and
               (`mirror: xy`, the default) horizontal centre lines: both
               mirrors together are a half turn, so the whole map matches
               itself turned by 180 degrees
    warehouse_aisles  a warehouse whose shelf rows are all the same
               (`identical_rows`): same bays, no missing ones, no pallets;
               only the loading door and the end walls tell one aisle
               from the next
    corridor   a ring of two long corridors joined at their ends, bare
               but for a few shallow recesses (long stretches where a
               scan fixes nothing along the corridor); length, separation
               and width drawn from the seed within their spans
    outdoor_sparse  an open fenced area (its size drawn from the seed)
               crossed by a grid of lanes, a few small objects and trees
               far apart, one per cell at most

Same kind, seed and parameters give the same world.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

# The order matters: a kind's index seeds its stream (new kinds go at the end).
KINDS = ("office", "warehouse", "outdoor", "office_symmetric", "warehouse_aisles", "corridor", "outdoor_sparse")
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

    def flag(self, key: str) -> bool:
        v = self.values[key]
        if not isinstance(v, bool):
            raise WorldGenError(f"{self.kind}.{key}: expected true or false, got {v!r}")
        return v

    def choice(self, key: str, options: tuple[str, ...]) -> str:
        v = self.values[key]
        if v not in options:
            raise WorldGenError(f"{self.kind}.{key}: expected one of {', '.join(options)}, got {v!r}")
        return v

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
    o = _office_params(p)
    b = _Builder()
    ys, halves = _office_frame(b, o)
    doors: dict[tuple[int, int], list[tuple[float, float]]] = {}
    stops: dict[int, list[float]] = {}
    for half in halves:
        for room in _rooms(rng, o, o.x0, o.x1, tall=half[1] - half[0] > 3.0):
            _draw_room(b, o, ys, half, room, doors, stops)
    return _office_corridors(b, o, ys, doors, stops)


OFFICE_SYMMETRIC = OFFICE | {"mirror": "xy"}


def _office_symmetric(rng, p: _Params) -> tuple[dict, Roadmap]:
    """An office whose rooms, doors and desks are drawn for one half (or
    quarter) and mirrored: `mirror` x about the vertical centre line, y
    about the horizontal one, xy both (a half turn maps it onto itself)."""
    o = _office_params(p)
    mirror = p.choice("mirror", ("x", "y", "xy"))
    b = _Builder()
    ys, halves = _office_frame(b, o)
    doors: dict[tuple[int, int], list[tuple[float, float]]] = {}
    stops: dict[int, list[float]] = {}
    plans: list[list[tuple]] = []
    for h0, h1, _, _ in halves:
        partner = _mirror_half(halves[: len(plans)], h0, h1, o.height)
        if "y" in mirror and partner is not None:
            plan = plans[partner]
        elif "x" in mirror:
            # millimetres, as the builder writes them, so that the mirror image is exact
            left = [tuple(_mm(v) for v in r) for r in _rooms(rng, o, o.x0, o.width / 2, tall=h1 - h0 > 3.0)]
            plan = left + [_mirrored(r, o.width) for r in reversed(left)]
        else:
            plan = _rooms(rng, o, o.x0, o.x1, tall=h1 - h0 > 3.0)
        plans.append(plan)
    for half, plan in zip(halves, plans, strict=True):
        for room in plan:
            _draw_room(b, o, ys, half, room, doors, stops)
    return _office_corridors(b, o, ys, doors, stops)


def _mirror_half(halves, h0: float, h1: float, height: float) -> int | None:
    """The index of the half among `halves` that mirrors (h0, h1) about
    the horizontal centre line, if there is one."""
    for j, (g0, g1, _, _) in enumerate(halves):
        if abs(g0 + h1 - height) + abs(g1 + h0 - height) < 1e-6:
            return j
    return None


@dataclass(frozen=True)
class _OfficeParams:
    width: float
    height: float
    corridors: int
    cw: float  # corridor width
    door: float
    room_w: tuple[float, float]
    desk_p: float

    @property
    def x0(self) -> float:  # the rooms lie between the two vertical corridors
        return self.cw

    @property
    def x1(self) -> float:
        return self.width - self.cw


def _office_params(p: _Params) -> _OfficeParams:
    width, height = p.pair("size", 8.0)
    n_corr = p.integer("corridors", 1)
    cw, door = p.number("corridor_width", 1.0), p.number("door_width", 0.7)
    room_w, desk_p = p.span("room_width", door + 0.6), p.probability("desks")
    if height < n_corr * (cw + 4.0) or width < 2 * cw + 2 * room_w[1]:
        raise WorldGenError(
            f"{p.kind}.size: {width:g} x {height:g} m is too small for {n_corr} corridors "
            f"of {cw:g} m with rooms of {room_w[1]:g} m"
        )
    return _OfficeParams(width, height, n_corr, cw, door, room_w, desk_p)


def _office_frame(b: _Builder, o: _OfficeParams) -> tuple[list[float], list[tuple[float, float, int, int]]]:
    """Outer wall and the walls between bands of rooms; the corridors'
    heights and the halves of bands, (y0, y1, corridor, side of it)."""
    b.wall([(0, 0), (o.width, 0), (o.width, o.height), (0, o.height), (0, 0)])
    # Horizontal corridors at evenly spaced heights, vertical ones at both
    # ends; bands of rooms between them, split in two where a band lies
    # between two corridors (each half opens onto its own corridor).
    n_corr, cw = o.corridors, o.cw
    ys = [o.height * (k + 1) / (n_corr + 1) for k in range(n_corr)]
    cuts = [0.0] + [e for y in ys for e in (y - cw / 2, y + cw / 2)] + [o.height]
    halves = []
    for k in range(n_corr + 1):
        y0, y1 = cuts[2 * k], cuts[2 * k + 1]
        b.wall([(o.x0, y0), (o.x0, y1)])
        b.wall([(o.x1, y0), (o.x1, y1)])
        if 0 < k < n_corr:
            mid = (y0 + y1) / 2
            b.wall([(o.x0, mid), (o.x1, mid)])
            halves += [(y0, mid, k - 1, 1), (mid, y1, k, -1)]
        else:
            halves.append((y0, y1, 0, -1) if k == 0 else (y0, y1, k - 1, 1))
    return ys, halves


def _rooms(rng, o: _OfficeParams, xa0: float, xb0: float, tall: bool) -> list[tuple]:
    """Rooms side by side from xa0 to xb0: (x from, x to, door centre,
    desk centre or None)."""
    xs = np.cumsum([xa0] + _split(rng, xb0 - xa0, o.room_w))
    out = []
    for xa, xb in zip(xs[:-1], xs[1:], strict=True):
        dx = float(rng.uniform(xa + 0.3 + o.door / 2, xb - 0.3 - o.door / 2))
        desk = None
        if rng.random() < o.desk_p and (xb - xa) > 2.4 and tall:
            desk = float(rng.uniform(xa + 0.8, xb - 0.8))
        out.append((xa, xb, dx, desk))
    return out


def _mm(v):
    return None if v is None else round(float(v), 3)


def _mirrored(room: tuple, width: float) -> tuple:
    xa, xb, dx, desk = room
    return (_mm(width - xb), _mm(width - xa), _mm(width - dx), None if desk is None else _mm(width - desk))


def _draw_room(b: _Builder, o: _OfficeParams, ys, half, room, doors: dict, stops: dict) -> None:
    """A room's wall on its right (but the last one's), its door in the
    corridor wall, its roadmap branch and its desk."""
    h0, h1, corr, side = half
    xa, xb, dx, desk = room
    face = h0 if side == 1 else h1  # the corridor wall its doors are in
    if xb < o.x1 - 1e-3:  # (a mirrored plan ends on x1 to the millimetre)
        b.wall([(xb, h0), (xb, h1)])
    doors.setdefault((corr, side), []).append((dx - o.x0 - o.door / 2, dx - o.x0 + o.door / 2))
    stops.setdefault(corr, []).append(dx)
    b.path([(dx, ys[corr]), (dx, face + side * 0.6), ((xa + xb) / 2, (h0 + h1) / 2)])
    if desk is not None:
        far = h1 - 0.6 if side == 1 else h0 + 0.6
        b.box(desk, far, 1.2, 0.6)


def _office_corridors(b: _Builder, o: _OfficeParams, ys, doors: dict, stops: dict) -> tuple[dict, Roadmap]:
    cw = o.cw
    for corr, y in enumerate(ys):
        for side in (-1, 1):
            wy = y + side * cw / 2
            b.gapped((o.x0, wy), (o.x1, wy), doors.get((corr, side), []))
        b.line([(cw / 2, y), (o.width - cw / 2, y)] + [(x, y) for x in stops.get(corr, [])])
    for x in (cw / 2, o.width - cw / 2):
        b.line([(x, y) for y in ys])
    return b.finish([-1.0, -1.0, o.width + 1.0, o.height + 1.0])


# ---------------------------------------------------------------- warehouse

WAREHOUSE = {
    "size": [36.0, 28.0],
    "aisle_width": 2.4,
    "shelf_depth": 1.0,
    "cross_aisle": 3.0,
    "gap": 0.15,
    "pallets": 6,
    "identical_rows": False,
}
# Every row the same: a shift by one aisle maps the racks onto themselves.
WAREHOUSE_AISLES = WAREHOUSE | {"identical_rows": True, "pallets": 0}


def _warehouse(rng, p: _Params) -> tuple[dict, Roadmap]:
    width, height = p.pair("size", 10.0)
    aisle, depth = p.number("aisle_width", 1.2), p.number("shelf_depth", 0.3)
    cross, gap_p, pallets = p.number("cross_aisle", 1.5), p.probability("gap"), p.integer("pallets", 0)
    identical = p.flag("identical_rows")
    pitch = aisle + depth
    n_shelves = int((width - 2 * cross) // pitch)
    if n_shelves < 2 or height < 3 * cross + 4.0:
        raise WorldGenError(
            f"{p.kind}.size: {width:g} x {height:g} m is too small for two shelf rows "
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
    # both runs are mid - 1.5 cross long: one draw of bays serves every row
    same = _split(rng, runs[0][1] - runs[0][0], (2.0, 3.0)) if identical else None
    for k in range(n_shelves):
        cx = left + k * pitch + depth / 2
        for y0, y1 in runs:
            # a shelf row in bays of 2-3 m; a missing bay now and then
            bays = same or _split(rng, y1 - y0, (2.0, 3.0))
            y = y0
            for bay in bays:
                if same or rng.random() >= gap_p:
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
    _fence(b, rng, width, height)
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


# ---------------------------------------------------------------- corridor

CORRIDOR = {"length": [40.0, 70.0], "separation": [8.0, 14.0], "corridor_width": [1.8, 2.6], "recesses": 2}
RECESS = (1.0, 0.4)  # width and depth of a recess [m]


def _corridor(rng, p: _Params) -> tuple[dict, Roadmap]:
    """Two long corridors joined at both ends around a solid block: the
    robots can tour it, and their scans see two parallel walls most of the
    way (the recesses, on slots 3 m apart, are all there is besides)."""
    length, sep = float(rng.uniform(*p.span("length", 10.0))), float(rng.uniform(*p.span("separation", 4.0)))
    cw = float(rng.uniform(*p.span("corridor_width", 1.0)))
    n_rec = p.integer("recesses", 0)
    if sep < 2 * cw + 1.0:
        raise WorldGenError(f"{p.kind}.separation: {sep:g} m leaves no block between corridors of {cw:g} m")
    slots = [(side, float(x)) for side in (0, 1) for x in np.arange(2.0, length - 3.0, 3.0)]
    if n_rec > len(slots):
        raise WorldGenError(f"{p.kind}.recesses: {n_rec} do not fit along {length:g} m (at most {len(slots)})")
    gaps: dict[int, list[tuple[float, float]]] = {0: [], 1: []}
    for i in sorted(int(k) for k in rng.choice(len(slots), size=n_rec, replace=False)):
        side, x = slots[i]
        gaps[side].append((x, x + RECESS[0]))
    b = _Builder()
    b.gapped((0, 0), (length, 0), gaps[0])
    b.wall([(length, 0), (length, sep)])
    b.gapped((0, sep), (length, sep), gaps[1])
    b.wall([(0, sep), (0, 0)])
    for side, y, out in ((0, 0.0, -RECESS[1]), (1, sep, sep + RECESS[1])):
        for x0, x1 in gaps[side]:
            b.wall([(x0, y), (x0, out), (x1, out), (x1, y)])
    b.wall([(cw, cw), (length - cw, cw), (length - cw, sep - cw), (cw, sep - cw), (cw, cw)])
    # the ring's centre line, a node every 4 m at most (edges stay short for the tours)
    c = cw / 2
    corners = [(c, c), (length - c, c), (length - c, sep - c), (c, sep - c), (c, c)]
    for (ax, ay), (bx, by) in zip(corners[:-1], corners[1:], strict=True):
        n = max(1, math.ceil(math.hypot(bx - ax, by - ay) / 4.0))
        b.path([(ax + (bx - ax) * k / n, ay + (by - ay) * k / n) for k in range(n + 1)])
    return b.finish([-1.0, -1.0, length + 1.0, sep + 1.0])


# ---------------------------------------------------------------- outdoor_sparse

OUTDOOR_SPARSE = {
    "width": [40.0, 60.0],
    "height": [30.0, 45.0],
    "lane_spacing": 8.0,
    "objects": 5,
    "trees": 3,
    "object_size": [0.4, 1.2],
}
LANE_MARGIN = 3.0  # [m] between the fence and the outermost lanes
JITTER = 1.0  # [m] an object's offset from its cell's centre, at most, each way


def _outdoor_sparse(rng, p: _Params) -> tuple[dict, Roadmap]:
    """An open fenced area, a grid of lanes (the roadmap) and, in a few of
    the cells between them, one small box or tree each."""
    width, height = float(rng.uniform(*p.span("width", 10.0))), float(rng.uniform(*p.span("height", 10.0)))
    spacing, size = p.number("lane_spacing", 4.0), p.span("object_size", 0.1)
    n_obj, n_trees = p.integer("objects", 0), p.integer("trees", 0)
    if JITTER + size[1] / math.sqrt(2) + 0.6 > spacing / 2:
        raise WorldGenError(f"{p.kind}.object_size: objects of {size[1]:g} m would reach lanes {spacing:g} m apart")
    lanes = [_lanes(extent, spacing) for extent in (width, height)]
    if min(len(v) for v in lanes) < 2:
        raise WorldGenError(f"{p.kind}.lane_spacing: {spacing:g} m leaves fewer than two lanes each way")
    cells = [(i, j) for i in range(len(lanes[0]) - 1) for j in range(len(lanes[1]) - 1)]
    if n_obj + n_trees > len(cells):
        raise WorldGenError(f"{p.kind}.objects: {n_obj} objects and {n_trees} trees, {len(cells)} cells")
    b = _Builder()
    _fence(b, rng, width, height)
    for n, c in enumerate(rng.permutation(len(cells))[: n_obj + n_trees]):
        i, j = cells[int(c)]
        cx = (lanes[0][i] + lanes[0][i + 1]) / 2 + float(rng.uniform(-JITTER, JITTER))
        cy = (lanes[1][j] + lanes[1][j + 1]) / 2 + float(rng.uniform(-JITTER, JITTER))
        if n < n_obj:
            b.box(cx, cy, float(rng.uniform(*size)), float(rng.uniform(*size)), float(rng.uniform(0.0, 90.0)))
        else:
            b.circle(cx, cy, float(rng.uniform(0.15, 0.3)))
    for y in lanes[1]:
        b.line([(x, y) for x in lanes[0]])
    for x in lanes[0]:
        b.line([(x, y) for y in lanes[1]])
    return b.finish([-3.0, -3.0, width + 3.0, height + 3.0])


def _lanes(extent: float, spacing: float) -> list[float]:
    """Lane positions `spacing` apart, centred, at least LANE_MARGIN from the fence."""
    n = int((extent - 2 * LANE_MARGIN) // spacing) + 1 if extent > 2 * LANE_MARGIN else 0
    start = (extent - (n - 1) * spacing) / 2
    return [start + k * spacing for k in range(n)]


def _fence(b: _Builder, rng, width: float, height: float) -> None:
    """A fence around, with a gap on each side."""
    for a, c in (
        ((0, 0), (width, 0)),
        ((width, 0), (width, height)),
        ((width, height), (0, height)),
        ((0, height), (0, 0)),
    ):
        length = math.hypot(c[0] - a[0], c[1] - a[1])
        g = float(rng.uniform(0.2, 0.7)) * length
        b.gapped(a, c, [(g, g + 3.0)])


GENERATORS: dict[str, tuple[Callable, dict]] = {
    "office": (_office, OFFICE),
    "warehouse": (_warehouse, WAREHOUSE),
    "outdoor": (_outdoor, OUTDOOR),
    "office_symmetric": (_office_symmetric, OFFICE_SYMMETRIC),
    "warehouse_aisles": (_warehouse, WAREHOUSE_AISLES),
    "corridor": (_corridor, CORRIDOR),
    "outdoor_sparse": (_outdoor_sparse, OUTDOOR_SPARSE),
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
