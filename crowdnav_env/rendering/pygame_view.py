"""A pygame view of one scenario: a live window (``"human"``) or RGB frames (``"rgb_array"``).

pygame is an optional dependency (``pip install "crowdnav-seqgail[render]"``); it is imported
only when a :class:`PygameView` is created, never when this module is imported.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from crowdnav_env.scenarios.base import Scenario

RENDER_MODES = ("human", "rgb_array")

BACKGROUND = (255, 255, 255)
BOUNDS = (40, 40, 40)
OBSTACLE = (150, 150, 150)
OBSTACLE_EDGE = (95, 95, 95)
WALKING = (66, 133, 244)
STANDING = (245, 160, 40)
HUMAN_EDGE = (25, 45, 90)
HEADING = (20, 20, 20)
ROBOT = (214, 39, 40)
ROBOT_EDGE = (110, 10, 10)
PATH = (214, 39, 40)
START = (120, 120, 120)
GOAL = (255, 200, 0)
GOAL_EDGE = (150, 90, 0)
TEXT = (20, 20, 20)


def _import_pygame() -> Any:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as e:
        raise DependencyNotInstalled(
            'pygame is not installed, run `pip install "crowdnav-seqgail[render]"`'
        ) from e
    return pygame


def star_polygon(center: np.ndarray, outer: float, inner: float, points: int = 5) -> np.ndarray:
    """(2 * points, 2) corners of a star centred on ``center`` with one tip pointing up (+y)."""
    ang = np.pi / 2 + np.arange(2 * points) * np.pi / points
    rad = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return np.asarray(center, dtype=float) + rad[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)


class PygameView:
    """Draws frames of one :class:`Scenario` with pygame.

    The static layer (arena bounds, obstacles, robot start and goal) is drawn once; each
    :meth:`draw` adds the people, the robot, its path so far and the elapsed time. The world
    is fitted into the square window with a margin, keeping the aspect ratio, y pointing up.

    :param scenario: the world to show.
    :param render_mode: ``"rgb_array"`` (off-screen; :meth:`draw` returns an image) or
        ``"human"`` (a window; :meth:`draw` returns ``None``).
    :param window_size: side of the square image / window, px.
    :param fps: frame rate the ``"human"`` window is throttled to.
    """

    def __init__(
        self, scenario: Scenario, render_mode: str, window_size: int = 600, fps: int = 4
    ) -> None:
        if render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be one of {RENDER_MODES}, got {render_mode!r}")
        self.pygame = _import_pygame()
        self.scenario = scenario
        self.render_mode = render_mode
        self.window_size = int(window_size)
        self.fps = int(fps)

        size = self.window_size
        self.window: Any = None
        self.clock: Any = None
        if render_mode == "human":
            pygame = self.pygame
            pygame.display.init()
            self.window = pygame.display.set_mode((size, size))
            self.clock = pygame.time.Clock()
        self.canvas = self.pygame.Surface((size, size))
        self.margin = max(8, round(0.06 * size))
        self.font = self._make_font(max(12, round(0.8 * self.margin)))
        self.set_scenario(scenario)

    def set_scenario(self, scenario: Scenario) -> None:
        """Show another scenario in the same window (a new episode)."""
        self.scenario = scenario
        xmin, ymin, xmax, ymax = (float(v) for v in scenario.bounds)
        span = max(xmax - xmin, ymax - ymin, 1e-9)
        self.scale = (self.window_size - 2 * self.margin) / span  # px per metre
        self._center_world = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
        if self.window is not None:
            self.pygame.display.set_caption(f"CrowdNav - {scenario.family} (seed {scenario.seed})")
        self._background = self._draw_static()

    # ------------------------------------------------------------------------- helpers
    def to_pixels(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 2) in metres -> pixel coordinates (..., 2) as ints (y down)."""
        rel = (np.asarray(points, dtype=float) - self._center_world) * self.scale
        half = self.window_size / 2
        px = np.stack([half + rel[..., 0], half - rel[..., 1]], axis=-1)
        return np.rint(px).astype(np.int64)

    def _px_len(self, metres: float | np.ndarray) -> np.ndarray:
        return np.maximum(1, np.rint(np.asarray(metres, dtype=float) * self.scale)).astype(int)

    def _make_font(self, size: int) -> Any:
        try:
            self.pygame.font.init()
            return self.pygame.font.Font(None, size)
        except Exception:  # no font module / no default font: draw without text
            return None

    def _draw_static(self) -> Any:
        pygame, sc = self.pygame, self.scenario
        surf = pygame.Surface((self.window_size, self.window_size))
        surf.fill(BACKGROUND)
        for poly in sc.obstacles:
            pts = self.to_pixels(poly).tolist()
            pygame.draw.polygon(surf, OBSTACLE, pts)
            pygame.draw.polygon(surf, OBSTACLE_EDGE, pts, width=1)
        xmin, ymin, xmax, ymax = sc.bounds
        (left, top), (right, bottom) = self.to_pixels(np.array([[xmin, ymax], [xmax, ymin]]))
        pygame.draw.rect(surf, BOUNDS, (left, top, right - left + 1, bottom - top + 1), width=2)

        r = float(sc.robot_radius)
        start = self.to_pixels(sc.robot_start).tolist()
        pygame.draw.circle(surf, START, start, int(self._px_len(r)), width=2)
        star = self.to_pixels(star_polygon(sc.robot_goal, 1.6 * max(r, 0.2), 0.7 * max(r, 0.2)))
        pygame.draw.polygon(surf, GOAL, star.tolist())
        pygame.draw.polygon(surf, GOAL_EDGE, star.tolist(), width=2)
        return surf

    # ------------------------------------------------------------------------- drawing
    def draw(
        self,
        human_positions: np.ndarray,
        human_headings: np.ndarray,
        human_radii: np.ndarray,
        robot_position: np.ndarray,
        robot_path: np.ndarray,
        time_s: float,
    ) -> np.ndarray | None:
        """Draw one frame.

        :param human_positions: (H, 2) people's positions, m.
        :param human_headings: (H,) walking directions, rad.
        :param human_radii: (H,) people's radii, m.
        :param robot_position: (2,) robot position, m.
        :param robot_path: (T, 2) robot positions so far (a polyline), m.
        :param time_s: elapsed time shown in the corner, s.
        :return: a (window_size, window_size, 3) uint8 image for ``"rgb_array"``, else ``None``.
        """
        pygame, canvas = self.pygame, self.canvas
        canvas.blit(self._background, (0, 0))

        path = self.to_pixels(np.asarray(robot_path, dtype=float).reshape(-1, 2))
        if len(path) >= 2:
            pygame.draw.lines(canvas, PATH, False, path.tolist(), width=3)

        pos = np.asarray(human_positions, dtype=float).reshape(-1, 2)
        n = len(pos)
        if n:
            heads = np.asarray(human_headings, dtype=float).reshape(n)
            radii = np.broadcast_to(np.asarray(human_radii, dtype=float), (n,))
            centers = self.to_pixels(pos)
            r_px = self._px_len(radii)
            tips = centers + np.rint(
                r_px[:, None] * np.stack([np.cos(heads), -np.sin(heads)], axis=1)
            ).astype(np.int64)
            speeds = np.asarray(self.scenario.human_speeds)
            standing = speeds <= 0 if speeds.shape == (n,) else np.zeros(n, dtype=bool)
            for c, r, tip, still in zip(
                centers.tolist(), r_px.tolist(), tips.tolist(), standing, strict=True
            ):
                pygame.draw.circle(canvas, STANDING if still else WALKING, c, r)
                pygame.draw.circle(canvas, HUMAN_EDGE, c, r, width=1)
                pygame.draw.line(canvas, HEADING, c, tip, width=2)

        robot = self.to_pixels(np.asarray(robot_position, dtype=float).reshape(2)).tolist()
        r_robot = int(self._px_len(self.scenario.robot_radius))
        pygame.draw.circle(canvas, ROBOT, robot, r_robot)
        pygame.draw.circle(canvas, ROBOT_EDGE, robot, r_robot, width=2)

        if self.font is not None:
            try:
                text = self.font.render(f"t = {time_s:.2f} s", True, TEXT)
                canvas.blit(text, (self.margin, max(2, (self.margin - text.get_height()) // 2)))
            except pygame.error:  # font module shut down elsewhere
                self.font = None

        if self.render_mode == "human":
            self.window.blit(canvas, (0, 0))
            pygame.event.pump()
            pygame.display.update()
            self.clock.tick(self.fps)
            return None
        return np.transpose(np.array(pygame.surfarray.pixels3d(canvas)), axes=(1, 0, 2))

    def close(self) -> None:
        """Close the window (``"human"``); safe to call more than once."""
        if self.window is not None:
            self.pygame.display.quit()
            self.window = None
            self.clock = None
