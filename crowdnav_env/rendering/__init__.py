"""Rendering: a pygame view for ``render()`` and matplotlib figures of whole episodes.

pygame is optional and imported only when a :class:`PygameView` is created.
"""

from crowdnav_env.rendering.plot import plot_episode, save_episode_figure
from crowdnav_env.rendering.pygame_view import PygameView

__all__ = ["PygameView", "plot_episode", "save_episode_figure"]
