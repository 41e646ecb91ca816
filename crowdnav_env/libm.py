"""Trigonometry for the world's arrays through the C library's scalar functions.

numpy may pick its float64 maths loops by CPU at run time, and SIMD approximations' last bit
can differ from the C library's (measured: numpy's ``arctan2`` put the crowd's frame-0
headings of 10 of 29 room scenarios 1 ulp apart between an AVX-512 and an AVX2 machine).
Everything that defines an episode (scenarios, the crowd's start, the action lattice, the
rays, the expert's cost) calls these instead, which compute each element with the C
library's ``atan2`` / ``cos`` / ``sin``, as the compiled kernels do, so the CPU's vector
extensions do not change a seeded episode. See docs/reproducibility.md for
what holds across machines.
"""

from __future__ import annotations

import math

import numpy as np

from crowdnav_env.geometry_kernels import jit


@jit
def _atan2(y, x, out):
    for i in range(y.shape[0]):
        out[i] = math.atan2(y[i], x[i])


@jit
def _cos_sin(angle, cos_out, sin_out):
    for i in range(angle.shape[0]):
        cos_out[i] = math.cos(angle[i])
        sin_out[i] = math.sin(angle[i])


def arctan2(y: np.ndarray | float, x: np.ndarray | float) -> np.ndarray:
    """``np.arctan2(y, x)`` (broadcast, float64) with the C library's ``atan2``."""
    yb, xb = np.broadcast_arrays(np.asarray(y, dtype=np.float64), np.asarray(x, dtype=np.float64))
    out = np.empty(yb.shape)
    _atan2(np.ravel(yb), np.ravel(xb), out.reshape(-1))
    return out


def cos_sin(angle: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """``(np.cos(angle), np.sin(angle))`` (float64, ``angle``'s shape) with the C library's
    ``cos`` and ``sin``."""
    a = np.asarray(angle, dtype=np.float64)
    c, s = np.empty(a.shape), np.empty(a.shape)
    _cos_sin(np.ravel(a), c.reshape(-1), s.reshape(-1))
    return c, s
