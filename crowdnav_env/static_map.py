"""Static geometry of an arena: convex obstacle polygons inside an axis-aligned box."""

from __future__ import annotations

from functools import cached_property

import numpy as np

from crowdnav_env import geometry


class StaticMap:
    """Obstacle polygons plus the arena box, with vectorised clearance queries.

    :param obstacles: polygons, each a (k >= 3, 2) corner array.
    :param bounds: (xmin, ymin, xmax, ymax) of the region a disc centre may occupy.
    """

    def __init__(self, obstacles: tuple[np.ndarray, ...], bounds: np.ndarray) -> None:
        self.obstacles = obstacles
        self.bounds = np.asarray(bounds, dtype=np.float64)
        self.edge_a, self.edge_b, self.edge_ids = geometry.polygon_edges(obstacles)
        x0, y0, x1, y1 = self.bounds
        box = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        #: Every static segment: obstacle edges then the four sides of the box.
        self.seg_a = np.concatenate([self.edge_a, box])
        self.seg_b = np.concatenate([self.edge_b, np.roll(box, -1, axis=0)])

    def blocked(self, points: np.ndarray) -> np.ndarray:
        """Whether points (..., 2) lie inside an obstacle or outside the box."""
        x0, y0, x1, y1 = self.bounds
        px, py = points[..., 0], points[..., 1]
        out = (px < x0) | (px > x1) | (py < y0) | (py > y1)
        if self.obstacles:
            inside = geometry.points_in_polygons(
                points, self.edge_a, self.edge_b, self.edge_ids, len(self.obstacles)
            )
            out = out | inside.any(axis=-1)
        return out

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Distance from points (..., 2) to the nearest static segment; 0 where blocked."""
        d = geometry.point_segment_distance(points, self.seg_a, self.seg_b).min(axis=-1)
        return np.where(self.blocked(points), 0.0, d)

    def segment_clearance(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """Clearance of segments ``p0``-``p1`` (..., 2) from every static segment: (...)."""
        return geometry.segment_segment_distance(p0, p1, self.seg_a, self.seg_b).min(axis=-1)

    def free_grid(self, inflate: float, resolution: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cells whose centre a disc of radius ``inflate`` may occupy: (free (ny, nx), xs, ys)."""
        x0, y0, x1, y1 = (float(v) for v in self.bounds)
        nx = max(int((x1 - x0) / resolution), 1)
        ny = max(int((y1 - y0) / resolution), 1)
        xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
        ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
        pts = np.stack(np.meshgrid(xs, ys), axis=-1)
        return self.clearance(pts) >= inflate, xs, ys

    @cached_property
    def occupancy(self) -> tuple[np.ndarray, float, np.ndarray]:
        """A 0.05 m raster of :meth:`blocked` for fast image look-ups: (grid, res, origin)."""
        res = 0.05
        x0, y0, x1, y1 = (float(v) for v in self.bounds)
        xs = x0 + (np.arange(int(np.ceil((x1 - x0) / res))) + 0.5) * res
        ys = y0 + (np.arange(int(np.ceil((y1 - y0) / res))) + 0.5) * res
        return self.blocked(np.stack(np.meshgrid(xs, ys), axis=-1)), res, np.array([x0, y0])
