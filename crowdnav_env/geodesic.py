"""The cost-to-go through the static map: the shortest free path's length to the goal.

A scenario's goal distance field is a Dijkstra search over the cells a robot disc may occupy
(:meth:`~crowdnav_env.static_map.StaticMap.free_grid`), from the goal outwards, on a
16-neighbour stencil (the 8 neighbours and the 8 knight moves), so that straight runs err
by at most about 3% against the Euclidean distance where nothing is in the way. A point's
value is the least, over the four cell centres around it, of the centre's value plus its
distance to the point (infinite where all four are blocked or cut off from the goal).

No library here does this on a grid with obstacles (scikit-fmm would add a compiled
dependency for one feature); the search is 40 compiled lines.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from crowdnav_env.geometry_kernels import jit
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


@jit
def _dijkstra(free, x0, y0, rx, ry, gx, gy, stencil):  # pragma: no cover - compiled
    ny, nx = free.shape
    dist = np.full((ny, nx), np.inf)
    heap = [(0.0, 0, 0)]
    heap.pop()
    # Seeds: the free centres within two cells of the goal, at their distance to it.
    ci = math.floor((gy - y0) / ry)
    cj = math.floor((gx - x0) / rx)
    for i in range(max(ci - 2, 0), min(ci + 3, ny)):
        for j in range(max(cj - 2, 0), min(cj + 3, nx)):
            if free[i, j]:
                d = math.hypot(x0 + (j + 0.5) * rx - gx, y0 + (i + 0.5) * ry - gy)
                if d < dist[i, j]:
                    dist[i, j] = d
                    heapq.heappush(heap, (d, i, j))
    while len(heap) > 0:
        d, i, j = heapq.heappop(heap)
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
            nd = d + math.hypot(di * ry, dj * rx)
            if nd < dist[a, b]:
                dist[a, b] = nd
                heapq.heappush(heap, (nd, a, b))
    return dist


@jit
def _lookup(dist, x0, y0, rx, ry, points):  # pragma: no cover - compiled
    ny, nx = dist.shape
    out = np.full(points.shape[0], np.inf)
    for k in range(points.shape[0]):
        px, py = points[k, 0], points[k, 1]
        i0 = math.floor((py - y0) / ry - 0.5)
        j0 = math.floor((px - x0) / rx - 0.5)
        best = np.inf
        for i in range(i0, i0 + 2):
            for j in range(j0, j0 + 2):
                if 0 <= i < ny and 0 <= j < nx and dist[i, j] < np.inf:
                    cx, cy = x0 + (j + 0.5) * rx, y0 + (i + 0.5) * ry
                    v = dist[i, j] + math.hypot(cx - px, cy - py)
                    best = min(best, v)
        out[k] = best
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
