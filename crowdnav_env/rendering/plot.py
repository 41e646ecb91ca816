"""Static matplotlib figures of an episode: the world, people's tracks, robot and demo paths.

Only the object-oriented matplotlib API is used (no ``pyplot``), so plotting changes no
global state and needs no display.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon, Rectangle

from crowdnav_env.scenarios.base import Scenario

ROBOT_COLOR = "tab:red"
DEMO_COLOR = "tab:green"
WALKING_COLOR = "tab:blue"
STANDING_COLOR = "tab:orange"
OBSTACLE_COLOR = "0.6"


def plot_episode(
    scenario: Scenario,
    robot_path: np.ndarray,
    human_positions: np.ndarray | None = None,
    demo_path: np.ndarray | None = None,
    ax: Axes | None = None,
    title: str | None = None,
    path_label: str = "robot",
    demo_label: str = "demonstration",
) -> Axes:
    """Draw one episode on ``ax`` (a new standalone :class:`Figure`'s axes when ``None``).

    :param scenario: the world (bounds, obstacles, start, goal, people's radii and speeds).
    :param robot_path: (T, 2) robot positions, m.
    :param human_positions: (T', H, 2) people's positions per frame, or ``None``.
    :param demo_path: (T'', 2) demonstration path drawn dashed for comparison, or ``None``.
    :param ax: axes to draw on.
    :param title: axes title.
    :param path_label: legend label of ``robot_path``.
    :param demo_label: legend label of ``demo_path``.
    :return: the axes.
    """
    if ax is None:
        ax = Figure(figsize=_default_figsize(scenario)).add_subplot()
    _draw_world(ax, scenario)
    handles: list[Any] = []
    if human_positions is not None:
        handles += _plot_people(ax, scenario, np.asarray(human_positions, dtype=float))
    handles += _draw_paths(ax, scenario, robot_path, demo_path, path_label, demo_label)
    handles += _draw_start_and_goal(ax, scenario)
    _frame(ax, scenario, title, handles)
    return ax


def _draw_world(ax: Axes, scenario: Scenario) -> None:
    """The obstacles and the scenario's bounds."""
    xmin, ymin, xmax, ymax = (float(v) for v in scenario.bounds)
    for poly in scenario.obstacles:
        ax.add_patch(Polygon(poly, closed=True, fc=OBSTACLE_COLOR, ec="0.35", lw=0.8, zorder=1))
    ax.add_patch(
        Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, ec="0.15", lw=1.5, zorder=1)
    )


def _draw_paths(
    ax: Axes,
    scenario: Scenario,
    robot_path: np.ndarray,
    demo_path: np.ndarray | None,
    path_label: str,
    demo_label: str,
) -> list[Any]:
    """The demonstration (dashed, when given) and the robot's path with the robot's disc at
    its end; returns their legend handles."""
    handles: list[Any] = []
    if demo_path is not None:
        demo = np.asarray(demo_path, dtype=float).reshape(-1, 2)
        (line,) = ax.plot(
            demo[:, 0], demo[:, 1], "--", color=DEMO_COLOR, lw=1.8, zorder=4, label=demo_label
        )
        handles.append(line)

    path = np.asarray(robot_path, dtype=float).reshape(-1, 2)
    (line,) = ax.plot(
        path[:, 0], path[:, 1], "-o", color=ROBOT_COLOR, lw=1.8, ms=3, zorder=5, label=path_label
    )
    handles.append(line)
    if len(path):
        ax.add_patch(
            Circle(
                path[-1], scenario.robot_radius, fc=ROBOT_COLOR, ec="darkred", alpha=0.5, zorder=5
            )
        )
    return handles


def _draw_start_and_goal(ax: Axes, scenario: Scenario) -> list[Any]:
    """The robot's start (a square) and goal (a star); returns their legend handles."""
    start_x, start_y = scenario.robot_start
    goal_x, goal_y = scenario.robot_goal
    return [
        ax.scatter(start_x, start_y, marker="s", s=60, c="k", zorder=6, label="start"),
        ax.scatter(
            goal_x,
            goal_y,
            marker="*",
            s=220,
            c="gold",
            ec="k",
            lw=0.8,
            zorder=6,
            label="goal",
        ),
    ]


def _frame(ax: Axes, scenario: Scenario, title: str | None, handles: list[Any]) -> None:
    """Limits (the bounds with a margin), equal aspect, axis labels, title and the legend of
    ``handles`` outside the axes."""
    xmin, ymin, xmax, ymax = (float(v) for v in scenario.bounds)
    pad = 0.03 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title is not None:
        ax.set_title(title)
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize="small",
        frameon=False,
        borderaxespad=0.0,
    )


def _plot_people(ax: Axes, scenario: Scenario, positions: np.ndarray) -> list[Any]:
    """People's tracks (faded lines), start markers and discs at the last frame."""
    if positions.ndim != 3 or positions.shape[-1] != 2:
        raise ValueError(f"human_positions must be (T, H, 2), got shape {positions.shape}")
    n = positions.shape[1]
    if n == 0 or positions.shape[0] == 0:
        return []
    speeds = np.asarray(scenario.human_speeds)
    standing = speeds <= 0 if speeds.shape == (n,) else np.zeros(n, dtype=bool)
    colors = np.where(standing, STANDING_COLOR, WALKING_COLOR)
    radii = np.asarray(scenario.human_radii, dtype=float)
    if radii.shape != (n,):
        radii = np.full(n, 0.3)

    tracks = positions.transpose(1, 0, 2)  # (H, T, 2)
    ax.add_collection(
        LineCollection(list(tracks), colors=colors, linewidths=0.9, alpha=0.35, zorder=2)
    )
    ax.scatter(
        tracks[:, 0, 0], tracks[:, 0, 1], s=10, c=colors, marker="o", alpha=0.6, lw=0, zorder=2
    )
    ax.add_collection(
        EllipseCollection(
            2 * radii,
            2 * radii,
            np.zeros(n),
            units="xy",
            offsets=tracks[:, -1],
            offset_transform=ax.transData,
            facecolors=colors,
            edgecolors="k",
            linewidths=0.6,
            alpha=0.6,
            zorder=3,
        )
    )

    handles = []
    for still, label, color in (
        (False, "people", WALKING_COLOR),
        (True, "standing people", STANDING_COLOR),
    ):
        if np.any(standing == still):
            handles.append(
                Line2D(
                    [],
                    [],
                    color=color,
                    lw=1,
                    alpha=0.6,
                    marker="o",
                    ms=8,
                    mec="k",
                    mew=0.6,
                    label=label,
                )
            )
    return handles


def _default_figsize(scenario: Scenario) -> tuple[float, float]:
    xmin, ymin, xmax, ymax = (float(v) for v in scenario.bounds)
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    return 7.5, float(np.clip(5.5 * aspect, 2.5, 8.0)) + 0.8


def save_episode_figure(
    path: str | os.PathLike[str],
    *args: Any,
    dpi: int = 120,
    figsize: tuple[float, float] | None = None,
    **kwargs: Any,
) -> Path:
    """Plot an episode with :func:`plot_episode` (``*args, **kwargs``) and save it to ``path``.

    The format follows the file suffix. ``figsize`` defaults to a size fitting the arena's
    aspect ratio. Returns the path written.
    """
    if "ax" in kwargs:
        raise TypeError("save_episode_figure makes its own axes; do not pass ax")
    scenario = args[0] if args else kwargs["scenario"]
    fig = Figure(figsize=figsize or _default_figsize(scenario), layout="constrained")
    kwargs["ax"] = fig.add_subplot()
    plot_episode(*args, **kwargs)
    out = Path(path)
    fig.savefig(out, dpi=dpi, bbox_inches="tight", pad_inches=0.1)
    return out
