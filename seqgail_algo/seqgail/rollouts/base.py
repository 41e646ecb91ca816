"""The contract of SeqGAIL's rollout engines and the bookkeeping they share.

An engine's :meth:`~RolloutEngine.generate` returns :class:`GeneratedPaths` that carry their
own ``trace`` (what the engine needs to restart a completion from any prefix: per-step
records on the crowd tape, or env snapshots), so :meth:`~RolloutEngine.step_rewards` reads
everything from its argument and an engine keeps no state between the two calls.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, ClassVar, NamedTuple

import numpy as np
import torch as th

from crowdnav_env.safety import SafetyShield
from seqgail_algo.common.demonstrations import Demonstration
from seqgail_algo.common.recurrent import LSTMState
from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
from seqgail_algo.seqgail.policies import SeqGAILPolicy
from seqgail_algo.seqgail.rewards import RewardConfig

#: Columns of the cumulative per-step sums an engine carries along a path: the three
#: feature counts (goal, people, obstacles), then the summed distance of its points to the
#: demonstrated path (the path term of :class:`~seqgail_algo.seqgail.rewards.RewardConfig`).
N_COUNTS = 4


class GeneratedPaths(NamedTuple):
    """A batch of generated paths (padded, batch first) and their outcomes."""

    demo_index: np.ndarray  # (B,) the demonstration whose scenario each path was made in
    observations: th.Tensor  # (B, L, D) observations 0..T-1
    actions: th.Tensor  # (B, L) int64
    valid: th.Tensor  # (B, L) bool
    lengths: th.Tensor  # (B,) int64
    positions: list[np.ndarray]  # B arrays (T + 1, 2) (empty for non-CrowdNav envs)
    success: np.ndarray  # (B,) bool
    collision: np.ndarray  # (B,) bool
    d_prob: np.ndarray  # (B,) D of the whole path
    q: np.ndarray  # (B,) Q of the whole path (NaN without a feature-count objective)
    invalid: np.ndarray  # (B,) failed refinement
    reward: np.ndarray  # (B,) R of the whole path
    #: What the generating engine's ``step_rewards`` restarts completions from (its
    #: ``trace_type``, with a ``head(k)``); None for paths built by hand.
    trace: Any = None
    #: (B, L, n) bool: the moves each action was sampled among when a safety layer shaped
    #: generation (its :meth:`~crowdnav_env.safety.SafetyShield.safe_masks`); None: the
    #: observations' own action masks.
    masks: th.Tensor | None = None

    def head(self, k: int) -> GeneratedPaths:
        """The first ``k`` paths of the batch, their trace included (padding kept)."""
        return self._replace(
            **{f: getattr(self, f)[:k] for f in self._fields if f not in ("trace", "masks")},
            trace=None if self.trace is None else self.trace.head(k),
            masks=None if self.masks is None else self.masks[:k],
        )


class StepRewards(NamedTuple):
    """R_t of every step of a :class:`GeneratedPaths` batch, with diagnostics."""

    rewards: th.Tensor  # (B, L) float32 (0 on padding)
    mc_steps: int  # env steps simulated by the completions
    mean_q: float  # mean Q over completed paths (NaN without an objective)
    invalid_rate: float  # share of completed paths that failed refinement
    success_rate: float  # share of completed paths that reached the goal
    #: (B, L) float32 V_t: the value of the state before action t under the rollout
    #: network (the mean reward of completions from it), the per-state baseline of R_t;
    #: None unless ``step_rewards(..., state_values=True)``.
    values: th.Tensor | None = None
    #: Share of completed prefixes whose every completion failed refinement (NaN: none).
    all_failed_rate: float = float("nan")


class Prefixes(NamedTuple):
    """The prefixes of a batch that are completed: path ``path[j]`` after its action
    ``t[j]`` (0 <= t < L - 1: the path continues; t = -1: the empty prefix, the start
    state), in path-major order."""

    path: np.ndarray  # (P,) int64
    t: np.ndarray  # (P,) int64

    @classmethod
    def of(cls, lengths: np.ndarray, start: bool = False) -> Prefixes:
        """The completed prefixes of paths of ``lengths`` (B,), with each path's empty
        prefix first when ``start``."""
        first = -1 if start else 0
        path = np.repeat(np.arange(len(lengths)), np.maximum(lengths - 1, 0) - first)
        t = np.concatenate([np.arange(first, max(n - 1, 0)) for n in lengths]).astype(np.int64)
        return cls(path, t)


class CommonNoise(NamedTuple):
    """Common random numbers of the completions of a batch: copy k of every prefix of path
    r samples its action at step s with the Gumbel noise ``gumbel[r, k, s]``. Completions of
    neighbouring prefixes then agree wherever their actions agree, so R_t - R_{t-1} (the
    advantage) differs only through the action at t and not through independent sampling
    noise."""

    gumbel: th.Tensor  # (B, N, horizon, n) float32
    key: np.ndarray  # (rows, 2) int64: (path, copy) of every simulated row

    @staticmethod
    def draw(
        batch: int, n_rollouts: int, horizon: int, n_actions: int, generator: Any
    ) -> th.Tensor:
        """Gumbel noise (batch, n_rollouts, horizon, n_actions) from ``generator``."""
        u = th.rand((batch, n_rollouts, horizon, n_actions), generator=generator)
        return -th.log(-th.log(u.clamp_(1e-10, 1.0)))

    def actions(self, logits: th.Tensor, rows: np.ndarray, steps: np.ndarray) -> th.Tensor:
        """Gumbel-max samples of ``logits`` (R, n) for simulated rows ``rows`` at ``steps``."""
        k = self.key[rows]
        g = self.gumbel[th.as_tensor(k[:, 0]), th.as_tensor(k[:, 1]), th.as_tensor(steps)]
        return (logits + g).argmax(-1)

    def rows(self, r: slice) -> CommonNoise:
        """The noise of a slice of the simulated rows."""
        return CommonNoise(self.gumbel, self.key[r])


class Completions(NamedTuple):
    """What an engine's completions of :class:`Prefixes` give, prefix by prefix."""

    mean_reward: np.ndarray  # (P,) mean R over the completions of each prefix
    mc_steps: int  # env steps they simulated
    q: np.ndarray  # (P * n,) Q of every completed path
    invalid: np.ndarray  # (P * n,) its refinement flag
    success: np.ndarray  # (P * n,) whether it reached the goal


class RolloutEngine(ABC):
    """Generates paths in demonstration scenarios and scores them step by step.

    Subclasses implement :meth:`generate` (attaching a ``trace_type`` trace to the paths)
    and :meth:`_complete`; :meth:`step_rewards` is shared. ``step_rewards`` needs paths made
    by ``generate`` of an engine over the same demonstrations (``demo_index`` indexes them).
    """

    #: The type of ``GeneratedPaths.trace`` this engine's ``generate`` attaches.
    trace_type: ClassVar[type]

    def __init__(
        self, demos: Sequence[Demonstration], reward: RewardConfig, n_actions: int
    ) -> None:
        self.demos = list(demos)
        self.reward = reward
        self.n_actions = n_actions

    @abstractmethod
    def generate(
        self,
        policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        demo_index: np.ndarray,
        deterministic: bool = False,
        generator: th.Generator | None = None,
        shield: SafetyShield | None = None,
        trace: bool = True,
    ) -> GeneratedPaths:
        """One path per demonstration index, sampled from ``policy`` in its scenario (the
        batch comes back sorted by demonstration index); with a ``shield``, every action
        is sampled among the moves of its ``safe_masks`` (recorded in ``masks``). Without
        ``trace`` the paths need not carry one (no completion will start from them: the
        copies engine then keeps no env snapshots)."""

    @abstractmethod
    def _complete(
        self,
        paths: GeneratedPaths,
        prefixes: Prefixes,
        g_states: tuple[th.Tensor, th.Tensor],
        d_states: tuple[th.Tensor, th.Tensor],
        rollout_policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        n_rollouts: int,
        deterministic: bool,
        generator: th.Generator | None,
        shield: SafetyShield | None,
    ) -> Completions:
        """Complete every prefix ``n_rollouts`` times from ``paths.trace`` (a ``shield``
        restricts every completion step to its ``safe_masks``); ``g_states`` and
        ``d_states`` are the rollout network's and D's states after every prefix, entry
        t + 1 after action t, each (L + 1, layers, B, H) (see :func:`prefix_states`). Runs
        under ``th.no_grad()``."""

    def step_rewards(
        self,
        paths: GeneratedPaths,
        rollout_policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        n_rollouts: int,
        deterministic: bool = False,
        generator: th.Generator | None = None,
        shield: SafetyShield | None = None,
        state_values: bool = False,
    ) -> StepRewards:
        """R_t for every step: the mean reward of ``n_rollouts`` completions of each prefix by
        ``rollout_policy``; the path's own reward at its last step.

        :param paths: paths returned by this engine's :meth:`generate` (their ``trace`` is
            where the completions start from).
        :param shield: restrict every completion step to this layer's ``safe_masks``.
        :param state_values: also return ``values``, V_t of the state before each action:
            R_{t-1} for t >= 1 (its completions sample action t from the rollout network,
            so R_t - V_t is an advantage), and ``n_rollouts`` extra completions from the
            start state for t = 0.
        :raises ValueError: ``paths`` carry no trace of this engine's kind.
        """
        if not isinstance(paths.trace, self.trace_type):
            raise ValueError(
                f"{type(self).__name__}.step_rewards needs paths made by its generate() (they "
                f"carry a {self.trace_type.__name__} trace), got a trace of type "
                f"{type(paths.trace).__name__}"
            )
        lengths = paths.lengths.numpy()
        rewards = np.zeros(tuple(paths.valid.shape))
        rewards[np.arange(len(lengths)), lengths - 1] = paths.reward
        values = np.zeros_like(rewards) if state_values else None
        prefixes = Prefixes.of(lengths, start=state_values)
        mc_steps, qs, invalids, successes = 0, [paths.q], [paths.invalid], [paths.success]
        all_failed = float("nan")
        if len(prefixes.path):
            with th.no_grad():
                g_states, d_states = prefix_states(rollout_policy, discriminator, paths)
                done = self._complete(
                    paths,
                    prefixes,
                    g_states,
                    d_states,
                    rollout_policy,
                    discriminator,
                    n_rollouts,
                    deterministic,
                    generator,
                    shield,
                )
            after = prefixes.t >= 0
            rewards[prefixes.path[after], prefixes.t[after]] = done.mean_reward[after]
            if values is not None:
                values[prefixes.path[~after], 0] = done.mean_reward[~after]
            mc_steps = done.mc_steps
            qs.append(done.q)
            invalids.append(done.invalid)
            successes.append(done.success)
            failed = np.all(np.reshape(done.invalid, (-1, n_rollouts)), axis=1)
            all_failed = float(np.mean(failed[after])) if after.any() else float("nan")
        if values is not None:
            values[:, 1:] = rewards[:, :-1]  # V_t = R_{t-1}
        scored = assemble_step_rewards(paths, rewards, mc_steps, qs, invalids, successes)
        return scored._replace(
            values=None if values is None else _valid_only(values, paths),
            all_failed_rate=all_failed,
        )

    @staticmethod
    def sequence_rewards(paths: GeneratedPaths) -> StepRewards:
        """The "no Monte Carlo" ablation: every step gets the whole path's reward."""
        rewards = np.broadcast_to(paths.reward[:, None], tuple(paths.valid.shape))
        return assemble_step_rewards(paths, rewards, 0, [paths.q], [paths.invalid], [paths.success])


def _valid_only(x: np.ndarray, paths: GeneratedPaths) -> th.Tensor:
    """``x`` (B, L) as float32, zero on padding."""
    return th.as_tensor(np.array(x), dtype=th.float32) * paths.valid.float()


def assemble_step_rewards(
    paths: GeneratedPaths,
    rewards: np.ndarray,
    mc_steps: int,
    qs: list,
    invalids: list,
    successes: list,
) -> StepRewards:
    """Assemble :class:`StepRewards` (padding zeroed) from the completed paths' scores."""
    q = np.concatenate([np.asarray(x, dtype=np.float64).ravel() for x in qs])
    return StepRewards(
        _valid_only(rewards, paths),
        mc_steps,
        float(np.nanmean(q)) if np.isfinite(q).any() else float("nan"),
        float(np.concatenate([np.ravel(x) for x in invalids]).mean()),
        float(np.concatenate([np.ravel(x) for x in successes]).mean()),
    )


def make_paths(
    demo_index: np.ndarray,
    observations: list[np.ndarray],
    actions: list[np.ndarray],
    lengths: np.ndarray,
    positions: list[np.ndarray],
    success: np.ndarray,
    collision: np.ndarray,
    d_prob: np.ndarray,
    q: np.ndarray,
    invalid: np.ndarray,
    reward: np.ndarray,
    trace: Any,
    masks: list[np.ndarray] | None = None,
) -> GeneratedPaths:
    """:class:`GeneratedPaths` from per-path observation (T, D), action (T,) and optional
    sampling-mask (T, n) sequences (padded here) and int64 ``lengths`` (B,)."""
    return GeneratedPaths(
        demo_index,
        pad(observations, np.float32),
        pad(actions, np.int64),
        th.as_tensor(np.arange(lengths.max())[None] < lengths[:, None]),
        th.as_tensor(lengths),
        positions,
        success,
        collision,
        d_prob,
        q,
        invalid,
        reward,
        trace,
        None if masks is None else pad(masks, np.bool_),
    )


def pad(seqs: list[np.ndarray], dtype: Any) -> th.Tensor:
    """Sequences (T_i, ...) zero-padded to a batch (B, max T_i, ...)."""
    top = max(len(s) for s in seqs)
    out = np.zeros((len(seqs), top, *seqs[0].shape[1:]), dtype=dtype)
    for i, s in enumerate(seqs):
        out[i, : len(s)] = s
    return th.as_tensor(out)


def sigmoid(x: np.ndarray | float) -> np.ndarray:
    """The logistic function in float64."""
    return 1.0 / (1.0 + np.exp(-np.asarray(x, dtype=np.float64)))


def prefix_states(
    policy: SeqGAILPolicy, discriminator: SequenceDiscriminator, paths: GeneratedPaths
) -> tuple[LSTMState, LSTMState]:
    """Rollout-network and discriminator states after every prefix, the empty one first:
    each (L + 1, layers, B, H), entry t + 1 the state after action t."""
    b = len(paths.lengths)
    g = _with_start(policy.core.states_along(paths.observations), policy.core.initial_state(b))
    d = _with_start(
        discriminator.core.states_along(discriminator.inputs(paths.observations, paths.actions)),
        discriminator.core.initial_state(b),
    )
    return g, d


def _with_start(states: LSTMState, start: LSTMState) -> LSTMState:
    """(h, c) along a sequence (L, layers, B, H) with the start state (layers, B, H) first."""
    return th.cat([start[0][None], states[0]]), th.cat([start[1][None], states[1]])
