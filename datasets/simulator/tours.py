"""Tours of a generated world: a walk along its roadmap that explores it,
drawn from a seed (a scenario route `{tour: <metres>, seed: <k>}`)."""

from __future__ import annotations

from collections.abc import Collection

import numpy as np

from .worldgen import Roadmap, WorldGenError


def tour(
    roadmap: Roadmap, length: float, seed: int, start: int | None = None, avoid: Collection[int] = ()
) -> list[tuple[float, float]]:
    """Roadmap nodes a robot visits on a walk of about `length` metres that
    explores (`tour_nodes`), as coordinates."""
    return [(float(x), float(y)) for x, y in roadmap.nodes[tour_nodes(roadmap, length, seed, start, avoid)]]


def tour_nodes(
    roadmap: Roadmap, length: float, seed: int, start: int | None = None, avoid: Collection[int] = ()
) -> list[int]:
    """Indices of the roadmap nodes a robot visits on a walk of about
    `length` metres that explores: from `start` (drawn with `seed` if None,
    again while it is one of `avoid`, the other robots' starts: two robots
    cannot stand in one place), each step along an edge it has not driven
    yet where there is one (drawn with `seed`), else towards the nearest
    node with such an edge; never straight back unless at a dead end."""
    if len(roadmap.nodes) < 2 or not roadmap.edges:
        raise WorldGenError("tour: the world's roadmap has no edges")
    rng = np.random.default_rng(np.random.SeedSequence([seed, 77]))
    if start is None:
        if len(set(avoid)) >= len(roadmap.nodes):
            raise WorldGenError(f"tour: the roadmap's {len(roadmap.nodes)} nodes are all other robots' starts")
        # Redrawn from the same generator, so a tour whose first draw is free
        # is the one it was before any other robot was considered.
        here = int(rng.integers(len(roadmap.nodes)))
        while here in avoid:
            here = int(rng.integers(len(roadmap.nodes)))
    else:
        here = int(start)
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
    return out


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
