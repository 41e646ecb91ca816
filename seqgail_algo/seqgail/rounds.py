"""The bookkeeping of SeqGAIL's adversarial rounds: what a round returns
(:class:`RoundStats`), its g-steps counted as env steps with the SB3 callback
(:func:`generator_phase`, :func:`count_steps`), the values it logs about itself
(:func:`round_times`) and the choice of the best round's generator by ``val_selection``
(:class:`BestRound`).
:meth:`~seqgail_algo.seqgail.SeqGAIL.train_round` and
:meth:`~seqgail_algo.seqgail.SeqGAIL.learn` use them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import NamedTuple

import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

from seqgail_algo.seqgail.policies import SeqGAILPolicy
from seqgail_algo.seqgail.steps import GeneratorStep


class RoundStats(NamedTuple):
    """One adversarial round (:meth:`SeqGAIL.train_round`)."""

    round: int  # its number (1 for the first round of this model)
    generated_steps: int  # env steps of the generated paths (added to num_timesteps)
    mc_steps: int  # Monte-Carlo completion steps (added to mc_timesteps)
    generator: list[dict[str, float]]  # per g-step: the values it logged (train/, rollout/,
    # time/generate_s, time/mc_s, time/g_update_s)
    discriminator: list[dict[str, float]]  # per d-step: its logged values (discriminator/...)
    stopped: bool  # a callback asked to stop (the remaining g-steps were skipped)


class GeneratorPhase(NamedTuple):
    """A round's g-steps (:func:`generator_phase`)."""

    stats: list[dict[str, float]]  # per g-step: the values it logged
    generated: int  # env steps of the generated paths
    stopped: bool  # the callback asked to stop


def count_steps(model: BaseAlgorithm, steps: int, callback: BaseCallback | None) -> bool:
    """Advance ``model.num_timesteps`` by ``steps`` generated env steps, one at a time with
    ``callback.on_step()`` after each (SB3 callbacks read the model's counter); False when
    the callback asked to stop (the remaining steps are not counted)."""
    if callback is None:
        model.num_timesteps += steps
        return True
    for _ in range(steps):
        model.num_timesteps += 1
        if not callback.on_step():
            return False
    return True


def generator_phase(
    model: BaseAlgorithm,
    g_step: Callable[[], GeneratorStep],
    g_steps: int,
    callback: BaseCallback | None,
    progress: Callable[[int], object] | None,
) -> GeneratorPhase:
    """Up to ``g_steps`` calls of ``g_step``, each one's paths counted by :func:`count_steps`
    and reported to ``progress``, between ``callback``'s ``on_rollout_start`` and
    ``on_rollout_end``; stops early when the callback asks to."""
    if callback is not None:
        callback.on_rollout_start()
    stats: list[dict[str, float]] = []
    generated, stopped = 0, False
    for _ in range(g_steps):
        before = model.num_timesteps
        step = g_step()
        stats.append(step.stats)
        stopped = not count_steps(model, int(step.paths.lengths.sum()), callback)
        generated += model.num_timesteps - before
        if progress is not None:
            progress(model.num_timesteps - before)
        if stopped:
            break
    if callback is not None:
        callback.on_rollout_end()
    return GeneratorPhase(stats, generated, stopped)


def round_times(
    elapsed: float, generated: int, rounds: int, num_timesteps: int, mc_timesteps: int
) -> dict[str, float]:
    """The ``time/`` values a round logs: its duration (s; per 1000 generated steps when it
    generated any), the rounds so far and both step counters."""
    stats: dict[str, float] = {"time/round_s": elapsed}
    if generated:
        stats["time/round_s_per_1k_steps"] = 1000 * elapsed / generated
    stats["time/rounds"] = rounds
    stats["time/total_timesteps"] = num_timesteps
    stats["time/mc_timesteps"] = mc_timesteps
    return stats


def generator_copy(policy: SeqGAILPolicy) -> dict[str, th.Tensor]:
    """A detached copy of the generator's parameters and buffers."""
    return {k: v.detach().clone() for k, v in policy.state_dict().items()}


class BestRound:
    """The round whose generator has the lowest held-out distance metric so far, with a
    copy of that generator (``val_selection``): starts from the generator before the first
    round of a ``learn()`` call (its scores and round number)."""

    def __init__(self, scores: dict[str, float], round: int, policy: SeqGAILPolicy) -> None:
        self.distance = scores["distance_metric"]
        self.round = round
        self.generator = generator_copy(policy)

    def offer(
        self, scores: dict[str, float], round: int, policy: SeqGAILPolicy
    ) -> dict[str, float]:
        """Keep ``policy`` (after ``round``, scoring ``scores``) when it beats the best;
        returns the ``val/`` values to log."""
        if scores["distance_metric"] < self.distance:
            self.distance, self.round = scores["distance_metric"], round
            self.generator = generator_copy(policy)
        return {
            "val/distance_metric": scores["distance_metric"],
            "val/success_rate": scores["success_rate"],
            "val/best_distance_metric": self.distance,
            "val/best_round": self.round,
        }

    def restore(self, policies: Iterable[SeqGAILPolicy], last_round: int) -> int:
        """Load the best generator into ``policies`` unless it is the one after
        ``last_round`` (they hold it already); returns the best round."""
        if self.round != last_round:
            for policy in policies:
                policy.load_state_dict(self.generator)
        return self.round
