"""The 2-D world: walls, boxes, poles and point landmarks.

A world is described by a plain mapping (parsed from the scenario's world
YAML by `scenario.py`):

    bounds: [xmin, ymin, xmax, ymax]      # extent of the ground-truth grid
    walls:                                 # polylines with a thickness
      - {points: [[x, y], ...], thickness: 0.1}
    boxes:                                 # rectangles, yaw about the centre
      - {center: [x, y], size: [length, width], yaw_deg: 0}
    circles:                               # poles; `landmark` makes one a landmark
      - {center: [x, y], radius: 0.05, landmark: 3}
    landmarks:                             # point landmarks with no extent
      - {id: 7, xy: [x, y]}

Everything solid is reduced to two arrays the ray caster understands:
line segments (x1, y1, x2, y2) and circles (cx, cy, r). A thick wall becomes
one rectangle per polyline segment, lengthened by half the thickness at
both ends so that consecutive pieces overlap at the corners instead of
leaving a notch a beam could slip through.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mrslam.core.streams import GridMap, LandmarkMap


class WorldError(ValueError):
    """A world description that cannot be built; the text names the key."""


@dataclass(frozen=True)
class World:
    bounds: tuple[float, float, float, float]
    polygons: tuple[np.ndarray, ...]  # convex, counter-clockwise, (K, 2) each
    segments: np.ndarray  # (M, 4) all polygon edges
    circles: np.ndarray  # (C, 3) cx, cy, r
    landmark_ids: np.ndarray  # (L,) int64
    landmark_xy: np.ndarray  # (L, 2)

    @property
    def landmark_map(self) -> LandmarkMap:
        return LandmarkMap(landmark_id=self.landmark_ids, xy=self.landmark_xy, sd=np.zeros_like(self.landmark_xy))


def _xy(value, key: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError):
        raise WorldError(f"{key}: expected [x, y], got {value!r}") from None
    return x, y


def _positive(value, key: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise WorldError(f"{key}: expected a number, got {value!r}") from None
    if not v > 0:
        raise WorldError(f"{key}: must be > 0, got {v}")
    return v


def _rectangle(cx: float, cy: float, length: float, width: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = length / 2.0, width / 2.0
    corners = [(-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw)]
    return np.array([(cx + c * u - s * v, cy + s * u + c * v) for u, v in corners])


def _wall_pieces(points: list[tuple[float, float]], thickness: float) -> list[np.ndarray]:
    pieces = []
    for (x1, y1), (x2, y2) in zip(points[:-1], points[1:], strict=True):
        length = math.hypot(x2 - x1, y2 - y1)
        if length == 0.0:
            continue
        pieces.append(
            _rectangle((x1 + x2) / 2, (y1 + y2) / 2, length + thickness, thickness, math.atan2(y2 - y1, x2 - x1))
        )
    return pieces


def _edges(polygon: np.ndarray) -> np.ndarray:
    nxt = np.roll(polygon, -1, axis=0)
    return np.hstack([polygon, nxt])


def build_world(spec: Mapping) -> World:
    """A `World` from its mapping description (see the module docstring)."""
    if not isinstance(spec, Mapping):
        raise WorldError("world: expected a mapping")
    unknown = set(spec) - {"bounds", "walls", "boxes", "circles", "landmarks", "name", "description"}
    if unknown:
        raise WorldError(f"world: unknown keys {sorted(unknown)}")
    try:
        xmin, ymin, xmax, ymax = (float(v) for v in spec["bounds"])
    except KeyError:
        raise WorldError("bounds: missing") from None
    except (TypeError, ValueError):
        raise WorldError(f"bounds: expected [xmin, ymin, xmax, ymax], got {spec['bounds']!r}") from None
    if not (xmax > xmin and ymax > ymin):
        raise WorldError("bounds: empty extent")

    polygons: list[np.ndarray] = []
    for i, wall in enumerate(spec.get("walls") or []):
        key = f"walls[{i}]"
        pts = [_xy(p, f"{key}.points") for p in wall.get("points", [])]
        if len(pts) < 2:
            raise WorldError(f"{key}.points: need at least two points")
        polygons += _wall_pieces(pts, _positive(wall.get("thickness", 0.1), f"{key}.thickness"))
    for i, box in enumerate(spec.get("boxes") or []):
        key = f"boxes[{i}]"
        cx, cy = _xy(box.get("center"), f"{key}.center")
        length, width = _xy(box.get("size"), f"{key}.size")
        polygons.append(
            _rectangle(
                cx,
                cy,
                _positive(length, f"{key}.size"),
                _positive(width, f"{key}.size"),
                math.radians(float(box.get("yaw_deg", 0.0))),
            )
        )

    circles, ids, xys = [], [], []
    for i, circ in enumerate(spec.get("circles") or []):
        key = f"circles[{i}]"
        cx, cy = _xy(circ.get("center"), f"{key}.center")
        circles.append((cx, cy, _positive(circ.get("radius"), f"{key}.radius")))
        if circ.get("landmark") is not None:
            ids.append(int(circ["landmark"]))
            xys.append((cx, cy))
    for i, lm in enumerate(spec.get("landmarks") or []):
        key = f"landmarks[{i}]"
        if "id" not in lm:
            raise WorldError(f"{key}.id: missing")
        ids.append(int(lm["id"]))
        xys.append(_xy(lm.get("xy"), f"{key}.xy"))
    if len(set(ids)) != len(ids):
        raise WorldError(f"landmarks: duplicate ids {sorted(i for i in set(ids) if ids.count(i) > 1)}")

    order = np.argsort(np.asarray(ids, dtype=np.int64), kind="stable")
    segments = np.vstack([_edges(p) for p in polygons]) if polygons else np.zeros((0, 4))
    return World(
        bounds=(xmin, ymin, xmax, ymax),
        polygons=tuple(polygons),
        segments=np.ascontiguousarray(segments, dtype=np.float64),
        circles=np.ascontiguousarray(np.reshape(circles, (-1, 3)), dtype=np.float64),
        landmark_ids=np.asarray(ids, dtype=np.int64)[order],
        landmark_xy=np.reshape(np.asarray(xys, dtype=np.float64), (-1, 2))[order],
    )


def _inside(solid: np.ndarray, xy: np.ndarray, inflate: float = 0.0) -> np.ndarray:
    """Points inside one solid: a convex counter-clockwise polygon (K, 2)
    or a circle (cx, cy, r), grown by `inflate` (square corners, the safe side)."""
    if solid.ndim == 1:
        return np.hypot(xy[:, 0] - solid[0], xy[:, 1] - solid[1]) <= solid[2] + inflate
    edge = np.roll(solid, -1, axis=0) - solid
    normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    dist = np.einsum("nkj,kj->nk", xy[:, None, :] - solid[None, :, :], normal)
    return np.all(dist <= inflate, axis=1)


def occupied(world: World, xy: np.ndarray, inflate: float = 0.0) -> np.ndarray:
    """Whether each point (N, 2) lies inside a solid (grown by `inflate`)."""
    xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
    inside = np.zeros(len(xy), dtype=bool)
    for solid in (*world.polygons, *world.circles):
        inside |= _inside(solid, xy, inflate)
    return inside


def ground_truth_grid(world: World, resolution: float = 0.05) -> GridMap:
    """The world rasterised: a cell is occupied (1) when a solid covers its
    centre, else free (0); solids thinner than a cell are drawn along their
    outline so that none falls between the cell centres."""
    if not resolution > 0:
        raise WorldError(f"resolution: must be > 0, got {resolution}")
    xmin, ymin, xmax, ymax = world.bounds
    cols = int(math.ceil((xmax - xmin) / resolution - 1e-9))
    rows = int(math.ceil((ymax - ymin) / resolution - 1e-9))
    occ = np.zeros((rows, cols), dtype=bool)
    # Only the cells under each solid's bounding box are tested.
    boxes = [(p, p.min(axis=0), p.max(axis=0)) for p in world.polygons]
    boxes += [(c, c[:2] - c[2], c[:2] + c[2]) for c in world.circles]
    for solid, lo, hi in boxes:
        c0, r0 = np.maximum(np.floor((lo - (xmin, ymin)) / resolution).astype(int), 0)
        c1, r1 = np.minimum(np.ceil((hi - (xmin, ymin)) / resolution).astype(int), (cols, rows))
        if c1 <= c0 or r1 <= r0:
            continue
        gx, gy = np.meshgrid(
            xmin + (np.arange(c0, c1) + 0.5) * resolution, ymin + (np.arange(r0, r1) + 0.5) * resolution
        )
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        occ[r0:r1, c0:c1] |= _inside(solid, pts).reshape(r1 - r0, c1 - c0)
    for poly in world.polygons:
        if _width(poly) < resolution:
            for x1, y1, x2, y2 in _edges(poly):
                n = max(2, int(math.ceil(math.hypot(x2 - x1, y2 - y1) / (0.5 * resolution))) + 1)
                s = np.linspace(0.0, 1.0, n)
                _mark(occ, x1 + s * (x2 - x1), y1 + s * (y2 - y1), xmin, ymin, resolution)
    for x0, y0, r in world.circles:
        if 2 * r < resolution:
            a = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
            _mark(occ, np.append(x0 + r * np.cos(a), x0), np.append(y0 + r * np.sin(a), y0), xmin, ymin, resolution)
    return GridMap(occupancy=occ.astype(np.int8), origin=(xmin, ymin), resolution=float(resolution))


def _width(poly: np.ndarray) -> float:
    """Smallest extent of a convex polygon across any of its edges."""
    best = math.inf
    for x1, y1, x2, y2 in _edges(poly):
        ex, ey = x2 - x1, y2 - y1
        norm = math.hypot(ex, ey)
        if norm > 0:
            best = min(best, float(np.max(np.abs((poly[:, 0] - x1) * ey - (poly[:, 1] - y1) * ex)) / norm))
    return best


def _mark(occ: np.ndarray, x: np.ndarray, y: np.ndarray, xmin: float, ymin: float, res: float) -> None:
    col = np.floor((x - xmin) / res).astype(np.int64)
    row = np.floor((y - ymin) / res).astype(np.int64)
    ok = (row >= 0) & (row < occ.shape[0]) & (col >= 0) & (col < occ.shape[1])
    occ[row[ok], col[ok]] = True
