"""A safety layer for any policy: keep its best-ranked move that is predicted to stay clear of
the people the robot observes now.

The learned planners pick moves within one heading of the expert's most of the time, yet fail
by walking into people: near a person only exact gaps are safe. The layer predicts every
observed person at constant velocity and the robot along each candidate move at constant
velocity for ``lookahead`` steps, takes each move's smallest predicted surface gap over that
time (continuous, closed form) and then

1. keeps the policy's own move if it is allowed and its gap is at least ``margin``;
2. else takes the best-ranked allowed move whose gap is at least ``margin`` (the policy's
   scores when it has them, else the moves closest in direction and length to its own);
3. else, when no allowed move is clear, the allowed move with the largest predicted gap.

It reads only the observation (people's relative positions, velocities and gaps in the
goal-aligned frame, and the action mask), never the crowd tape's future: it is the
executable form of the thesis's "refinement" of candidate tokens.

>>> import gymnasium as gym
>>> import crowdnav_env
>>> from crowdnav_env.agents import GoalSeekingPolicy
>>> from crowdnav_env.safety import SafetyShield, ShieldedPolicy
>>> env = gym.make("CrowdNav-v0")
>>> policy = ShieldedPolicy(GoalSeekingPolicy(env.unwrapped.config, avoid_people=False), env)
>>> obs, _ = env.reset(seed=0)
>>> action, state = policy.predict(obs)
>>> bool(env.unwrapped.action_masks()[action])
True
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env import libm
from crowdnav_env import safety_kernels as kernels
from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.env import mask_slice_of, unwrapped_crowdnav
from crowdnav_env.sim.world import PERSON_FEATURES, action_lattice, flat_dim

#: scores(observations (B, D), state, episode_start) -> (B, n) preference of each move
#: (higher is better; -inf or masked values rank last), or None when the model has none.
Scores = Callable[[np.ndarray, Any, Any], "np.ndarray | None"]
#: scored_step(observations, state, episode_start) -> ((B, n) scores, next state): a
#: policy's scores and its next recurrent state from one forward pass, for a policy whose
#: deterministic action is the argmax of those scores (SeqGAIL's LSTM step).
ScoredStep = Callable[[Any, Any, Any], "tuple[np.ndarray, Any]"]


class SafetyShield:
    """Re-ranks or replaces a policy's moves using only the current observation.

    :param config: the env's config (its action lattice and observation layout).
    :param margin: smallest predicted surface gap to any observed person a move must keep, m.
    :param lookahead: steps of constant-velocity prediction (robot along the move, people
        along their observed velocity), >= 1.
    """

    def __init__(self, config: CrowdNavConfig, margin: float = 0.1, lookahead: int = 2) -> None:
        if not (np.isfinite(margin) and margin >= 0):
            raise ValueError(f"margin must be a finite number >= 0 (m), got {margin!r}")
        if not isinstance(lookahead, int | np.integer) or lookahead < 1:
            raise ValueError(f"lookahead must be an int >= 1 (steps), got {lookahead!r}")
        if config.observation not in ("flat", "dict"):
            raise ValueError(f"unknown observation type {config.observation!r}")
        self.config = config
        self.margin = float(margin)
        self.lookahead = int(lookahead)
        self.lattice = action_lattice(config)  # (n, 2) end points in the goal frame
        self.mask = mask_slice_of(config)
        k = config.k_nearest
        self._people = slice(4, 4 + PERSON_FEATURES * k)
        # Unit-less lattice directions, to rank moves by closeness to a given one.
        self._heading = libm.arctan2(self.lattice[:, 1], self.lattice[:, 0])
        self._length = np.linalg.norm(self.lattice, axis=1)

    @classmethod
    def for_env(cls, env: gym.Env, margin: float = 0.1, lookahead: int = 2) -> SafetyShield:
        """The shield of a (wrapped) CrowdNav env."""
        return cls(unwrapped_crowdnav(env).config, margin, lookahead)

    # ------------------------------------------------------------------------ prediction
    @staticmethod
    def vector_of(observations: Any) -> Any:
        """The flat vector part of observations (the dict's ``"vector"``, or themselves)."""
        return observations["vector"] if isinstance(observations, dict) else observations

    def _vectors(self, observations: Any) -> np.ndarray:
        obs = np.asarray(self.vector_of(observations), dtype=np.float64)
        dim = flat_dim(self.config)
        if obs.shape[-1] != dim:
            raise ValueError(
                f"observations must have {dim} slots (CrowdNav's flat layout for this config), "
                f"got shape {obs.shape}"
            )
        return obs.reshape(-1, dim)

    def allowed(self, observations: Any) -> np.ndarray:
        """(B, n) bool: the action mask read from the observations."""
        return self._allowed(self._vectors(observations))

    def _allowed(self, obs: np.ndarray) -> np.ndarray:
        return obs[:, self.mask] > 0.5

    def predicted_gaps(self, observations: Any) -> np.ndarray:
        """(B, n) smallest predicted surface gap (m) to any observed person over the next
        ``lookahead`` steps if the robot takes each move and keeps its velocity; +inf when
        nobody is observed."""
        return self._gaps(self._vectors(observations))

    def _gaps(self, obs: np.ndarray) -> np.ndarray:
        people = obs[:, self._people].reshape(len(obs), -1, PERSON_FEATURES)  # (B, K, 6)
        dt = float(self.config.dt)
        return kernels.predicted_gaps(
            np.ascontiguousarray(people), self.lattice, dt, self.lookahead * dt
        )

    # ------------------------------------------------------------------------- choosing
    def closeness_scores(self, actions: np.ndarray) -> np.ndarray:
        """(B, n) a ranking for policies without scores: moves closer in direction (then in
        length) to each chosen action rank higher; the chosen action ranks first."""
        a = np.asarray(actions, dtype=np.int64).reshape(-1)
        dh = np.abs(np.angle(np.exp(1j * (self._heading[None] - self._heading[a][:, None]))))
        stay = self._length == 0
        dh = np.where(stay[None] | stay[a][:, None], np.pi / 2, dh)  # stay: beside every move
        dl = np.abs(self._length[None] - self._length[a][:, None])
        scores = -(dh + 0.1 * dl)
        scores[np.arange(len(a)), a] = np.inf
        return scores

    def choose(
        self,
        observations: Any,
        actions: np.ndarray,
        scores: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The shielded actions (B,) and which of them changed (B,) bool.

        :param observations: (D,) or (B, D) flat observations (or a dict with ``"vector"``).
        :param actions: the policy's actions, () or (B,).
        :param scores: (B, n) the policy's preference of each move (higher first); None:
            :meth:`closeness_scores` of ``actions``.
        """
        acts = np.asarray(actions, dtype=np.int64).reshape(-1)
        obs = self._vectors(observations)
        allowed = self._allowed(obs)
        if len(acts) != len(allowed):
            raise ValueError(f"{len(acts)} actions for {len(allowed)} observations")
        choices = self._choices(allowed, self._gaps(obs))
        rows = np.arange(len(acts))
        rank = self.closeness_scores(acts) if scores is None else np.asarray(scores, float)
        rank = rank.reshape(len(acts), -1)
        if not np.isfinite(rank).all():  # (np.nan_to_num costs ~20 us even when idle)
            # -inf or NaN scores still rank above the moves the layer rules out
            rank = np.nan_to_num(rank, nan=-1e300, neginf=-1e300)
        best = np.argmax(np.where(choices, rank, -np.inf), axis=1)
        out = np.where(choices[rows, acts], acts, best)
        out = np.where(allowed.any(axis=1), out, acts)  # nothing allowed: leave it
        return out, out != acts

    def safe_masks(self, observations: Any) -> np.ndarray:
        """(B, n) bool: the moves the layer lets a policy choose among: the allowed moves
        clear by ``margin``; when none is clear, only the allowed move with the largest
        predicted gap; when nothing is allowed, the (empty) action mask.

        The argmax of a policy's scores over these moves is what :meth:`choose` returns for
        the policy's own argmax, so sampling from a policy masked by them is the stochastic
        form of the layer (SeqGAIL's shielded generation and completions)."""
        obs = self._vectors(observations)
        return self._choices(self._allowed(obs), self._gaps(obs))

    def _choices(self, allowed: np.ndarray, gaps: np.ndarray) -> np.ndarray:
        """:meth:`safe_masks` from the allowed moves and their predicted gaps (B, n)."""
        clear = allowed & (gaps >= self.margin)
        none_clear = ~clear.any(axis=1) & allowed.any(axis=1)
        if none_clear.any():
            rows = np.flatnonzero(none_clear)
            safest = np.argmax(np.where(allowed[rows], gaps[rows], -np.inf), axis=1)
            clear[rows, safest] = True
        return clear


@dataclass
class ShieldStats:
    """What a :class:`ShieldedPolicy` did: steps seen and steps it changed."""

    steps: int = 0
    changed: int = 0

    @property
    def changed_share(self) -> float:
        return self.changed / self.steps if self.steps else 0.0


class ShieldedPolicy:
    """Any policy with SB3's ``predict`` (an SB3 model, SeqGAIL, BC, GAIL, FCN, the reference
    policies) behind a :class:`SafetyShield`.

    The wrapped policy's recurrent state is passed through unchanged: the learners' states
    depend on the observations only, and the next observation records the move the robot
    really made.

    :param policy: the policy to shield.
    :param env: the (wrapped) CrowdNav env it acts in (for the lattice and layout).
    :param shield: the shield (default: ``SafetyShield.for_env(env)``).
    :param scores: the policy's move preferences, ``scores(obs, state, episode_start)`` ->
        (B, n) (a learner's ``scored_step``, the ``ActionScorer`` protocol of
        :mod:`seqgail_algo.common.scoring`, see :func:`seqgail_algo.common.shield.action_scores`);
        None: rank moves by closeness to the policy's own.
    :param scored_step: for a policy whose deterministic action is the argmax of its
        scores, the scores and the next state from one pass
        (:data:`ScoredStep`); deterministic ``predict`` calls without ``action_masks`` then
        run the policy once instead of twice (``predict``, then ``scores``), with the same
        actions and states.
    """

    def __init__(
        self,
        policy: Any,
        env: gym.Env,
        shield: SafetyShield | None = None,
        scores: Scores | None = None,
        scored_step: ScoredStep | None = None,
    ) -> None:
        self.policy = policy
        self.shield = shield or SafetyShield.for_env(env)
        self.scores = scores
        self.scored_step = scored_step
        #: Steps seen and changed over this wrapper's life.
        self.stats = ShieldStats()

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, Any]:
        """The policy's action, made safe (same shapes as the policy's ``predict``)."""
        if self.scored_step is not None and deterministic and action_masks is None:
            ranked, new_state = self.scored_step(observation, state, episode_start)
            own = np.argmax(ranked, axis=1)  # the policy's deterministic action
            safe, changed = self.shield.choose(observation, own, ranked)
            self._count(changed)
            single = np.ndim(self.shield.vector_of(observation)) == 1
            return (safe.reshape(()) if single else safe), new_state
        kwargs = {} if action_masks is None else {"action_masks": action_masks}
        action, new_state = self.policy.predict(
            observation,
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
            **kwargs,
        )
        scores = None if self.scores is None else self.scores(observation, state, episode_start)
        safe, changed = self.shield.choose(observation, action, scores)
        self._count(changed)
        shaped = safe.reshape(np.shape(action)).astype(np.asarray(action).dtype)
        return shaped, new_state

    def _count(self, changed: np.ndarray) -> None:
        self.stats.steps += len(changed)
        self.stats.changed += int(changed.sum())
