"""Compiled (numba) segment geometry: the scalar primitives every kernel shares (point and
segment distances, intersections, swept clearance, the goal-aligned frame) and the static
map's batch queries.

Each kernel loops over a batch in machine code, so one call serves a batch of one (a
``step()``) as cheaply as numpy cannot (numpy costs about a microsecond per array
operation, and an observation needs hundreds), and a batch of thousands (Monte-Carlo
rollouts) without building (batch x segments x rays) temporaries. The numpy functions of
:mod:`crowdnav_env.geometry` (and ``tests/reference.py``) are the reference the tests check
these kernels against. Compiled code is cached on disk (``cache=True``): the first import on
a machine compiles for a few seconds, later ones load in milliseconds.
"""

from __future__ import annotations

import math

import numba
import numpy as np

EPS = 1e-12
#: The decorators of every kernel: compiled, cached on disk, releasing the GIL; ``inline``
#: for scalar helpers that are inlined into their callers.
jit = numba.njit(cache=True, nogil=True)
inline = numba.njit(cache=True, nogil=True, inline="always")


# ------------------------------------------------------------------------ scalar geometry
@inline
def point_segment_distance(px, py, ax, ay, bx, by):
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    den = abx * abx + aby * aby
    t = (apx * abx + apy * aby) / den if den > EPS else 0.0
    t = min(max(t, 0.0), 1.0)
    dx, dy = apx - t * abx, apy - t * aby
    return math.sqrt(dx * dx + dy * dy)


@inline
def segments_intersect(p0x, p0y, p1x, p1y, ax, ay, bx, by):
    rx, ry = p1x - p0x, p1y - p0y
    sx, sy = bx - ax, by - ay
    qx, qy = ax - p0x, ay - p0y
    den = rx * sy - ry * sx
    if abs(den) <= EPS:
        return False
    t = (qx * sy - qy * sx) / den
    u = (qx * ry - qy * rx) / den
    return 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0


@inline
def segment_segment_distance(p0x, p0y, p1x, p1y, ax, ay, bx, by):
    if segments_intersect(p0x, p0y, p1x, p1y, ax, ay, bx, by):
        return 0.0
    d = point_segment_distance(p0x, p0y, ax, ay, bx, by)
    d = min(d, point_segment_distance(p1x, p1y, ax, ay, bx, by))
    d = min(d, point_segment_distance(ax, ay, p0x, p0y, p1x, p1y))
    return min(d, point_segment_distance(bx, by, p0x, p0y, p1x, p1y))


@inline
def swept_clear(p0x, p0y, p1x, p1y, seg_a, seg_b, radius):
    for s in range(seg_a.shape[0]):
        d = segment_segment_distance(
            p0x, p0y, p1x, p1y, seg_a[s, 0], seg_a[s, 1], seg_b[s, 0], seg_b[s, 1]
        )
        if d < radius:
            return False
    return True


@inline
def min_point_distance(px, py, seg_a, seg_b):
    best = np.inf
    for s in range(seg_a.shape[0]):
        best = min(
            best,
            point_segment_distance(px, py, seg_a[s, 0], seg_a[s, 1], seg_b[s, 0], seg_b[s, 1]),
        )
    return best


@inline
def clip_abs(x, limit):
    return min(max(x, -limit), limit)


@inline
def goal_frame(px, py, gx, gy):
    dx, dy = gx - px, gy - py
    dist = math.sqrt(dx * dx + dy * dy)
    if dist > 1e-9:
        return dx / dist, dy / dist, dist
    return 1.0, 0.0, dist


# ------------------------------------------------------------------------- batch kernels
@jit
def point_clearance(points, seg_a, seg_b):
    """(P,) distance from points (P, 2) to the nearest segment."""
    out = np.empty(points.shape[0])
    for i in range(points.shape[0]):
        out[i] = min_point_distance(points[i, 0], points[i, 1], seg_a, seg_b)
    return out


@inline
def in_polygon(x, y, edge_a, edge_b, first, stop):
    """Whether (x, y) is inside the polygon of edges ``first:stop`` (even-odd rule)."""
    inside = False
    for e in range(first, stop):
        ay, by = edge_a[e, 1], edge_b[e, 1]
        if (ay > y) != (by > y):
            xc = edge_a[e, 0] + (y - ay) * (edge_b[e, 0] - edge_a[e, 0]) / (by - ay)
            if x < xc:
                inside = not inside
    return inside


@inline
def point_blocked(x, y, bounds, edge_a, edge_b, poly_start):
    """Whether (x, y) lies outside the box ``bounds`` or inside a polygon."""
    blocked = x < bounds[0] or x > bounds[2] or y < bounds[1] or y > bounds[3]
    k = 0
    while not blocked and k < poly_start.shape[0] - 1:
        blocked = in_polygon(x, y, edge_a, edge_b, poly_start[k], poly_start[k + 1])
        k += 1
    return blocked


@jit
def points_blocked(points, bounds, edge_a, edge_b, poly_start):
    """(P,) bool: outside the box ``bounds`` or inside a polygon (even-odd rule).

    Polygon ``k`` owns edges ``poly_start[k]:poly_start[k + 1]``.
    """
    out = np.empty(points.shape[0], dtype=np.bool_)
    for i in range(points.shape[0]):
        out[i] = point_blocked(points[i, 0], points[i, 1], bounds, edge_a, edge_b, poly_start)
    return out


@jit
def static_clearance(points, bounds, edge_a, edge_b, poly_start, seg_a, seg_b):
    """(P,) :func:`point_clearance` of points (P, 2), 0 where :func:`points_blocked`."""
    out = np.empty(points.shape[0])
    for i in range(points.shape[0]):
        x, y = points[i, 0], points[i, 1]
        if point_blocked(x, y, bounds, edge_a, edge_b, poly_start):
            out[i] = 0.0
        else:
            out[i] = min_point_distance(x, y, seg_a, seg_b)
    return out


@inline
def _cell_range(lo, hi, centres):
    """Indices ``[i0, i1)`` of the (uniformly spaced) ``centres`` that may lie in [lo, hi],
    with a cell of margin either side for rounding."""
    n = centres.shape[0]
    if n < 2:
        return 0, n
    step = centres[1] - centres[0]
    i0 = math.floor((lo - centres[0]) / step) - 1
    i1 = math.ceil((hi - centres[0]) / step) + 2
    return max(min(i0, n), 0), max(min(i1, n), 0)


@jit
def cell_centres(lo, hi, resolution):
    """The centres of ``max(int((hi - lo) / resolution), 1)`` equal cells spanning
    [lo, hi]: ``lo + (np.arange(n) + 0.5) * (hi - lo) / n``, element by element."""
    n = max(int((hi - lo) / resolution), 1)
    out = np.empty(n)
    for i in range(n):
        out[i] = lo + (i + 0.5) * (hi - lo) / n
    return out


@jit
def free_cells(xs, ys, inflate, bounds, edge_a, edge_b, poly_start, seg_a, seg_b):
    """(ny, nx) bool: ``static_clearance(cell centre) >= inflate`` for ``inflate > 0`` on the
    grid of centres ``xs`` x ``ys`` (uniformly spaced), visiting for each segment and polygon
    only the cells near its bounding box: the same values at a fraction of the work."""
    nx, ny = xs.shape[0], ys.shape[0]
    free = np.ones((ny, nx), dtype=np.bool_)
    for i in range(nx):
        if xs[i] < bounds[0] or xs[i] > bounds[2]:
            free[:, i] = False
    for j in range(ny):
        if ys[j] < bounds[1] or ys[j] > bounds[3]:
            free[j, :] = False
    for s in range(seg_a.shape[0]):
        ax, ay, bx, by = seg_a[s, 0], seg_a[s, 1], seg_b[s, 0], seg_b[s, 1]
        i0, i1 = _cell_range(min(ax, bx) - inflate, max(ax, bx) + inflate, xs)
        j0, j1 = _cell_range(min(ay, by) - inflate, max(ay, by) + inflate, ys)
        for j in range(j0, j1):
            for i in range(i0, i1):
                if free[j, i] and point_segment_distance(xs[i], ys[j], ax, ay, bx, by) < inflate:
                    free[j, i] = False
    for k in range(poly_start.shape[0] - 1):
        first, stop = poly_start[k], poly_start[k + 1]
        x0, y0 = np.inf, np.inf
        x1, y1 = -np.inf, -np.inf
        for e in range(first, stop):
            x0, x1 = min(x0, edge_a[e, 0]), max(x1, edge_a[e, 0])
            y0, y1 = min(y0, edge_a[e, 1]), max(y1, edge_a[e, 1])
        i0, i1 = _cell_range(x0, x1, xs)
        j0, j1 = _cell_range(y0, y1, ys)
        for j in range(j0, j1):
            for i in range(i0, i1):
                if free[j, i] and in_polygon(xs[i], ys[j], edge_a, edge_b, first, stop):
                    free[j, i] = False
    return free


@jit
def segment_clearance(p0, p1, seg_a, seg_b):
    """(P,) distance from segments p0-p1 (P, 2) to the nearest static segment."""
    out = np.empty(p0.shape[0])
    for i in range(p0.shape[0]):
        best = np.inf
        for s in range(seg_a.shape[0]):
            best = min(
                best,
                segment_segment_distance(
                    p0[i, 0],
                    p0[i, 1],
                    p1[i, 0],
                    p1[i, 1],
                    seg_a[s, 0],
                    seg_a[s, 1],
                    seg_b[s, 0],
                    seg_b[s, 1],
                ),
            )
        out[i] = best
    return out


@jit
def map_segments(corners, sizes, bounds):
    """A static map's arrays from its polygons' corners laid end to end (C, 2), ``sizes``
    (P,) corners each: (edge_a, edge_b, edge_ids, poly_start, seg_a, seg_b), as
    ``geometry.polygon_edges`` gives the edges (each corner to the next, wrapping round per
    polygon), ``poly_start`` (P + 1,) each polygon's first edge, and the segments every
    clearance query reads: the edges, then the sides of ``bounds`` (x0, y0, x1, y1)."""
    n_edges, n_polys = corners.shape[0], sizes.shape[0]
    edge_a = corners.copy()
    edge_b = np.empty((n_edges, 2))
    ids = np.empty(n_edges, dtype=np.int64)
    poly_start = np.zeros(n_polys + 1, dtype=np.int64)
    for p in range(n_polys):
        first = poly_start[p]
        poly_start[p + 1] = first + sizes[p]
        for k in range(sizes[p]):
            nxt = first + (k + 1) % sizes[p]
            edge_b[first + k, 0], edge_b[first + k, 1] = corners[nxt, 0], corners[nxt, 1]
            ids[first + k] = p
    seg_a = np.empty((n_edges + 4, 2))
    seg_b = np.empty((n_edges + 4, 2))
    seg_a[:n_edges] = edge_a
    seg_b[:n_edges] = edge_b
    x0, y0, x1, y1 = bounds[0], bounds[1], bounds[2], bounds[3]
    box = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
    for k in range(4):
        seg_a[n_edges + k, 0], seg_a[n_edges + k, 1] = box[k][0], box[k][1]
        seg_b[n_edges + k, 0], seg_b[n_edges + k, 1] = box[(k + 1) % 4][0], box[(k + 1) % 4][1]
    return edge_a, edge_b, ids, poly_start, seg_a, seg_b


@jit
def box_corners(cx, cy, w, h, angle, out):
    """``geometry.box_polygon(cx, cy, w, h, angle)`` into ``out`` (4, 2)."""
    c, s = math.cos(angle), math.sin(angle)
    hw, hh = w * 0.5, h * 0.5
    xs = (-hw, hw, hw, -hw)
    ys = (-hh, -hh, hh, hh)
    for k in range(4):
        out[k, 0] = xs[k] * c - ys[k] * s + cx
        out[k, 1] = xs[k] * s + ys[k] * c + cy
