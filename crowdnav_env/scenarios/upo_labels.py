"""The UPO labels as paths, the data rule that excludes images, and the RRT* inputs' scans.

**Label polylines.** A label's path pixels are those of grey level >= :data:`PATH_THRESHOLD`
(the labels hold only 0-9 and 247-255). :func:`pixel_path` is the shortest 8-connected path
(steps 1 and sqrt 2) through them from the path pixel nearest the robot's pixel (100, 100)
to the path pixel nearest the goal's; :func:`label_polyline` turns it into world points
(pixel centres) simplified by Douglas-Peucker within :data:`SIMPLIFY` m.

**The data rule** (:func:`exclusion_reasons`) excludes an image whose label

- ``no-path``: has fewer than :data:`MIN_PATH_PIXELS` path pixels;
- ``leaves-image``: has a path pixel on the image's border farther than :data:`LEAVE_PX`
  from the goal's centre (the authors drew a path segment only when it ended inside the
  image, so a path that went out and came back shows on the border away from the goal);
- ``disconnected``: does not start within :data:`START_PX` of the robot's pixel, or its
  path pixels connected to that start come no nearer the goal's centre than
  :data:`CONNECT_PX`;

and ``duplicate-of:<set>/<file>``: an input whose class map (``upo.classify``) equals that
of an earlier input, sets in ``upo.SETS`` order and files in name order (the first copy is
kept). The committed list is ``crowdnav_env/data/upo_derived/excluded.csv``
(``upo.excluded_files`` reads it, ``scripts/make_upo_tables.py`` writes it and
``tests/env/test_upo_scenes.py`` checks that the rule finds exactly it).

**Scans** (:func:`scan_groups`): two RRT* inputs show the same laser scan when their class
maps agree on every pixel outside both goal discs (grown by 1 px); the groups are the
connected components of that relation, numbered in file order
(``crowdnav_env/data/upo_derived/scans.csv``, :func:`read_scans`).
"""

from __future__ import annotations

import csv
import functools
import heapq
import math
from pathlib import Path
from typing import Any

import numpy as np

from crowdnav_env.scenarios import upo
from crowdnav_env.scenarios.upo import DERIVED_DIR, EXCLUDED_CSV

SCANS_CSV = DERIVED_DIR / "scans.csv"
PATH_THRESHOLD = 128
MIN_PATH_PIXELS = 3
LEAVE_PX = 12.0
START_PX = 3.0
CONNECT_PX = 6.0
SIMPLIFY = 0.025  # m, half a pixel
_ROBOT_PX = (upo.CENTRE, upo.CENTRE)


def image_path(set_name: str, file: str, kind: str = "input") -> Path:
    """The path of an image of a set (``kind`` ``"input"`` or ``"labels"``)."""
    if set_name not in upo.SETS:
        raise ValueError(f"unknown UPO set {set_name!r}; valid: {list(upo.SETS)}")
    return upo.UPO_DIR / "scans" / set_name / kind / file


def path_mask(label: np.ndarray) -> np.ndarray:
    """(200, 200) bool: the path pixels of a label image."""
    return np.asarray(label) >= PATH_THRESHOLD


def _start_and_component(mask: np.ndarray) -> tuple[tuple[int, int], np.ndarray] | None:
    """The path pixel nearest the robot's and the (N, 2) pixels of its component."""
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return None
    k = int(np.argmin(np.hypot(rows - _ROBOT_PX[0], cols - _ROBOT_PX[1])))
    start = (int(rows[k]), int(cols[k]))
    for r, c in upo.components(mask):
        if np.any((r == start[0]) & (c == start[1])):
            return start, np.stack([r, c], axis=1)
    raise AssertionError("the start pixel lies in no component")  # pragma: no cover


def label_problems(mask: np.ndarray, goal_px: tuple[int, int]) -> list[str]:
    """The data rule's reasons against a label's path pixels ``mask`` (module docstring)."""
    if mask.sum() < MIN_PATH_PIXELS:
        return ["no-path"]
    out = []
    rows, cols = np.nonzero(mask)
    edge = (rows == 0) | (rows == upo.SIZE - 1) | (cols == 0) | (cols == upo.SIZE - 1)
    if np.any(np.hypot(rows[edge] - goal_px[0], cols[edge] - goal_px[1]) > LEAVE_PX):
        out.append("leaves-image")
    found = _start_and_component(mask)
    assert found is not None
    start, comp = found
    far_start = math.dist(start, _ROBOT_PX) > START_PX
    near_goal = np.hypot(comp[:, 0] - goal_px[0], comp[:, 1] - goal_px[1]).min()
    if far_start or near_goal > CONNECT_PX:
        out.append("disconnected")
    return out


def pixel_path(mask: np.ndarray, goal_px: tuple[int, int]) -> np.ndarray:
    """(N, 2) (row, col): the shortest 8-connected path through the path pixels from the one
    nearest the robot's pixel to the one (of its component) nearest the goal's centre."""
    found = _start_and_component(mask)
    if found is None:
        raise ValueError("the label has no path pixels")
    start, comp = found
    k = int(np.argmin(np.hypot(comp[:, 0] - goal_px[0], comp[:, 1] - goal_px[1])))
    end = (int(comp[k, 0]), int(comp[k, 1]))
    pixels = {(int(r), int(c)) for r, c in comp}
    dist, prev = {start: 0.0}, {}
    heap = [(0.0, start)]
    while heap:
        d, p = heapq.heappop(heap)
        if p == end:
            break
        if d > dist[p]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                q = (p[0] + dr, p[1] + dc)
                if q == p or q not in pixels:
                    continue
                nd = d + (math.sqrt(2.0) if dr and dc else 1.0)
                if nd < dist.get(q, math.inf):
                    dist[q], prev[q] = nd, p
                    heapq.heappush(heap, (nd, q))
    out = [end]
    while out[-1] != start:
        out.append(prev[out[-1]])
    return np.array(out[::-1], dtype=np.int64)


def douglas_peucker(points: np.ndarray, tolerance: float) -> np.ndarray:
    """The polyline ``points`` (N, 2) simplified: the Douglas-Peucker subset of its points
    (ends kept) within ``tolerance`` of it."""
    pts = np.asarray(points, dtype=np.float64)
    keep = np.zeros(len(pts), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(pts) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, e = pts[i], pts[j] - pts[i]
        rel = pts[i + 1 : j] - a
        n = float(np.hypot(*e))
        d = np.abs(e[0] * rel[:, 1] - e[1] * rel[:, 0]) / n if n > 0 else np.hypot(*rel.T)
        k = int(np.argmax(d))
        if d[k] > tolerance:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return pts[keep]


@functools.lru_cache(maxsize=1024)
def label_polyline(set_name: str, file: str) -> np.ndarray:
    """(N, 2) world polyline of a label (module docstring; read-only, cached)."""
    goal = upo.goal_pixel(upo.read_image(image_path(set_name, file)))
    px = pixel_path(path_mask(upo.read_image(image_path(set_name, file, "labels"))), goal)
    line = douglas_peucker(upo.pixel_centres(px[:, 0], px[:, 1]), SIMPLIFY)
    line.setflags(write=False)
    return line


# ------------------------------------------------------------------------------ the rule
def exclusion_reasons() -> dict[str, str]:
    """The data rule applied to every image: ``{"<set>/<file>": "reason; reason"}`` of the
    excluded ones (module docstring), in set and file order."""
    out: dict[str, str] = {}
    first: dict[bytes, str] = {}
    for s in upo.SETS:
        for name in upo.set_images(s, keep_excluded=True):
            image = upo.read_image(image_path(s, name))
            mask = path_mask(upo.read_image(image_path(s, name, "labels")))
            reasons = label_problems(mask, upo.goal_pixel(image))
            key = upo.classify(image).tobytes()
            if key in first:
                reasons.append(f"duplicate-of:{first[key]}")
            else:
                first[key] = f"{s}/{name}"
            if reasons:
                out[f"{s}/{name}"] = "; ".join(reasons)
    return out


def write_excluded(path: Path = EXCLUDED_CSV) -> dict[str, str]:
    """Write the rule's exclusions to ``path`` (columns ``file``, ``reason``)."""
    reasons = exclusion_reasons()
    _write_table(path, ("file", "reason"), reasons)
    return reasons


def _write_table(path: Path, header: tuple[str, str], rows: dict[str, Any]) -> None:
    """A two-column csv of ``rows`` (key, value) under ``header``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows.items())


# --------------------------------------------------------------------------------- scans
def _scan_planes(cls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(packed person, triangle and obstacle bit planes, packed goal disc grown by 1 px)."""
    goal = np.pad(cls == upo.GOAL, 1)
    grown = np.zeros_like(goal)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            grown |= np.roll(np.roll(goal, dr, axis=0), dc, axis=1)
    planes = np.stack([cls == k for k in (upo.PERSON, upo.TRIANGLE, upo.OBSTACLE)])
    return np.packbits(planes), np.tile(np.packbits(grown[1:-1, 1:-1]), 3)


def scan_groups(set_name: str = "rrt_test_500") -> dict[str, int]:
    """``{file: scan}``: the inputs of a set grouped by laser scan (module docstring)."""
    names = upo.set_images(set_name, keep_excluded=True)
    packed = [_scan_planes(upo.classify(upo.read_image(image_path(set_name, n)))) for n in names]
    planes = np.stack([p for p, _ in packed])
    goals = np.stack([g for _, g in packed])
    scan = -np.ones(len(names), dtype=np.int64)
    for i in range(len(names)):
        if scan[i] >= 0:
            continue
        scan[i] = scan.max() + 1
        todo = [i]
        while todo:
            k = todo.pop()
            rest = np.flatnonzero(scan < 0)
            differ = (planes[rest] ^ planes[k]) & ~(goals[rest] | goals[k])
            new = rest[~differ.any(axis=1)]
            scan[new] = scan[i]
            todo += new.tolist()
    return dict(zip(names, scan.tolist(), strict=True))


def write_scans(path: Path = SCANS_CSV) -> dict[str, int]:
    """Write the RRT* inputs' scans to ``path`` (columns ``file``, ``scan``)."""
    groups = scan_groups()
    _write_table(path, ("file", "scan"), groups)
    return groups


@functools.cache
def read_scans() -> dict[str, int]:
    """The committed scans of the RRT* inputs: ``{file: scan}``."""
    with open(SCANS_CSV, newline="") as f:
        return {row["file"]: int(row["scan"]) for row in csv.DictReader(f)}
