"""DAgger's settings: one frozen, validated :class:`DAggerConfig` (its BC fits take BC's own,
``bc_kwargs``, :class:`~seqgail_algo.bc.config.BCConfig`).

>>> DAggerConfig.from_kwargs(rounds=2).labelling.rounds
2
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from seqgail_algo.common.config import ConfigPart, Int, LearnerConfig, setting

#: Scenario seeds each training seed's rounds may use (training split, apart per seed).
SEEDS_PER_TRAINING_SEED = 10_000


@dataclass(frozen=True)
class Labelling(ConfigPart):
    """The rounds of (play the learner, label its states, retrain)."""

    rounds: int = setting(4, Int(0), "rounds of (play the learner, label its states, retrain)")
    episodes_per_round: int = setting(
        150,
        Int(1),
        "learner episodes the expert labels per round, on training-split scenario seeds the "
        "shipped datasets do not use",
    )


@dataclass(frozen=True)
class DAggerConfig(LearnerConfig):
    """Every DAgger setting."""

    learner = "DAgger config"

    labelling: Labelling = Labelling()

    def joint_errors(self) -> Iterator[str]:
        n = self.labelling.rounds * self.labelling.episodes_per_round
        if isinstance(n, int) and n > SEEDS_PER_TRAINING_SEED:
            yield (
                f"rounds * episodes_per_round must be <= {SEEDS_PER_TRAINING_SEED} (scenario "
                f"seeds per training seed), got {n}"
            )


if __name__ == "__main__":
    print(DAggerConfig.markdown())
