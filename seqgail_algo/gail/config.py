"""GAIL's settings: one frozen, validated :class:`GAILConfig` of three parts (the generator's
own, SB3's, stay in ``generator_kwargs``; the warm start's BC takes BC's, ``bc_kwargs``).

>>> GAILConfig.from_kwargs(reward="gail").generator_reward.reward
'gail'
"""

from __future__ import annotations

from dataclasses import dataclass

from seqgail_algo.common.config import (
    Choice,
    ConfigPart,
    Int,
    Ints,
    LearnerConfig,
    Real,
    setting,
)

#: The rewards GAIL can give its generator (see :mod:`seqgail_algo.gail.gail`).
REWARD_NAMES = ("airl", "gail", "log_d")


@dataclass(frozen=True)
class Discriminator(ConfigPart):
    """The per-transition discriminator D and its updates."""

    demo_batch_size: int = setting(
        256, Int(1), "expert pairs (and as many generated pairs) per D minibatch"
    )
    n_disc_updates_per_round: int = setting(4, Int(1), "D minibatch updates after each rollout")
    disc_learning_rate: float = setting(
        3e-4, Real(0, low_open=True), "Adam step size of D", configurable=False
    )
    disc_hidden: tuple[int, ...] = setting(
        (256, 256), Ints(1), "D's hidden layer widths", configurable=False
    )
    gradient_penalty: float = setting(
        1.0,
        Real(0),
        "weight of the mean squared input-gradient norm of D's logit at random interpolates of "
        "expert and generated inputs (0 disables it)",
    )


@dataclass(frozen=True)
class Reward(ConfigPart):
    """What the generator is rewarded with."""

    reward: str = setting(
        "airl",
        Choice(REWARD_NAMES),
        '"airl" (log D - log(1 - D)), "gail" (-log(1 - D)) or "log_d" (log D)',
    )


@dataclass(frozen=True)
class WarmStart(ConfigPart):
    """BC on the generator's policy before the first `learn`."""

    bc_warm_start_epochs: int = setting(
        0, Int(0), "epochs of BC on the generator's policy before the first `learn` (0: none)"
    )


@dataclass(frozen=True)
class GAILConfig(LearnerConfig):
    """Every GAIL setting, in three parts (see each part's fields)."""

    learner = "GAIL config"

    discriminator: Discriminator = Discriminator()
    generator_reward: Reward = Reward()
    warm_start: WarmStart = WarmStart()


if __name__ == "__main__":
    print(GAILConfig.markdown())
