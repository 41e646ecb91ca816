"""Vectorised 2-D geometry: distances, ray casts, swept discs, polygons.

Every function broadcasts over leading batch dimensions; segments are given as two arrays
``a`` and ``b`` of shape ``(S, 2)`` (start and end points). No Python loop runs per point,
per segment or per person.
"""

from __future__ import annotations

import numpy as np

from crowdnav_env import libm

_EPS = 1e-12


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z-component of the cross product of 2-D vectors (broadcasting)."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` (..., 2) to segments ``a``-``b`` (S, 2): shape (..., S)."""
    p = p[..., None, :]
    ab = b - a
    ap = p - a
    denom = np.maximum(np.einsum("sd,sd->s", ab, ab), _EPS)
    t = np.clip(np.einsum("...sd,sd->...s", ap, ab) / denom, 0.0, 1.0)
    d = ap - t[..., None] * ab
    return np.sqrt(np.einsum("...d,...d->...", d, d))


def segments_intersect(p0: np.ndarray, p1: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether segments ``p0``-``p1`` (..., 2) properly cross segments ``a``-``b`` (S, 2)."""
    r = (p1 - p0)[..., None, :]
    s = b - a
    qp = a - p0[..., None, :]
    denom = cross(r, s)
    ok = np.abs(denom) > _EPS
    safe = np.where(ok, denom, 1.0)
    t = cross(qp, s) / safe
    u = cross(qp, r) / safe
    return ok & (t >= 0.0) & (t <= 1.0) & (u >= 0.0) & (u <= 1.0)


def segment_segment_distance(
    p0: np.ndarray, p1: np.ndarray, a: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """Minimum distance between segments ``p0``-``p1`` (..., 2) and ``a``-``b`` (S, 2): (..., S).

    The minimum over two segments is attained at an end point of one of them unless they
    cross, in which case it is zero.
    """
    d = np.minimum(point_segment_distance(p0, a, b), point_segment_distance(p1, a, b))
    # End points of the obstacle segments against the moving segment (one segment each).
    seg_a = p0[..., None, :]
    seg_b = p1[..., None, :]
    d = np.minimum(d, _point_to_own_segment(a, seg_a, seg_b))
    d = np.minimum(d, _point_to_own_segment(b, seg_a, seg_b))
    return np.where(segments_intersect(p0, p1, a, b), 0.0, d)


def _point_to_own_segment(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``q`` (S, 2) to segment ``a``-``b`` (..., 1, 2), paired: (..., S)."""
    ab = b - a
    denom = np.maximum(np.einsum("...d,...d->...", ab, ab), _EPS)
    t = np.clip(np.einsum("...d,...d->...", q - a, ab) / denom, 0.0, 1.0)
    d = q - (a + t[..., None] * ab)
    return np.sqrt(np.einsum("...d,...d->...", d, d))


def ray_segment_distance(
    origins: np.ndarray,
    directions: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    max_range: float,
) -> np.ndarray:
    """Distance along unit rays to the first segment hit, capped at ``max_range``.

    :param origins: (B, 2) ray origins.
    :param directions: (B, R, 2) unit directions.
    :param a: (S, 2) segment starts. :param b: (S, 2) segment ends.
    :return: (B, R) distances in metres.
    """
    s = b - a  # (S, 2)
    qp = a[None, :, :] - origins[:, None, :]  # (B, S, 2)
    d = directions[:, :, None, :]  # (B, R, 1, 2)
    denom = d[..., 0] * s[:, 1] - d[..., 1] * s[:, 0]  # (B, R, S)
    ok = np.abs(denom) > _EPS
    safe = np.where(ok, denom, 1.0)
    qpe = qp[:, None, :, :]
    t = (qpe[..., 0] * s[:, 1] - qpe[..., 1] * s[:, 0]) / safe
    u = (qpe[..., 0] * d[..., 1] - qpe[..., 1] * d[..., 0]) / safe
    hit = ok & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
    t = np.where(hit, t, max_range)
    if t.shape[-1] == 0:
        return np.full(directions.shape[:2], max_range)
    return np.minimum(t.min(axis=-1), max_range)


def moving_points_min_distance(rel0: np.ndarray, rel1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest approach of two points moving linearly over one step.

    :param rel0: (..., 2) relative position (other minus self) at the start of the step.
    :param rel1: (..., 2) relative position at the end of the step.
    :return: the minimum distance over the step and the step fraction in [0, 1] where it occurs.
    """
    dv = rel1 - rel0
    vv = np.einsum("...d,...d->...", dv, dv)
    moving = vv > 0.0
    s = np.where(moving, -np.einsum("...d,...d->...", rel0, dv) / np.where(moving, vv, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    closest = rel0 + s[..., None] * dv
    return np.sqrt(np.einsum("...d,...d->...", closest, closest)), s


def points_in_polygons(
    points: np.ndarray, a: np.ndarray, b: np.ndarray, polygon_ids: np.ndarray, n_polygons: int
) -> np.ndarray:
    """Even-odd test of points (..., 2) against polygons given by their edges.

    :param a: (S, 2) edge starts. :param b: (S, 2) edge ends.
    :param polygon_ids: (S,) index of the polygon each edge belongs to, sorted, every
        polygon present (as :func:`polygon_edges` returns them).
    :return: (..., n_polygons) bool, True where a point lies strictly inside a polygon.
    """
    p = points[..., None, :]
    ay, by = a[:, 1], b[:, 1]
    straddles = (ay > p[..., 1]) != (by > p[..., 1])
    dy = np.where(straddles, by - ay, 1.0)
    x_cross = a[:, 0] + (p[..., 1] - ay) * (b[:, 0] - a[:, 0]) / dy
    crossing = straddles & (p[..., 0] < x_cross)
    if n_polygons == 0:
        return np.zeros((*points.shape[:-1], 0), dtype=bool)
    # Edges of one polygon are contiguous: sum crossings per polygon with reduceat.
    starts = np.flatnonzero(np.r_[True, polygon_ids[1:] != polygon_ids[:-1]])
    out = np.add.reduceat(crossing.astype(np.int8), starts, axis=-1)
    return (out % 2) == 1


def polygon_edges(polygons: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges of closed polygons: starts (S, 2), ends (S, 2), polygon index per edge (S,)."""
    if not polygons:
        empty = np.zeros((0, 2))
        return empty, empty.copy(), np.zeros(0, dtype=np.int64)
    a = np.concatenate(polygons, axis=0)
    sizes = np.array([len(poly) for poly in polygons])
    ends = np.cumsum(sizes)
    after = np.arange(1, len(a) + 1)  # each corner's successor, wrapping round per polygon
    after[ends - 1] = ends - sizes
    ids = np.repeat(np.arange(len(polygons), dtype=np.int64), sizes)
    return a, a[after], ids


def box_polygon(cx: float, cy: float, w: float, h: float, angle: float = 0.0) -> np.ndarray:
    """Counter-clockwise corners (4, 2) of a ``w`` x ``h`` rectangle centred at (cx, cy)."""
    # Elementwise products, not ``@``: a matrix product goes to BLAS, whose kernel (chosen
    # by CPU) may fuse the multiply and the add, so its last bit depended on the machine.
    x = np.array([-w, w, w, -w]) * 0.5
    y = np.array([-h, -h, h, h]) * 0.5
    c, s = (float(v) for v in libm.cos_sin(angle))
    return np.stack((x * c - y * s + cx, x * s + y * c + cy), axis=1)


def rotate(v: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """Rotate vectors (..., 2) by angles given by ``cos``/``sin`` broadcast against (...)."""
    return np.stack((v[..., 0] * cos - v[..., 1] * sin, v[..., 0] * sin + v[..., 1] * cos), -1)
