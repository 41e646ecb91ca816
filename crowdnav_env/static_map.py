"""Static geometry of an arena: convex obstacle polygons inside an axis-aligned box."""

from __future__ import annotations

from functools import cached_property

import numpy as np

from crowdnav_env import geometry_kernels


class StaticMap:
    """Obstacle polygons plus the arena box, with vectorised clearance queries.

    :param obstacles: polygons, each a (k >= 3, 2) corner array.
    :param bounds: (xmin, ymin, xmax, ymax) of the region a disc centre may occupy.
    """

    def __init__(self, obstacles: tuple[np.ndarray, ...], bounds: np.ndarray) -> None:
        self.obstacles = obstacles
        self.bounds = np.asarray(bounds, dtype=np.float64)
        corners = np.concatenate(obstacles, axis=0) if obstacles else np.zeros((0, 2))
        sizes = np.array([len(p) for p in obstacles], dtype=np.int64)
        # geometry.polygon_edges' edges, the polygons' first edges and every static segment
        # (obstacle edges, then the four sides of the box) in one compiled call
        arrays = geometry_kernels.map_segments(
            np.ascontiguousarray(corners, dtype=np.float64), sizes, self.bounds
        )
        self.edge_a, self.edge_b, self.edge_ids, self._poly_start, self.seg_a, self.seg_b = arrays
        self._grids: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        #: The arguments of the compiled blocked-point test: (bounds, edge_a, edge_b,
        #: poly_start), polygon ``k`` owning edges ``poly_start[k]:poly_start[k + 1]``.
        self.blocked_args = (self.bounds, self.edge_a, self.edge_b, self._poly_start)

    def blocked(self, points: np.ndarray) -> np.ndarray:
        """Whether points (..., 2) lie inside an obstacle or outside the box."""
        pts = np.asarray(points, dtype=np.float64)
        flat = np.ascontiguousarray(pts.reshape(-1, 2))
        out = geometry_kernels.points_blocked(flat, *self.blocked_args)
        return out.reshape(pts.shape[:-1])

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Distance from points (..., 2) to the nearest static segment; 0 where blocked."""
        pts = np.asarray(points, dtype=np.float64)
        flat = np.ascontiguousarray(pts.reshape(-1, 2))
        d = geometry_kernels.static_clearance(flat, *self.blocked_args, self.seg_a, self.seg_b)
        return d.reshape(pts.shape[:-1])

    def segment_clearance(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """Clearance of segments ``p0``-``p1`` (..., 2) from every static segment: (...)."""
        q0, q1 = np.broadcast_arrays(
            np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
        )
        shape = q0.shape[:-1]
        d = geometry_kernels.segment_clearance(
            np.ascontiguousarray(q0.reshape(-1, 2)),
            np.ascontiguousarray(q1.reshape(-1, 2)),
            self.seg_a,
            self.seg_b,
        )
        return d.reshape(shape)

    def free_grid(
        self, inflate: float, resolution: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cells whose centre a disc of radius ``inflate`` may occupy: (free (ny, nx), xs, ys)."""
        x0, y0, x1, y1 = (float(v) for v in self.bounds)
        xs = geometry_kernels.cell_centres(x0, x1, float(resolution))
        ys = geometry_kernels.cell_centres(y0, y1, float(resolution))
        if not inflate > 0:  # blocked cells (clearance 0) count as free
            pts = np.stack(np.meshgrid(xs, ys), axis=-1)
            return self.clearance(pts) >= inflate, xs, ys
        free = geometry_kernels.free_cells(
            xs,
            ys,
            float(inflate),
            *self.blocked_args,
            self.seg_a,
            self.seg_b,
        )
        return free, xs, ys

    def clearance_grid(self, resolution: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
        """Clearance sampled on grid nodes ``origin + (j, i) * resolution`` covering the box:
        (grid (ny, nx), origin (2,)). Cached per resolution; 1-Lipschitz, so bilinear
        interpolation errs by at most ``resolution / 2``."""
        key = float(resolution)
        if key not in self._grids:
            x0, y0, x1, y1 = (float(v) for v in self.bounds)
            nx = int(np.ceil((x1 - x0) / key)) + 1
            ny = int(np.ceil((y1 - y0) / key)) + 1
            pts = np.stack(np.meshgrid(x0 + np.arange(nx) * key, y0 + np.arange(ny) * key), -1)
            self._grids[key] = (self.clearance(pts), np.array([x0, y0]))
        return self._grids[key]

    @cached_property
    def occupancy(self) -> tuple[np.ndarray, float, np.ndarray]:
        """A 0.05 m raster of :meth:`blocked` for fast image look-ups: (grid, res, origin)."""
        res = 0.05
        x0, y0, x1, y1 = (float(v) for v in self.bounds)
        xs = x0 + (np.arange(int(np.ceil((x1 - x0) / res))) + 0.5) * res
        ys = y0 + (np.arange(int(np.ceil((y1 - y0) / res))) + 0.5) * res
        return self.blocked(np.stack(np.meshgrid(xs, ys), axis=-1)), res, np.array([x0, y0])
