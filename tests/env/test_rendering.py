"""Tests of the pygame view and the matplotlib episode figures."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from gymnasium.error import DependencyNotInstalled
from matplotlib.axes import Axes

from crowdnav_env.rendering import PygameView, plot_episode, save_episode_figure
from crowdnav_env.scenarios import HumanParams, Scenario, make_scenario

pytest.importorskip("pygame")

SIZE = 200


def _scenario(n_humans: int = 5, family: str = "room") -> Scenario:
    return make_scenario(family, 3, HumanParams(n_humans=n_humans))


def _crowd(sc: Scenario, frames: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Synthetic (T, H, 2) positions walking straight to the first waypoint, (T, H) headings."""
    s = np.linspace(0.0, 1.0, frames)[:, None, None]
    start, goal = sc.human_starts[None], sc.human_waypoints[None, :, 0]
    pos = start + s * (goal - start)
    d = goal - start
    heads = np.broadcast_to(np.arctan2(d[..., 1], d[..., 0]), pos.shape[:2])
    return pos, heads


def _robot_path(sc: Scenario, frames: int = 20) -> np.ndarray:
    return np.linspace(sc.robot_start, sc.robot_goal, frames)


def _frame(view: PygameView, sc: Scenario, t: int) -> np.ndarray | None:
    pos, heads = _crowd(sc)
    path = _robot_path(sc)[: t + 1]
    return view.draw(pos[t], heads[t], sc.human_radii, path[-1], path, 0.25 * t)


# ----------------------------------------------------------------------------- pygame view
def test_rgb_array_frame() -> None:
    sc = _scenario()
    view = PygameView(sc, "rgb_array", window_size=SIZE)
    img = _frame(view, sc, 5)
    assert isinstance(img, np.ndarray)
    assert img.shape == (SIZE, SIZE, 3)
    assert img.dtype == np.uint8
    assert (img == 255).all(axis=-1).mean() > 0.3  # mostly white background...
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 5  # ...but something is drawn
    view.close()


def test_rgb_array_changes_when_robot_moves() -> None:
    sc = _scenario()
    view = PygameView(sc, "rgb_array", window_size=SIZE)
    pos, heads = _crowd(sc)
    path = _robot_path(sc)
    a = view.draw(pos[0], heads[0], sc.human_radii, path[0], path[:1], 0.0)
    b = view.draw(pos[0], heads[0], sc.human_radii, path[10], path[:11], 0.0)
    again = view.draw(pos[0], heads[0], sc.human_radii, path[0], path[:1], 0.0)
    assert not np.array_equal(a, b)
    np.testing.assert_array_equal(a, again)  # deterministic, nothing left from frame b
    view.close()


def test_robot_drawn_where_expected() -> None:
    sc = _scenario(n_humans=0)
    view = PygameView(sc, "rgb_array", window_size=SIZE)
    img = view.draw(np.zeros((0, 2)), np.zeros(0), np.zeros(0), sc.robot_start, np.zeros((0, 2)), 0)
    col, row = view.to_pixels(sc.robot_start)
    r, g, b = img[row, col].astype(int)
    assert r > 150 and g < 100 and b < 100  # red robot disc, y axis up / row index down


def test_world_to_pixel_mapping_keeps_aspect_and_flips_y() -> None:
    sc = _scenario(family="corridor")
    view = PygameView(sc, "rgb_array", window_size=SIZE)
    xmin, ymin, xmax, ymax = sc.bounds
    corners = view.to_pixels(np.array([[xmin, ymin], [xmax, ymax]]))
    (left, bottom), (right, top) = corners
    assert 0 < left < right < SIZE and 0 < top < bottom < SIZE
    assert (right - left) / (bottom - top) == pytest.approx((xmax - xmin) / (ymax - ymin), rel=0.03)
    assert left == SIZE - right  # centred


def test_standing_people_and_zero_humans() -> None:
    sc = _scenario()
    speeds = np.array(sc.human_speeds)
    speeds[0] = 0.0
    standing = dataclasses.replace(sc, human_speeds=speeds)
    moving = PygameView(sc, "rgb_array", window_size=SIZE)
    still = PygameView(standing, "rgb_array", window_size=SIZE)
    assert not np.array_equal(_frame(moving, sc, 3), _frame(still, standing, 3))

    empty = _scenario(n_humans=0)
    view = PygameView(empty, "rgb_array", window_size=SIZE)
    img = view.draw(
        np.zeros((0, 2)), np.zeros(0), np.zeros(0), empty.robot_start, _robot_path(empty)[:1], 0.0
    )
    assert img is not None and img.shape == (SIZE, SIZE, 3)


def test_human_mode_with_dummy_video_driver(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    sc = _scenario()
    view = PygameView(sc, "human", window_size=SIZE, fps=1000)
    for t in range(3):
        assert _frame(view, sc, t) is None
    view.close()
    view.close()  # idempotent
    # a new window can be opened after closing (the env reopens one per scenario)
    view = PygameView(sc, "human", window_size=SIZE, fps=1000)
    assert _frame(view, sc, 0) is None
    view.close()


def test_invalid_render_mode() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        PygameView(_scenario(), "ansi")


def test_missing_pygame_raises_dependency_not_installed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pygame", None)  # makes `import pygame` fail
    with pytest.raises(DependencyNotInstalled, match="crowdnav-seqgail\\[render\\]"):
        PygameView(_scenario(), "rgb_array")


def test_import_does_not_import_pygame() -> None:
    code = "import sys, crowdnav_env.rendering; assert 'pygame' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# ----------------------------------------------------------------------------- figures
@pytest.mark.parametrize("with_humans", [False, True])
@pytest.mark.parametrize("with_demo", [False, True])
def test_plot_episode(with_humans: bool, with_demo: bool) -> None:
    sc = _scenario()
    pos, _ = _crowd(sc)
    path = _robot_path(sc)
    demo = path + np.array([0.0, 0.5]) if with_demo else None
    ax = plot_episode(sc, path, pos if with_humans else None, demo, title="episode")
    assert isinstance(ax, Axes)
    assert ax.get_title() == "episode"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "robot" in labels and "goal" in labels and "start" in labels
    assert ("demonstration" in labels) == with_demo
    assert ("people" in labels) == with_humans
    assert ax.get_aspect() == 1.0


def test_plot_episode_on_given_axes_with_labels() -> None:
    from matplotlib.figure import Figure

    sc = _scenario()
    ax = Figure().add_subplot()
    out = plot_episode(
        sc,
        _robot_path(sc),
        demo_path=_robot_path(sc),
        ax=ax,
        path_label="policy",
        demo_label="expert",
    )
    assert out is ax
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "policy" in labels and "expert" in labels


@pytest.mark.parametrize("n_humans", [0, 5])
@pytest.mark.parametrize("with_extras", [False, True])
def test_save_episode_figure(tmp_path, n_humans: int, with_extras: bool) -> None:
    sc = _scenario(n_humans=n_humans)
    pos, _ = _crowd(sc)
    path = _robot_path(sc)
    kwargs = {"human_positions": pos, "demo_path": path[::-1]} if with_extras else {}
    out = save_episode_figure(tmp_path / "episode.png", sc, path, dpi=60, **kwargs)
    assert out.exists() and out.stat().st_size > 1000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_save_episode_figure_rejects_ax(tmp_path) -> None:
    sc = _scenario()
    with pytest.raises(TypeError):
        save_episode_figure(tmp_path / "x.png", sc, _robot_path(sc), ax=object())
