"""The crowd tape: the crowd's trajectory as arrays, extended lazily in chunks.

With ``robot_visible=False`` people ignore the robot, so the crowd's whole future is known
at reset. :class:`CrowdTape` simulates it on demand (``chunk`` frames at a time, so short
episodes do not pay for the whole horizon) and keeps frames x people arrays of positions,
velocities and headings. Frame ``t`` is the crowd at time ``t * dt``.

With ``robot_visible=True`` the tape is *recorded* instead: the env appends one frame per
step (people react to the robot), and frames beyond the last recorded one do not exist.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from crowdnav_env.sim.crowd import CrowdSimulator


class TapeFrames(Protocol):
    """What reading a tape needs (:class:`CrowdTape`, or the constant-velocity forecast of
    :class:`~crowdnav_env.sim.predicted.PredictedTape`): frames ``0..length - 1`` as
    (T, H, 2) / (T, H) arrays, made up to a frame by :meth:`ensure`."""

    @property
    def length(self) -> int: ...

    @property
    def positions(self) -> np.ndarray: ...

    @property
    def velocities(self) -> np.ndarray: ...

    @property
    def headings(self) -> np.ndarray: ...

    def ensure(self, last_frame: int) -> None: ...

    def frames(self, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class CrowdTape:
    """Frames of the crowd. Read with :meth:`frames`; arrays are (T, H, 2) / (T, H).

    :param simulator: the crowd simulator at frame 0.
    :param chunk: frames simulated per lazy extension (0 = recorded tape, see module doc).
    """

    def __init__(self, simulator: CrowdSimulator, chunk: int = 16) -> None:
        self.simulator = simulator
        self.chunk = int(chunk)
        n = len(simulator.position)
        cap = max(self.chunk, 1) + 1
        self._pos = np.empty((cap, n, 2))
        self._vel = np.empty((cap, n, 2))
        self._head = np.empty((cap, n))
        self._pos[0] = simulator.position
        self._vel[0] = simulator.velocity
        self._head[0] = simulator.heading
        self.length = 1
        #: (length, read-only views of positions, velocities, headings) last handed out.
        self._views_of: tuple[int, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None

    @property
    def recorded(self) -> bool:
        """True for a tape that only grows by :meth:`append` (robot-visible crowds)."""
        return self.chunk == 0

    @property
    def positions(self) -> np.ndarray:
        """(T, H, 2) positions of the frames simulated so far (a read-only view)."""
        return self._views()[0]

    @property
    def velocities(self) -> np.ndarray:
        """(T, H, 2) velocities of the frames simulated so far (a read-only view)."""
        return self._views()[1]

    @property
    def headings(self) -> np.ndarray:
        """(T, H) walking directions (rad) of the frames simulated so far (a read-only view)."""
        return self._views()[2]

    def _views(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Read-only views of the recorded frames, made again only when the tape grew (the
        env reads them on every step)."""
        cached = self._views_of
        if cached is not None and cached[0] == self.length:
            return cached[1]
        n = self.length
        views = (self._pos[:n], self._vel[:n], self._head[:n])
        for v in views:
            v.flags.writeable = False
        self._views_of = (n, views)
        return views

    def ensure(self, last_frame: int) -> None:
        """Make sure frames ``0..last_frame`` exist (simulating whole chunks as needed)."""
        if last_frame < self.length:
            return
        if self.recorded:
            raise IndexError(
                f"frame {last_frame} is not recorded yet (robot_visible=True: people react to "
                "the robot, so the crowd's future is unknown); recorded frames: "
                f"0..{self.length - 1}"
            )
        target = last_frame + 1
        target += (-(target - 1)) % self.chunk  # round up to whole chunks
        self._grow(target)
        self.simulator.run(self._pos, self._vel, self._head, self.length, target)
        self.length = target

    def append(self, position: np.ndarray, velocity: np.ndarray, heading: np.ndarray) -> None:
        """Record the next frame (robot-visible crowds)."""
        self._grow(self.length + 1)
        t = self.length
        self._pos[t], self._vel[t], self._head[t] = position, velocity, heading
        self.length += 1

    def _grow(self, size: int) -> None:
        if size <= len(self._pos):
            return
        cap = max(size, 2 * len(self._pos))
        for name in ("_pos", "_vel", "_head"):
            old = getattr(self, name)
            new = np.empty((cap, *old.shape[1:]))
            new[: self.length] = old[: self.length]
            setattr(self, name, new)

    def frames(self, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (B, H, 2), velocities (B, H, 2), headings (B, H) at frames ``steps`` (B,)."""
        steps = np.asarray(steps)
        self.ensure(int(steps.max(initial=0)))
        return self._pos[steps], self._vel[steps], self._head[steps]
