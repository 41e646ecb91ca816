"""Property-based tests of crowdnav_env.geometry against brute-force references."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from matplotlib.path import Path

from crowdnav_env import geometry

coord = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coord, coord).map(lambda p: np.array(p, dtype=float))


@st.composite
def segments(draw, min_n: int = 1, max_n: int = 3):
    n = draw(st.integers(min_n, max_n))
    a = np.array([draw(point) for _ in range(n)])
    b = np.array([draw(point) for _ in range(n)])
    return a, b


def _tol(*segments: tuple[np.ndarray, np.ndarray]) -> float:
    """Absolute tolerance: 1e-9, plus the length of any segment shorter than 1e-6 m (the
    functions treat those as points: their squared length is below the 1e-12 guard)."""
    tol = 1e-9
    for a, b in segments:
        length = float(np.linalg.norm(np.asarray(b) - np.asarray(a)))
        tol += length if length < 1e-6 else 0.0
    return tol


def _dense(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    u = np.linspace(0.0, 1.0, n)[:, None]
    return a + u * (b - a)


def _exact_point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Independent scalar reference (plain Python floats)."""
    ax, ay, bx, by, px, py = (float(v) for v in (*a, *b, *p))
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    t = 0.0 if ll == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / ll))
    return float(np.hypot(px - (ax + t * dx), py - (ay + t * dy)))


# ------------------------------------------------------------------ point_segment_distance
@given(point, segments())
def test_point_segment_distance_matches_dense_sampling(p, seg):
    a, b = seg
    d = geometry.point_segment_distance(p, a, b)
    assert d.shape == (len(a),)
    n = 4001
    for i in range(len(a)):
        dense = np.linalg.norm(_dense(a[i], b[i], n) - p, axis=1).min()
        length = np.linalg.norm(b[i] - a[i])
        tol = _tol((a[i], b[i]))
        assert d[i] <= dense + tol
        assert dense <= d[i] + length / (n - 1) / 2 + tol
        assert d[i] == pytest.approx(_exact_point_segment(p, a[i], b[i]), abs=tol)


def test_point_segment_distance_broadcasts_over_batches():
    rng = np.random.default_rng(0)
    p = rng.uniform(-5, 5, (4, 3, 2))
    a, b = rng.uniform(-5, 5, (6, 2)), rng.uniform(-5, 5, (6, 2))
    d = geometry.point_segment_distance(p, a, b)
    assert d.shape == (4, 3, 6)
    for i in range(4):
        for j in range(3):
            for s in range(6):
                assert d[i, j, s] == pytest.approx(_exact_point_segment(p[i, j], a[s], b[s]))


# ---------------------------------------------------------------- segment_segment_distance
def _ssd(p0, p1, a, b) -> float:
    return float(geometry.segment_segment_distance(p0, p1, a[None], b[None])[0])


@given(point, point, point, point)
def test_segment_segment_distance_symmetric_and_below_endpoint_distances(p0, p1, a, b):
    d = _ssd(p0, p1, a, b)
    tol = _tol((p0, p1), (a, b))
    assert d >= 0.0
    assert d == pytest.approx(_ssd(a, b, p0, p1), abs=tol)
    assert d == pytest.approx(_ssd(p1, p0, b, a), abs=tol)
    bound = min(
        _exact_point_segment(p0, a, b),
        _exact_point_segment(p1, a, b),
        _exact_point_segment(a, p0, p1),
        _exact_point_segment(b, p0, p1),
    )
    assert d <= bound + tol


@given(point, point, point, point)
def test_segment_segment_distance_matches_dense_sampling(p0, p1, a, b):
    d = _ssd(p0, p1, a, b)
    n = 600
    u, v = _dense(p0, p1, n), _dense(a, b, n)
    dense = np.sqrt(((u[:, None, :] - v[None, :, :]) ** 2).sum(-1)).min()
    step = (np.linalg.norm(p1 - p0) + np.linalg.norm(b - a)) / (n - 1)
    tol = _tol((p0, p1), (a, b))
    assert d <= dense + tol
    assert dense <= d + step + tol


@given(point, point, point, point)
def test_segment_distance_zero_iff_segments_intersect(p0, p1, a, b):
    r, s = p1 - p0, b - a
    lr, ls = np.linalg.norm(r), np.linalg.norm(s)
    assume(lr > 1e-3 and ls > 1e-3)
    # Non-degenerate: clearly not parallel.
    assume(abs(float(geometry.cross(r, s))) > 1e-3 * lr * ls)
    d = _ssd(p0, p1, a, b)
    hit = bool(geometry.segments_intersect(p0, p1, a[None], b[None])[0])
    # Exclude touching within rounding of each other (the two predicates may disagree there).
    assume(hit or d > 1e-9)
    if hit:
        assert d == 0.0
    else:
        assert d > 0.0
        # The reference says the same: sampled segments stay apart.
        u, v = _dense(p0, p1, 300), _dense(a, b, 300)
        assert np.sqrt(((u[:, None] - v[None]) ** 2).sum(-1)).min() > 0.0


def test_segments_intersect_known_cases():
    a = np.array([[0.0, -1.0], [2.0, -1.0], [0.0, 0.0]])
    b = np.array([[0.0, 1.0], [2.0, 1.0], [1.0, 0.0]])
    p0, p1 = np.array([-1.0, 0.0]), np.array([1.0, 0.0])
    hit = geometry.segments_intersect(p0, p1, a, b)
    # crosses the first; misses the second (beyond the end); collinear overlap: not "proper"
    assert hit.tolist() == [True, False, False]
    d = geometry.segment_segment_distance(p0, p1, a, b)
    np.testing.assert_allclose(d, [0.0, 1.0, 0.0], atol=1e-12)


# -------------------------------------------------------------------- ray_segment_distance
@given(
    point,
    st.floats(0.0, 2 * np.pi, allow_nan=False),
    segments(1, 3),
    st.floats(1.0, 15.0),
)
@settings(max_examples=120)
def test_ray_segment_distance_matches_marching(origin, angle, seg, max_range):
    a, b = seg
    direction = np.array([np.cos(angle), np.sin(angle)])
    h = 1e-3
    t = np.arange(0.0, max_range + h, h)
    ray = origin + t[:, None] * direction
    # Keep cases a marching reference can decide: no grazing, no near-miss of an end point,
    # no origin on a segment.
    for i in range(len(a)):
        s = b[i] - a[i]
        ls = np.linalg.norm(s)
        assume(ls > 0.05)
        assume(abs(float(geometry.cross(direction, s))) / ls > 0.05)
        for end in (a[i], b[i]):
            assume(np.linalg.norm(ray - end, axis=1).min() > 0.01)
        assume(_exact_point_segment(origin, a[i], b[i]) > 0.01)
    dists = _march_dist(ray, a, b)
    close = np.flatnonzero(dists <= h)
    brute = t[close[0]] if len(close) else max_range
    brute = min(brute, max_range)
    got = geometry.ray_segment_distance(origin[None], direction[None, None], a, b, max_range)
    assert got.shape == (1, 1)
    assert 0.0 <= got[0, 0] <= max_range
    assert got[0, 0] == pytest.approx(brute, abs=h / 0.05 + 2 * h)


def _march_dist(ray: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each ray sample to the nearest segment, computed independently."""
    out = np.full(len(ray), np.inf)
    for i in range(len(a)):
        ab = b[i] - a[i]
        t = np.clip(((ray - a[i]) @ ab) / (ab @ ab), 0.0, 1.0)
        out = np.minimum(out, np.linalg.norm(ray - (a[i] + t[:, None] * ab), axis=1))
    return out


def test_ray_segment_distance_known_cases_and_batching():
    # A unit square of segments around the origin.
    c = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    a, b = c, np.roll(c, -1, axis=0)
    origins = np.array([[0.0, 0.0], [0.5, 0.0]])
    ang = np.array([0.0, np.pi / 2, np.pi, np.pi / 4])
    dirs = np.broadcast_to(np.stack([np.cos(ang), np.sin(ang)], -1), (2, 4, 2))
    got = geometry.ray_segment_distance(origins, dirs, a, b, 10.0)
    expect = np.array([[1.0, 1.0, 1.0, np.sqrt(2)], [0.5, 1.0, 1.5, 0.5 * np.sqrt(2)]])
    np.testing.assert_allclose(got, expect, atol=1e-12)
    capped = geometry.ray_segment_distance(origins, dirs, a, b, 0.75)
    np.testing.assert_allclose(capped, np.minimum(expect, 0.75), atol=1e-12)
    # No segments at all: every ray is max_range.
    empty = np.zeros((0, 2))
    np.testing.assert_array_equal(
        geometry.ray_segment_distance(origins, dirs, empty, empty, 3.0), np.full((2, 4), 3.0)
    )


# -------------------------------------------------------------- moving_points_min_distance
@given(point, point)
def test_moving_points_min_distance_matches_dense_time_sampling(rel0, rel1):
    d, s = geometry.moving_points_min_distance(rel0, rel1)
    n = 20001
    tau = np.linspace(0.0, 1.0, n)[:, None]
    traj = rel0 + tau * (rel1 - rel0)
    dense = np.linalg.norm(traj, axis=1).min()
    assert 0.0 <= s <= 1.0
    assert d <= dense + 1e-9
    assert dense <= d + np.linalg.norm(rel1 - rel0) / (n - 1) + 1e-9
    assert np.linalg.norm(rel0 + s * (rel1 - rel0)) == pytest.approx(d, abs=1e-9)


def test_moving_points_min_distance_head_on_crossing():
    # Other passes through self at mid-step: closest approach 0 at s = 0.5.
    d, s = geometry.moving_points_min_distance(np.array([[0.0, 2.0]]), np.array([[0.0, -2.0]]))
    assert d[0] == pytest.approx(0.0, abs=1e-12)
    assert s[0] == pytest.approx(0.5)
    # Moving apart: minimum at the start.
    d, s = geometry.moving_points_min_distance(np.array([1.0, 0.0]), np.array([3.0, 0.0]))
    assert (float(d), float(s)) == (1.0, 0.0)


# ----------------------------------------------------------------- points_in_polygons / box
boxes = st.tuples(
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(0.1, 4),
    st.floats(0.1, 4),
    st.floats(0, 2 * np.pi),
)


@given(st.lists(boxes, min_size=1, max_size=4), st.integers(0, 2**32 - 1))
def test_points_in_polygons_matches_matplotlib(box_list, seed):
    polys = tuple(geometry.box_polygon(*bx) for bx in box_list)
    a, b, ids = geometry.polygon_edges(polys)
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-8, 8, (200, 2))
    # Points next to an edge are ambiguous for any implementation: drop them.
    pts = pts[geometry.point_segment_distance(pts, a, b).min(-1) > 1e-6]
    got = geometry.points_in_polygons(pts, a, b, ids, len(polys))
    assert got.shape == (len(pts), len(polys))
    for k, poly in enumerate(polys):
        ref = Path(poly).contains_points(pts)
        np.testing.assert_array_equal(got[:, k], ref)


def test_points_in_polygons_known_and_empty():
    sq = geometry.box_polygon(0.0, 0.0, 2.0, 2.0)
    tri = np.array([[3.0, 0.0], [5.0, 0.0], [4.0, 2.0]])
    a, b, ids = geometry.polygon_edges((sq, tri))
    pts = np.array([[0.0, 0.0], [0.9, -0.9], [1.1, 0.0], [4.0, 0.5], [4.2, 1.9], [3.1, 1.5]])
    got = geometry.points_in_polygons(pts, a, b, ids, 2)
    expect = [
        [True, False],
        [True, False],
        [False, False],
        [False, True],
        [False, False],
        [False, False],
    ]
    assert got.tolist() == expect
    ea, eb, eids = geometry.polygon_edges(())
    assert geometry.points_in_polygons(pts, ea, eb, eids, 0).shape == (len(pts), 0)


@given(boxes)
def test_box_polygon_is_ccw_rectangle(bx):
    cx, cy, w, h, angle = bx
    poly = geometry.box_polygon(cx, cy, w, h, angle)
    assert poly.shape == (4, 2)
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    assert area == pytest.approx(w * h, rel=1e-9)  # positive: counter-clockwise
    np.testing.assert_allclose(poly.mean(0), [cx, cy], atol=1e-9)
    sides = np.linalg.norm(np.roll(poly, -1, 0) - poly, axis=1)
    np.testing.assert_allclose(sides, [w, h, w, h], rtol=1e-9)


@given(point, st.floats(0, 2 * np.pi))
def test_rotate_preserves_length_and_turns_by_angle(v, angle):
    out = geometry.rotate(v, np.cos(angle), np.sin(angle))
    assert np.linalg.norm(out) == pytest.approx(np.linalg.norm(v), abs=1e-9)
    # rotating back recovers the vector
    back = geometry.rotate(out, np.cos(-angle), np.sin(-angle))
    np.testing.assert_allclose(back, v, atol=1e-9)
    if np.linalg.norm(v) > 1e-3:
        turn = np.arctan2(geometry.cross(v, out), float(v @ out))
        assert np.angle(np.exp(1j * (turn - angle))) == pytest.approx(0.0, abs=1e-6)


@given(st.lists(boxes, min_size=0, max_size=6))
def test_static_map_arrays_equal_the_numpy_edges(box_list):
    """StaticMap's compiled arrays are polygon_edges' edges, the polygons' first edges and
    the edges followed by the box's four sides, exactly (a triangle among the boxes)."""
    from crowdnav_env.static_map import StaticMap

    polys = (*(geometry.box_polygon(*bx) for bx in box_list), np.array([[3.0, 0], [5, 0], [4, 2]]))
    bounds = np.array([-7.0, -6.5, 7.5, 6.0])
    m = StaticMap(polys, bounds)
    a, b, ids = geometry.polygon_edges(polys)
    box = np.array([[-7.0, -6.5], [7.5, -6.5], [7.5, 6.0], [-7.0, 6.0], [-7.0, -6.5]])
    starts = np.concatenate([[0], np.cumsum([len(p) for p in polys])])
    for got, want in (
        (m.edge_a, a),
        (m.edge_b, b),
        (m.edge_ids, ids),
        (m.blocked_args[3], starts),
        (m.seg_a, np.concatenate([a, box[:4]])),
        (m.seg_b, np.concatenate([b, box[1:]])),
    ):
        assert got.dtype == want.dtype
        np.testing.assert_array_equal(got, want)
    empty = StaticMap((), bounds)
    assert empty.edge_a.shape == (0, 2) and len(empty.seg_a) == 4
