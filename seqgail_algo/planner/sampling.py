"""Candidate paths from a generator on the predicted crowd: K rows advanced together.

Every row starts from the robot (its position, last move and frame) and the generator's
recurrent state; each step is one batched ``observe`` of the predicted world, the safety
layer's moves, one batched :meth:`~seqgail_algo.common.scoring.ActionScorer.scored_step`
of the generator, a sampled move per row and one batched ``transition``. A row stops at the
goal or at a predicted collision. Nothing here reads the real crowd's future: the world is
a :func:`~crowdnav_env.sim.predicted.predicted_world`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from crowdnav_env.features import FeatureParams, segment_feature_counts_on_tape
from crowdnav_env.safety import SafetyShield
from crowdnav_env.sim.world import CrowdWorld
from seqgail_algo.common.observations import pack
from seqgail_algo.common.scoring import ActionScorer


@dataclass(frozen=True)
class Candidates:
    """K sampled paths of up to L steps (rows that stopped early repeat their last point)."""

    actions: np.ndarray  # (K, L) int64 lattice actions (-1 after a row stopped)
    positions: np.ndarray  # (K, L + 1, 2) robot positions, the start first
    n_steps: np.ndarray  # (K,) moves taken before the row stopped or the horizon ended
    counts: np.ndarray  # (K, 3) feature counts F(P) on the predicted crowd
    success: np.ndarray  # (K,) reached the goal
    collided: np.ndarray  # (K,) hit a predicted person or an obstacle
    #: (K, L, D) float32 what the generator observed before each move (dicts packed; zeros
    #: after a row stopped), when sampled with ``record_observations``; else None
    observations: np.ndarray | None = None

    @property
    def ends(self) -> np.ndarray:
        """(K, 2) each row's last position."""
        return self.positions[np.arange(len(self.n_steps)), self.n_steps]


def tile_state(state: Any, k: int) -> Any:
    """A one-row recurrent state repeated ``k`` times along its batch axis (axis 1 of each
    ``(layers, 1, size)`` array, SB3's recurrent layout); None stays None."""
    if state is None:
        return None
    return tuple(np.repeat(np.asarray(s), k, axis=1) for s in state)


def sample_candidates(
    world: CrowdWorld,
    model: ActionScorer,
    state: Any,
    start: tuple[np.ndarray, np.ndarray, int],
    n_candidates: int,
    horizon: int,
    rng: np.random.Generator,
    shield: SafetyShield | None = None,
    temperature: float = 1.0,
    greedy_first: bool = True,
    params: FeatureParams | None = None,
    record_observations: bool = False,
) -> Candidates:
    """Sample ``n_candidates`` paths of up to ``horizon`` steps in ``world``.

    :param model: the generator (its ``scored_step`` on a batch of observations).
    :param state: its recurrent state *before* the observation at the start (one row).
    :param start: the robot's (position (2,), last displacement (2,), frame).
    :param rng: draws the moves (Gumbel-max sampling of the tempered logits).
    :param shield: restrict each move to the layer's (``safe_masks``); None: the action mask.
    :param greedy_first: row 0 takes the argmax at every step.
    :param record_observations: keep the observations along every row (what a sequence
        critic scores, :class:`~seqgail_algo.planner.critic.SequenceCritic`).
    """
    k = int(n_candidates)
    position, displacement, step = start
    pos = np.repeat(np.asarray(position, dtype=np.float64).reshape(1, 2), k, axis=0)
    disp = np.repeat(np.asarray(displacement, dtype=np.float64).reshape(1, 2), k, axis=0)
    steps = np.full(k, int(step), dtype=np.int64)
    horizon = max(0, min(int(horizon), world.horizon - int(step)))
    state = tile_state(state, k)
    actions = np.full((k, horizon), -1, dtype=np.int64)
    path = np.repeat(pos[:, None], horizon + 1, axis=1)
    counts = np.zeros((k, 3))
    n_steps = np.zeros(k, dtype=np.int64)
    done = np.zeros(k, dtype=bool)
    success, collided = np.zeros(k, dtype=bool), np.zeros(k, dtype=bool)
    no_start = np.zeros(k, dtype=bool)
    dict_obs = world.config.observation == "dict"
    seen: list[np.ndarray] = []
    for h in range(horizon):
        vec, masks = world.observe(pos, disp, steps)
        obs = {"vector": vec, "costmap": world.costmap(pos, steps)} if dict_obs else vec
        if record_observations:
            seen.append(np.where(done[:, None], 0.0, pack(obs)).astype(np.float32))
        allowed = masks if shield is None else shield.safe_masks(vec)
        scores, state = model.scored_step(obs, state, no_start)
        a = _sample(np.asarray(scores, dtype=np.float64), allowed, rng, temperature, greedy_first)
        a = np.where(done, len(world.lattice) - 1, a)  # stopped rows stay
        tr = world.transition(pos, a, steps)
        seg = segment_feature_counts_on_tape(
            world.scenario, world.tape, pos, tr.positions, steps, params=params
        )
        live = ~done
        counts[live] += seg[live]
        actions[live, h] = a[live]
        n_steps += live
        success |= live & tr.success
        collided |= live & (tr.collision != 0)
        disp = np.where(live[:, None], tr.positions - pos, disp)
        pos = np.where(live[:, None], tr.positions, pos)
        path[:, h + 1] = pos
        done = success | collided
        steps = steps + 1
        if done.all():
            path[:, h + 2 :] = pos[:, None]
            break
    observations = None
    if record_observations:
        dim = seen[0].shape[1] if seen else 0
        observations = np.zeros((k, horizon, dim), dtype=np.float32)
        if seen:
            observations[:, : len(seen)] = np.stack(seen, 1)
    return Candidates(actions, path, n_steps, counts, success, collided, observations)


def _sample(
    scores: np.ndarray,
    allowed: np.ndarray,
    rng: np.random.Generator,
    temperature: float,
    greedy_first: bool,
) -> np.ndarray:
    """(K,) moves: Gumbel-max over the allowed moves' tempered scores (row 0 the argmax
    when ``greedy_first``); a row with no allowed move stays (the last action)."""
    logits = np.where(allowed, scores / temperature, -np.inf)
    noisy = logits + rng.gumbel(size=logits.shape)
    if greedy_first:
        noisy[0] = logits[0]
    a = np.argmax(np.where(np.isfinite(logits), noisy, -np.inf), axis=1)
    return np.where(allowed.any(axis=1), a, scores.shape[1] - 1)
