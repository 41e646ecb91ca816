"""``upo``: the UPO scans (``crowdnav_env/data/upo``) as scenarios.

Each input image of the UPO data (robotics-upo/upo_fcn_learning, see its PROVENANCE.md) is a
200 x 200 local map around the robot, 0.05 m per pixel. Pixel (row ``r``, column ``c``) covers
x in ``[c, c + 1) * 0.05 - 5`` and y in ``(5 - (r + 1) * 0.05, 5 - r * 0.05]`` (the authors'
``worldToImg``: columns along the robot's forward x, rows along -y), so the robot, at the world
origin, is at pixel (100, 100). :func:`parse_image` reads a scene from it:

- each pixel's class is the nearest nominal grey level (free 0, goal 63, person 102, a
  person's orientation triangle 153, laser obstacle point 204);
- the goal is the disc of radius 4 px (0.2 m), the people the discs of radius 6 px (0.3 m),
  each fitted as the integer centre pixel that best explains the blob (robust to the image
  edge and to the goal drawn over a person); the goal is that pixel's centre;
- a person's heading, and its centre within that pixel, are those that make the redrawn
  orientation triangle (base the disc's diameter across the heading, apex 0.45 m ahead)
  overlap the image's triangle best (:func:`fit_person`);
- the obstacles are the laser points: each obstacle pixel's centre (the best estimate of a
  point drawn in it) as a 1 cm square, runs of pixels along rows and then equal runs of
  consecutive rows merged into one rectangle through their centres. (Whole-pixel squares
  would grow every point by up to half a pixel: in 388 of the RRT* inputs a wall's pixel
  corner then lies 0.28 m from the robot, inside its 0.3 m disc, where its pixel centre lies
  0.318 m away.)

:func:`scene_scenario` makes the :class:`~crowdnav_env.scenarios.base.Scenario`: robot at the
origin, the goal, the rectangles, every person standing (speed 0) and facing its heading (its
first waypoint 1 cm ahead: the crowd simulator's initial heading, kept while standing), in a box
:data:`MARGIN` larger than the image each side (the arena's sides are walls to the robot, so
the box must let its 0.3 m disc reach a goal at the image's edge; beyond the image the map is
unknown and taken as free). The ``upo`` family serves the images of a set by seed.
"""

from __future__ import annotations

import csv
import functools
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np
import numpy.typing as npt

from crowdnav_env.scenarios.base import HumanParams, Scenario, register_scenario

#: The UPO data shipped with the package, and its image sets.
UPO_DIR = Path(__file__).resolve().parents[1] / "data" / "upo"
#: What this project derived from them: the data rule's exclusions, the RRT* inputs' scans.
DERIVED_DIR = UPO_DIR.parent / "upo_derived"
EXCLUDED_CSV = DERIVED_DIR / "excluded.csv"
SETS = ("rrt_test_500", "human_set1", "human_set2", "human_set3")
SIZE = 200
CENTRE = 100
RESOLUTION = 0.05  # m per pixel
#: Class indices and their nominal grey levels.
FREE, GOAL, PERSON, TRIANGLE, OBSTACLE = range(5)
LEVELS = np.array([0, 63, 102, 153, 204])
GOAL_RADIUS_PX = 4
PERSON_RADIUS_PX = 6
#: The orientation triangle's apex, ahead of the centre (0.3 m radius + 0.15 m), m.
APEX = 0.45
#: Blobs of a class smaller than this (pixels) are JPEG specks, not a disc.
MIN_BLOB = 12
#: A laser point is its pixel's centre, as a square of this half side, m.
POINT_HALF_SIDE = 0.005
#: The arena extends this far beyond the image on each side, m.
MARGIN = 0.5
#: A standing person's first waypoint lies this far ahead of it (its heading), m.
HEADING_LEAD = 0.01


@dataclass(frozen=True, eq=False)
class UpoScene:
    """What an input image shows, in world coordinates (m, rad; robot at the origin).

    :param goal: (2,) the goal disc's centre.
    :param people: (H, 2) the people's centres. :param headings: (H,) their headings.
    :param rectangles: (K, 4) obstacle boxes ``x0, y0, x1, y1`` (:func:`obstacle_rectangles`).
    """

    goal: np.ndarray
    people: np.ndarray
    headings: np.ndarray
    rectangles: np.ndarray

    def polygons(self) -> tuple[np.ndarray, ...]:
        """The rectangles as counter-clockwise corner arrays (4, 2)."""
        return tuple(
            np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) for x0, y0, x1, y1 in self.rectangles
        )


# ------------------------------------------------------------------------- pixels <-> world
def pixel_centres(rows: npt.ArrayLike, cols: npt.ArrayLike) -> np.ndarray:
    """World points (N, 2) of the centres of pixels ``(rows, cols)``."""
    r, c = np.asarray(rows, dtype=np.float64), np.asarray(cols, dtype=np.float64)
    return np.stack([(c + 0.5 - CENTRE) * RESOLUTION, (CENTRE - r - 0.5) * RESOLUTION], axis=-1)


def world_to_pixel(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pixels (rows, cols) holding world points (..., 2), as the authors drew them."""
    p = np.asarray(points, dtype=np.float64)
    cols = np.floor((CENTRE * RESOLUTION + p[..., 0]) / RESOLUTION).astype(np.int64)
    rows = np.floor((CENTRE * RESOLUTION - p[..., 1]) / RESOLUTION).astype(np.int64)
    return rows, cols


# ------------------------------------------------------------------------------- reading
def read_image(path: str | Path) -> np.ndarray:
    """A UPO image as a (200, 200) uint8 array; ``FileNotFoundError`` for a missing file and
    ``ValueError`` for one that is not a 200 x 200 greyscale image."""
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no UPO image at {p}")
    try:
        with Image.open(p) as im:
            mode = im.mode
            a = np.asarray(im)
    except UnidentifiedImageError as e:
        raise ValueError(f"{p} is not an image: {e}") from None
    if mode != "L" or a.shape != (SIZE, SIZE):
        raise ValueError(
            f"{p}: a UPO image is {SIZE} x {SIZE} greyscale (uint8), got shape {a.shape}, "
            f"mode {mode}"
        )
    return a


#: The class of each grey level: the nearest of :data:`LEVELS`.
_CLASS_OF = np.abs(np.arange(256)[:, None] - LEVELS).argmin(axis=1).astype(np.int8)


def classify(image: np.ndarray) -> np.ndarray:
    """(200, 200) int8 class of each pixel: the nearest of :data:`LEVELS`."""
    return _CLASS_OF[np.asarray(image, dtype=np.uint8)]


def components(mask: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The 8-connected components of a boolean image: (rows, cols) of each, in scan order."""
    todo = {(int(r), int(c)) for r, c in zip(*np.nonzero(mask), strict=True)}
    out = []
    for seed in sorted(todo):
        if seed not in todo:
            continue
        todo.discard(seed)
        stack, comp = [seed], [seed]
        while stack:
            r, c = stack.pop()
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    q = (r + dr, c + dc)
                    if q in todo:
                        todo.discard(q)
                        stack.append(q)
                        comp.append(q)
        arr = np.array(comp)
        out.append((arr[:, 0], arr[:, 1]))
    return out


@functools.cache
def disc_offsets(radius: int) -> np.ndarray:
    """(N, 2) (row, col) offsets of a filled disc of ``radius`` px (``dr^2 + dc^2 <= r^2``:
    49 pixels for the goal, 113 for a person, as the images show)."""
    d = np.arange(-radius, radius + 1)
    dr, dc = np.meshgrid(d, d, indexing="ij")
    keep = dr**2 + dc**2 <= radius**2
    return np.stack([dr[keep], dc[keep]], axis=1)


def fit_disc(weights: np.ndarray, rows: np.ndarray, cols: np.ndarray, radius: int) -> np.ndarray:
    """The centre pixel (row, col) near a blob whose disc of ``radius`` collects the most
    ``weights`` (+1 on the blob, 0 where it may be hidden or off the image, -1 elsewhere);
    ties go to the candidate nearest the blob's centroid."""
    pad = radius + 2
    w = np.pad(weights, pad, constant_values=0)
    r0, r1 = max(rows.min() - 2, 0), min(rows.max() + 2, SIZE - 1)
    c0, c1 = max(cols.min() - 2, 0), min(cols.max() + 2, SIZE - 1)
    grid = np.meshgrid(np.arange(r0, r1 + 1), np.arange(c0, c1 + 1), indexing="ij")
    cr, cc = grid[0].ravel(), grid[1].ravel()
    off = disc_offsets(radius)
    score = w[cr[:, None] + off[:, 0] + pad, cc[:, None] + off[:, 1] + pad].sum(axis=1)
    near = (cr - rows.mean()) ** 2 + (cc - cols.mean()) ** 2
    best = np.lexsort((near, -score))[0]
    return np.array([cr[best], cc[best]])


# ------------------------------------------------------------------------------ triangles
#: Half side of the window a person's triangle is fitted in, px (the apex is 9 px out).
WINDOW = 12
#: The sub-pixel positions tried for a person's centre within its pixel, px.
SUBPIXEL = (0.125, 0.375, 0.625, 0.875)
#: Headings tried around the direction of the triangle pixels' centroid, degrees.
HEADING_SEARCH = np.arange(-25, 26)


def triangle_masks(centres: np.ndarray, headings: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """(K, W, W) masks (W = 2 WINDOW + 1, pixel ``origin`` (row, col) at [0, 0]) of people's
    orientation triangles as the authors' ``fillPoly`` drew them: the corners 0.3 m to either
    side of ``centres`` (K, 2) (world) and the apex :data:`APEX` ahead along ``headings``
    (K,), each put in its pixel; the pixels whose index lies in the closed triangle of those,
    plus each edge's 8-connected line (what OpenCV adds for a non-antialiased polygon)."""
    w = 2 * WINDOW + 1
    ang = headings[:, None] + np.array([np.pi / 2, -np.pi / 2, 0.0])  # (K, 3)
    reach = np.array([PERSON_RADIUS_PX * RESOLUTION, PERSON_RADIUS_PX * RESOLUTION, APEX])
    corners = centres[:, None, :] + reach[:, None] * np.stack([np.cos(ang), np.sin(ang)], -1)
    vr, vc = world_to_pixel(corners)
    return _raster_triangles(vr - origin[0], vc - origin[1], w)


@numba.njit(cache=True, nogil=True)
def _raster_triangles(vr: np.ndarray, vc: np.ndarray, w: int) -> np.ndarray:
    """:func:`triangle_masks` of corner pixels ``vr, vc`` (K, 3), window coordinates."""
    k = vr.shape[0]
    out = np.zeros((k, w, w), dtype=np.bool_)
    for m in range(k):
        area = (vc[m, 1] - vc[m, 0]) * (vr[m, 2] - vr[m, 0]) - (vr[m, 1] - vr[m, 0]) * (
            vc[m, 2] - vc[m, 0]
        )
        sign = 1 if area >= 0 else -1
        for r in range(max(vr[m].min(), 0), min(vr[m].max() + 1, w)):
            for c in range(max(vc[m].min(), 0), min(vc[m].max() + 1, w)):
                ok = True
                for i in range(3):
                    j = (i + 1) % 3
                    e_r, e_c = vr[m, j] - vr[m, i], vc[m, j] - vc[m, i]
                    if sign * (e_c * (r - vr[m, i]) - e_r * (c - vc[m, i])) < 0:
                        ok = False
                out[m, r, c] = ok
        for i in range(3):  # each edge's 8-connected line
            j = (i + 1) % 3
            d_r, d_c = vr[m, j] - vr[m, i], vc[m, j] - vc[m, i]
            n = max(abs(d_r), abs(d_c), 1)
            for step in range(n + 1):
                r = int(np.rint(vr[m, i] + step * d_r / n))
                c = int(np.rint(vc[m, i] + step * d_c / n))
                if 0 <= r < w and 0 <= c < w:
                    out[m, r, c] = True
    return out


def _window_origin(centre_px: np.ndarray) -> np.ndarray:
    return np.asarray(centre_px, dtype=np.int64) - WINDOW


def triangle_pixels(centre: np.ndarray, heading: float) -> tuple[np.ndarray, np.ndarray]:
    """The image pixels (rows, cols) of the orientation triangle of a person at ``centre``
    (world, (2,)) facing ``heading`` (:func:`triangle_masks`)."""
    origin = _window_origin(np.array(world_to_pixel(np.asarray(centre))))
    mask = triangle_masks(np.asarray(centre, dtype=np.float64)[None], np.array([heading]), origin)
    r, c = np.nonzero(mask[0])
    r, c = r + origin[0], c + origin[1]
    keep = (r >= 0) & (r < SIZE) & (c >= 0) & (c < SIZE)
    return r[keep], c[keep]


def fit_person(
    centre_px: np.ndarray, tri_rows: np.ndarray, tri_cols: np.ndarray
) -> tuple[np.ndarray, float]:
    """The world centre (within the pixel ``centre_px``) and heading of a person whose
    redrawn triangle overlaps its triangle pixels ``tri_rows, tri_cols`` best (IoU within
    the image; ties averaged): :data:`SUBPIXEL` positions x :data:`HEADING_SEARCH` around
    the direction of the pixels' centroid, searched again around the best heading while it
    is at the end of the range (a triangle cut by the image's edge), at most 4 times."""
    corner = pixel_centres(centre_px[:1], centre_px[1:])[0] - 0.5 * RESOLUTION * np.array([1, -1])
    if len(tri_rows) == 0:
        return corner + 0.5 * RESOLUTION * np.array([1, -1]), 0.0
    u = np.array(SUBPIXEL) * RESOLUTION
    offsets = corner + np.stack(np.meshgrid(u, -u, indexing="ij"), -1).reshape(-1, 2)
    origin = _window_origin(centre_px)
    seen = np.zeros((2 * WINDOW + 1,) * 2, dtype=bool)
    seen[tri_rows - origin[0], tri_cols - origin[1]] = True
    g = np.arange(2 * WINDOW + 1)
    inside = ((g + origin[0] >= 0) & (g + origin[0] < SIZE))[:, None] & (
        (g + origin[1] >= 0) & (g + origin[1] < SIZE)
    )[None, :]
    start = math.atan2(centre_px[0] - tri_rows.mean(), tri_cols.mean() - centre_px[1])
    for _ in range(4):
        heads = start + np.radians(HEADING_SEARCH)
        centres = np.repeat(offsets, len(heads), axis=0)
        headings = np.tile(heads, len(offsets))
        masks = triangle_masks(centres, headings, origin) & inside
        inter = (masks & seen).sum(axis=(1, 2))
        iou = inter / np.maximum((masks | seen).sum(axis=(1, 2)), 1)
        best = iou >= iou.max() - 1e-12
        k = int(np.argmax(iou)) % len(heads)
        if 0 < k < len(heads) - 1:
            break
        start = float(heads[k])
    h = float(math.atan2(np.sin(headings[best]).mean(), np.cos(headings[best]).mean()))
    return centres[best].mean(axis=0), h


# ---------------------------------------------------------------------------------- scene
def obstacle_rectangles(mask: np.ndarray) -> np.ndarray:
    """(K, 4) world boxes ``x0, y0, x1, y1`` of the ``True`` pixels: each row's runs, a run
    merged with the same run of the rows below it, each box the rectangle of its pixels'
    centres grown by :data:`POINT_HALF_SIDE` (so it holds exactly those pixels' centres)."""
    boxes: list[list[int]] = []  # row0, row1 (inclusive), col0, col1 (inclusive)
    open_runs: dict[tuple[int, int], int] = {}  # (col0, col1) -> index in boxes, last row
    for r in range(mask.shape[0]):
        row = np.concatenate([[False], mask[r], [False]])
        edges = np.flatnonzero(row[1:] != row[:-1])
        runs = [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]
        still: dict[tuple[int, int], int] = {}
        for run in runs:
            k = open_runs.get(run)
            if k is not None and boxes[k][1] == r - 1:
                boxes[k][1] = r
            else:
                boxes.append([r, r, run[0], run[1]])
                k = len(boxes) - 1
            still[run] = k
        open_runs = still
    b = np.array(boxes, dtype=np.float64).reshape(-1, 4)
    low = pixel_centres(b[:, 1], b[:, 2]) - POINT_HALF_SIDE  # bottom-left: last row, first col
    high = pixel_centres(b[:, 0], b[:, 3]) + POINT_HALF_SIDE
    return np.concatenate([low, high], axis=1).reshape(-1, 4)


def goal_pixel(image: np.ndarray) -> tuple[int, int]:
    """The (row, col) of the goal disc's centre in a grey input image (the disc of radius
    ``GOAL_RADIUS_PX`` that best covers its grey-63 pixels); ``ValueError`` when it shows
    none."""
    return _goal_pixel(classify(image))


def _goal_pixel(cls: np.ndarray) -> tuple[int, int]:
    goals = [b for b in components(cls == GOAL) if len(b[0]) >= MIN_BLOB]
    if not goals:
        raise ValueError("the image shows no goal disc (grey level 63)")
    rows, cols = max(goals, key=lambda b: len(b[0]))
    r, c = fit_disc(np.where(cls == GOAL, 1, -1), rows, cols, GOAL_RADIUS_PX)
    return int(r), int(c)


def parse_image(image: np.ndarray) -> UpoScene:
    """The scene of an input image (module docstring); ``ValueError`` when it has no goal."""
    if np.shape(image) != (SIZE, SIZE):
        raise ValueError(f"a UPO image is {SIZE} x {SIZE}, got shape {np.shape(image)}")
    cls = classify(image)
    goal_row, goal_col = _goal_pixel(cls)
    people, headings = [], []
    person = (cls == PERSON) | (cls == TRIANGLE)
    weights = np.where(person, 1, np.where(cls == GOAL, 0, -1))
    for rows, cols in components(person):
        if len(rows) < MIN_BLOB:
            continue
        centre_px = fit_disc(weights, rows, cols, PERSON_RADIUS_PX)
        tri = cls[rows, cols] == TRIANGLE
        centre, heading = fit_person(centre_px, rows[tri], cols[tri])
        people.append(centre)
        headings.append(heading)
    return UpoScene(
        goal=pixel_centres(np.array([goal_row]), np.array([goal_col]))[0],
        people=np.array(people, dtype=np.float64).reshape(-1, 2),
        headings=np.array(headings, dtype=np.float64),
        rectangles=obstacle_rectangles(cls == OBSTACLE),
    )


def convex_polygon_pixels(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The image pixels (rows, cols) whose centre lies in a convex counter-clockwise polygon
    (k, 2) (world; its boundary included)."""
    poly = np.asarray(polygon, dtype=np.float64)
    rows, cols = world_to_pixel(np.stack([poly.min(axis=0), poly.max(axis=0)]))
    r0, r1 = max(int(rows[1]), 0), min(int(rows[0]), SIZE - 1)  # rows grow as y falls
    c0, c1 = max(int(cols[0]), 0), min(int(cols[1]), SIZE - 1)
    grid = np.meshgrid(np.arange(r0, r1 + 1), np.arange(c0, c1 + 1), indexing="ij")
    rr, cc = grid[0].ravel(), grid[1].ravel()
    p = pixel_centres(rr, cc)
    edge = np.roll(poly, -1, axis=0) - poly
    rel = p[:, None, :] - poly[None]
    inside = (edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0] >= -1e-12).all(1)
    return rr[inside], cc[inside]


def draw_scene(
    goal: np.ndarray,
    people: np.ndarray,
    headings: np.ndarray,
    obstacles: tuple[np.ndarray, ...] = (),
) -> np.ndarray:
    """A (200, 200) class image redrawn from world geometry as the authors drew the inputs:
    obstacles (:func:`convex_polygon_pixels`), then each person's disc and triangle,
    then the goal disc. The inverse of :func:`parse_image`, for testing it."""
    out = np.full((SIZE, SIZE), FREE, dtype=np.int8)
    for poly in obstacles:
        out[convex_polygon_pixels(poly)] = OBSTACLE

    def disc(centre: np.ndarray, radius: int, value: int) -> None:
        r, c = world_to_pixel(centre)
        off = disc_offsets(radius) + np.array([r, c])
        ok = (off >= 0).all(axis=1) & (off < SIZE).all(axis=1)
        out[off[ok, 0], off[ok, 1]] = value

    for p, h in zip(np.reshape(people, (-1, 2)), headings, strict=True):
        disc(p, PERSON_RADIUS_PX, PERSON)
        out[triangle_pixels(p, float(h))] = TRIANGLE
    disc(np.asarray(goal), GOAL_RADIUS_PX, GOAL)
    return out


# ------------------------------------------------------------------------------ scenario
def scene_scenario(
    scene: UpoScene,
    params: HumanParams | None = None,
    seed: int = 0,
    options: Mapping[str, Any] | None = None,
) -> Scenario:
    """The :class:`Scenario` of a scene (module docstring): the robot (radius and speed from
    ``params``) at the origin, the people standing, facing their headings."""
    params = params or HumanParams()
    h = len(scene.people)
    ahead = HEADING_LEAD * np.stack([np.cos(scene.headings), np.sin(scene.headings)], axis=-1)
    half = CENTRE * RESOLUTION + MARGIN
    return Scenario(
        family="upo",
        seed=seed,
        bounds=np.array([-half, -half, half, half]),
        obstacles=scene.polygons(),
        robot_start=np.zeros(2),
        robot_goal=scene.goal,
        robot_radius=params.robot_radius,
        robot_speed=params.robot_speed,
        human_starts=scene.people,
        human_waypoints=(scene.people + ahead.reshape(h, 2))[:, None, :],
        human_radii=np.full(h, PERSON_RADIUS_PX * RESOLUTION),
        human_speeds=np.zeros(h),
        on_goal="stop",
        options=dict(options or {}),
    )


@functools.lru_cache(maxsize=1024)
def _scene_of(path: str) -> UpoScene:
    return parse_image(read_image(path))


def upo_scenario(path: str | Path, params: HumanParams | None = None) -> Scenario:
    """The scenario of the UPO input image at ``path`` (any 200 x 200 image of theirs); its
    options name the ``file`` and, for an image of a shipped set's ``input`` folder, the
    ``set``."""
    p = Path(path).resolve()
    options = {"file": p.name}
    if p.parent.name == "input" and p.parent.parent.name in SETS:
        options["set"] = p.parent.parent.name
    return scene_scenario(_scene_of(str(p)), params, options=options)


@functools.cache
def excluded_files() -> dict[str, str]:
    """The committed exclusions of the data rule (:mod:`crowdnav_env.scenarios.upo_labels`),
    ``{"<set>/<file>": reason}``, read from :data:`EXCLUDED_CSV`."""
    with open(EXCLUDED_CSV, newline="") as f:
        return {row["file"]: row["reason"] for row in csv.DictReader(f)}


def set_images(set_name: str, keep_excluded: bool = False) -> tuple[str, ...]:
    """The input file names of a set, sorted; without those the data rule excludes
    (:func:`excluded_files`) unless ``keep_excluded``."""
    if set_name not in SETS:
        raise ValueError(f"unknown UPO set {set_name!r}; valid: {list(SETS)}")
    names = sorted(p.name for p in (UPO_DIR / "scans" / set_name / "input").glob("*.jpg"))
    if keep_excluded:
        return tuple(names)
    out = excluded_files()
    return tuple(n for n in names if f"{set_name}/{n}" not in out)


def pool_images(pool: str) -> tuple[tuple[str, str], ...]:
    """(set, file) of the kept images of a set, or of sets joined by ``+``
    (``"human_set1+human_set2"``: the first set's images, then the second's)."""
    return tuple((s, n) for s in pool.split("+") for n in set_images(s))


def _check(options: Mapping[str, Any]) -> Iterator[str]:
    s, index = options["set"], options["index"]
    if not isinstance(s, str) or not s or any(p not in SETS for p in s.split("+")):
        yield f"set must be one of {list(SETS)} or several joined by '+', got {s!r}"
        return
    if index is None:
        return
    n = len(pool_images(s))
    if isinstance(index, bool) or not isinstance(index, int | np.integer) or not 0 <= index < n:
        yield f"index must be None or an int in [0, {n}) (the kept images of {s}), got {index!r}"


@register_scenario("upo", check=_check)
def upo(
    rng: np.random.Generator,
    seed: int,
    params: HumanParams,
    *,
    set: str = "rrt_test_500",
    index: int | None = None,
) -> Scenario:
    """A UPO scan: image ``index`` (None: ``seed`` modulo the count) of a set's kept images.

    The images are the set's input files in sorted name order without those the data rule
    excludes (:func:`set_images`); the scenario's options name the ``file``. The people, the
    goal and the obstacles come from the image (module docstring), so ``n_humans`` and the
    people's radius and speed are ignored; the robot's radius and speed are ``params``'.

    :param set: ``rrt_test_500`` (RRT* labels), ``human_set1``, ``human_set2`` or
        ``human_set3`` (labels a person drove), or several joined by ``+`` (their images in
        that order, :func:`pool_images`: a training pool of the UPO benchmark's folds; the
        options then name the image's own ``set`` and the ``pool``).
    :param index: the image, 0 <= index < the set's kept images; None picks it by seed.
    """
    images = pool_images(set)
    k = int(seed) % len(images) if index is None else int(index)
    own, name = images[k]
    path = UPO_DIR / "scans" / own / "input" / name
    options: dict[str, Any] = {"set": own, "index": index, "file": name, "image": k}
    if own != set:
        options["pool"] = set
    return scene_scenario(_scene_of(str(path)), params, seed, options)


def scenario_headings(scenario: Scenario) -> np.ndarray:
    """(H,) the people's headings at frame 0: towards their first waypoints (rad)."""
    ahead = np.asarray(scenario.human_waypoints)[:, 0] - np.asarray(scenario.human_starts)
    return np.arctan2(ahead[:, 1], ahead[:, 0])


#: The classes :func:`redraw_iou` compares: people are their discs and triangles together.
IOU_CLASSES = {"people": (PERSON, TRIANGLE), "goal": (GOAL,), "obstacles": (OBSTACLE,)}


def redraw_iou(image: np.ndarray) -> dict[str, float]:
    """Parse an input image, build its scenario, draw the scenario back (:func:`draw_scene`)
    and compare: the IoU of each of :data:`IOU_CLASSES`' pixels and of the ``triangles``
    alone (1 where neither image has the class)."""
    sc = scene_scenario(parse_image(image))
    drawn = draw_scene(sc.robot_goal, sc.human_starts, scenario_headings(sc), sc.obstacles)
    seen = classify(image)
    out = {}
    for name, classes in {**IOU_CLASSES, "triangles": (TRIANGLE,)}.items():
        a, b = np.isin(seen, classes), np.isin(drawn, classes)
        union = int((a | b).sum())
        out[name] = 1.0 if union == 0 else int((a & b).sum()) / union
    return out
