"""BC's settings: one frozen, validated :class:`BCConfig` of two parts.

``BC(policy, env, demonstrations, config=BCConfig(...), **settings)`` takes it (or the flat
settings, e.g. ``n_epochs=20``), ``BC.configure(**settings)`` replaces the configurable ones,
a saved model stores it as plain data, and the benchmark's budgets name its fields as they
are (``--budget bc.n_epochs=20``).

>>> BCConfig.from_kwargs(n_epochs=20).training.n_epochs
20
"""

from __future__ import annotations

from dataclasses import dataclass

from seqgail_algo.common.config import ConfigPart, Int, LearnerConfig, Real, setting


@dataclass(frozen=True)
class Training(ConfigPart):
    """The passes over the demonstration pairs."""

    batch_size: int = setting(256, Int(1), "demonstration pairs per gradient step")
    n_epochs: int = setting(50, Int(1), "maximum passes over the training pairs per `learn()`")
    patience: int = setting(
        5,
        Int(1),
        "epochs without a validation-NLL improvement before stopping (the best weights are "
        "restored); ignored without a validation split",
    )
    val_fraction: float = setting(
        0.1,
        Real(0, 1, high_open=True),
        "fraction of *episodes* held out for validation",
        configurable=False,
    )


@dataclass(frozen=True)
class Loss(ConfigPart):
    """What the gradient steps minimise besides the masked NLL."""

    ent_weight: float = setting(
        1e-3, Real(0), "weight of the entropy bonus subtracted from the NLL (nats)"
    )
    l2_weight: float = setting(
        0.0, Real(0), "weight of the sum of squared policy parameters added to the loss"
    )


@dataclass(frozen=True)
class BCConfig(LearnerConfig):
    """Every BC setting, in two parts (see each part's fields)."""

    learner = "BC config"

    training: Training = Training()
    loss: Loss = Loss()


if __name__ == "__main__":
    print(BCConfig.markdown())
