"""The cost-to-go through the static map: the shortest free path's length to the goal.

A scenario's goal distance field is a Dijkstra search over the cells a robot disc may occupy
(:meth:`~crowdnav_env.static_map.StaticMap.free_grid`), from the goal outwards, on a
16-neighbour stencil (the 8 neighbours and the 8 knight moves), so that straight runs err
by at most about 3% against the Euclidean distance where nothing is in the way. A point's
value is the least, over the four cell centres around it, of the centre's value plus its
distance to the point (infinite where all four are blocked or cut off from the goal).

No library here does this on a grid with obstacles (scikit-fmm would add a compiled
dependency for one feature); the search is 90 compiled lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crowdnav_env.geometry_kernels import goal_frame, inline, jit
from crowdnav_env.static_map import StaticMap

#: Cell side of the field, m.
RESOLUTION = 0.1
_STENCIL = np.array(
    [
        (di, dj)
        for di in range(-2, 3)
        for dj in range(-2, 3)
        if (di, dj) != (0, 0) and max(abs(di), abs(dj)) <= 2 and math.gcd(abs(di), abs(dj)) == 1
    ],
    dtype=np.int64,
)


@inline
def _heap_push(keys, items, size, key, item):  # pragma: no cover - compiled
    """Sift (key, item) up into the binary min-heap ``keys[:size]``; returns the new size."""
    k = size
    while k > 0:
        parent = (k - 1) >> 1
        if keys[parent] <= key:
            break
        keys[k], items[k] = keys[parent], items[parent]
        k = parent
    keys[k], items[k] = key, item
    return size + 1


@inline
def _heap_pop(keys, items, size):  # pragma: no cover - compiled
    """Remove the root of the heap ``keys[:size]`` (read it first); returns the new size."""
    size -= 1
    key, item = keys[size], items[size]
    k = 0
    while True:
        c = 2 * k + 1
        if c >= size:
            break
        if c + 1 < size and keys[c + 1] < keys[c]:
            c += 1
        if key <= keys[c]:
            break
        keys[k], items[k] = keys[c], items[c]
        k = c
    if size > 0:
        keys[k], items[k] = key, item
    return size


@jit
def _dijkstra(free, x0, y0, rx, ry, gx, gy, stencil):  # pragma: no cover - compiled
    ny, nx = free.shape
    dist = np.full((ny, nx), np.inf)
    # A binary heap of (distance, flat cell) in two arrays, stale entries skipped when popped
    # (twice as fast as heapq's tuples; the distances do not depend on the order of ties).
    # Room for every push there can be: the (at most 25) seeds, and one per move out of each
    # free cell (a cell is expanded once: it is pushed again only with a smaller distance).
    cap = 25 + stencil.shape[0] * int(free.sum())
    keys, items, size = np.empty(cap), np.empty(cap, np.int64), 0
    # Seeds: the free centres within two cells of the goal, at their distance to it.
    ci = math.floor((gy - y0) / ry)
    cj = math.floor((gx - x0) / rx)
    for i in range(max(ci - 2, 0), min(ci + 3, ny)):
        for j in range(max(cj - 2, 0), min(cj + 3, nx)):
            if free[i, j]:
                d = math.hypot(x0 + (j + 0.5) * rx - gx, y0 + (i + 0.5) * ry - gy)
                if d < dist[i, j]:
                    dist[i, j] = d
                    size = _heap_push(keys, items, size, d, i * nx + j)
    lengths = np.empty(stencil.shape[0])
    for s in range(stencil.shape[0]):
        lengths[s] = math.hypot(stencil[s, 0] * ry, stencil[s, 1] * rx)
    while size > 0:
        d, ij = keys[0], items[0]
        size = _heap_pop(keys, items, size)
        i, j = ij // nx, ij % nx
        if d > dist[i, j]:
            continue
        for s in range(stencil.shape[0]):
            di, dj = stencil[s, 0], stencil[s, 1]
            a, b = i + di, j + dj
            if a < 0 or a >= ny or b < 0 or b >= nx or not free[a, b]:
                continue
            # The move's segment crosses two more cells (no corner cutting): both free.
            if abs(di) == 2:
                m = i + di // 2
                if not (free[m, j] and free[m, b]):
                    continue
            elif abs(dj) == 2:
                m = j + dj // 2
                if not (free[i, m] and free[a, m]):
                    continue
            elif di != 0 and dj != 0 and not (free[a, j] and free[i, b]):
                continue
            nd = d + lengths[s]
            if nd < dist[a, b]:
                dist[a, b] = nd
                size = _heap_push(keys, items, size, nd, a * nx + b)
    return dist


@inline
def _value(dist, x0, y0, rx, ry, px, py):  # pragma: no cover - compiled
    """The field at point (px, py): the least, over the four cell centres around it, of the
    centre's value plus its distance to the point."""
    ny, nx = dist.shape
    i0 = math.floor((py - y0) / ry - 0.5)
    j0 = math.floor((px - x0) / rx - 0.5)
    best = np.inf
    for i in range(i0, i0 + 2):
        for j in range(j0, j0 + 2):
            if 0 <= i < ny and 0 <= j < nx and dist[i, j] < np.inf:
                cx, cy = x0 + (j + 0.5) * rx, y0 + (i + 0.5) * ry
                v = dist[i, j] + math.hypot(cx - px, cy - py)
                best = min(best, v)
    return best


@jit
def _lookup(dist, x0, y0, rx, ry, points):  # pragma: no cover - compiled
    out = np.empty(points.shape[0])
    for k in range(points.shape[0]):
        out[k] = _value(dist, x0, y0, rx, ry, points[k, 0], points[k, 1])
    return out


@jit
def _slots(dist, x0, y0, rx, ry, positions, goal, lattice, step, clip, cap):  # pragma: no cover
    b, n = positions.shape[0], lattice.shape[0]
    out = np.empty((b, n + 1), dtype=np.float32)
    for k in range(b):
        px, py = positions[k, 0], positions[k, 1]
        here = _value(dist, x0, y0, rx, ry, px, py)
        out[k, 0] = min(here, cap)
        if math.isinf(here):  # cut off from the goal: no change anywhere
            out[k, 1:] = 0.0
            continue
        c, s, _ = goal_frame(px, py, goal[0], goal[1])
        for m in range(n):
            qx = px + lattice[m, 0] * c - lattice[m, 1] * s
            qy = py + lattice[m, 0] * s + lattice[m, 1] * c
            d = (_value(dist, x0, y0, rx, ry, qx, qy) - here) / step
            out[k, m + 1] = min(max(d, -clip), clip)  # d is never NaN: here is finite
    return out


@dataclass(frozen=True)
class GoalDistanceField:
    """The free-path length to one goal over a scenario's static map (see the module)."""

    dist: np.ndarray  #: (ny, nx) m, inf where blocked or cut off
    origin: np.ndarray  #: (2,) lower-left corner of the grid
    cell: tuple[float, float]  #: cell side along x and y, m

    @classmethod
    def build(
        cls, static_map: StaticMap, goal: np.ndarray, radius: float, resolution: float = RESOLUTION
    ) -> GoalDistanceField:
        """The field of ``goal`` for a disc of ``radius`` in ``static_map``."""
        free, _, _ = static_map.free_grid(float(radius), float(resolution))
        x0, y0, x1, y1 = (float(v) for v in static_map.bounds)
        ny, nx = free.shape
        rx, ry = (x1 - x0) / nx, (y1 - y0) / ny  # free_grid's cell centres
        g = np.asarray(goal, dtype=np.float64)
        dist = _dijkstra(free, x0, y0, rx, ry, float(g[0]), float(g[1]), _STENCIL)
        return cls(dist, np.array([x0, y0]), (rx, ry))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """(B,) free-path length from each of the (B, 2) ``points`` to the goal, m."""
        pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))
        x0, y0 = (float(v) for v in self.origin)
        return _lookup(self.dist, x0, y0, *self.cell, pts)

    def slots(
        self,
        positions: np.ndarray,
        goal: np.ndarray,
        lattice: np.ndarray,
        step: float,
        clip: float,
        cap: float,
    ) -> np.ndarray:
        """(B, n + 1) float32 in one compiled pass: the field at each of the (B, 2)
        ``positions`` (capped at ``cap``), then the change of it at each lattice point
        (``lattice`` in the goal frame, as the env's candidates) in units of ``step``, clipped
        to +-``clip`` (0 for every point where the position itself is cut off)."""
        x0, y0 = (float(v) for v in self.origin)
        pts = np.ascontiguousarray(np.asarray(positions, dtype=np.float64).reshape(-1, 2))
        return _slots(self.dist, x0, y0, *self.cell, pts, goal, lattice, step, clip, cap)
