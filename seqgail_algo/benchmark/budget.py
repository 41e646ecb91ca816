"""Training budgets of the benchmark's learned methods, and the two presets."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Budget:
    """How much each learner trains. Unknown keys raise (:meth:`replace`).

    :param bc_epochs: maximum BC epochs over the demonstration pairs (early-stopped).
    :param bc_pairs: if set, BC stops after this many demonstration pairs (None: epochs).
    :param seqgail_pretrain_epochs: maximum MLE pre-training epochs of SeqGAIL / BC-LSTM.
    :param seqgail_timesteps: SeqGAIL adversarial training, generated env steps (the
        Monte-Carlo completions are counted apart and reported).
    :param seqgail_n_rollouts: Monte-Carlo completions per prefix.
    :param seqgail_batch_size: generated paths per SeqGAIL generator update.
    :param gail_timesteps: GAIL generator env steps.
    :param gail_warm_start_epochs: BC warm-start epochs of GAIL's generator (0: none).
    :param ppo_timesteps: PPO / MaskablePPO env steps (on the env reward).
    :param n_envs: parallel envs (in one process) of GAIL's generator and PPO.
    :param fcn_epochs: maximum FCN epochs (early-stopped).
    :param fcn_max_episodes: FCN trains on the first demonstrations only (None: all).
    :param fcn_images: if set, the FCN stops after this many training images.
    :param fcn_bias: fraction of FCN-RRT*'s samples drawn from the FCN map, in [0, 1].
    :param dagger_rounds: DAgger rounds after its BC fit (0: BC alone).
    :param dagger_episodes: learner episodes the expert labels per DAgger round.
    :param shield_margin: the safety layer's margin (``METHOD+shield`` rows), m, >= 0.
    :param shield_lookahead: the safety layer's constant-velocity look-ahead, steps, >= 1.
    """

    bc_epochs: int = 50
    bc_pairs: int | None = None
    seqgail_pretrain_epochs: int = 100
    seqgail_timesteps: int = 20_000
    seqgail_n_rollouts: int = 16
    seqgail_batch_size: int = 32
    gail_timesteps: int = 100_000
    gail_warm_start_epochs: int = 50
    ppo_timesteps: int = 150_000
    n_envs: int = 4
    fcn_epochs: int = 6
    fcn_max_episodes: int | None = None
    fcn_images: int | None = None
    fcn_bias: float = 0.5
    dagger_rounds: int = 4
    dagger_episodes: int = 150
    shield_margin: float = 0.1
    shield_lookahead: int = 2

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "fcn_bias":
                if not isinstance(v, int | float) or not 0 <= v <= 1:
                    raise ValueError(f"fcn_bias must be in [0, 1], got {v!r}")
                continue
            if f.name == "shield_margin":
                if not isinstance(v, int | float) or not 0 <= v < float("inf"):
                    raise ValueError(f"shield_margin must be a finite number >= 0, got {v!r}")
                continue
            optional = f.name in _OPTIONAL
            if v is None and optional:
                continue
            low = 0 if f.name in _MAY_BE_ZERO else 1
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                kind = f"an int >= {low}" + (" or None" if optional else "")
                raise ValueError(f"budget {f.name} must be {kind}, got {v!r}")

    def replace(self, **changes: Any) -> Budget:
        """A copy with ``changes`` (``ValueError`` naming the valid keys for unknown ones)."""
        valid = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - valid)
        if unknown:
            raise ValueError(f"unknown budget key(s) {unknown}; valid: {sorted(valid)}")
        return dataclasses.replace(self, **changes)

    def subset(self, keys: tuple[str, ...]) -> dict[str, Any]:
        """The values of ``keys`` as a dict (what one method's results depend on)."""
        return {k: getattr(self, k) for k in keys}

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


_MAY_BE_ZERO = {"seqgail_timesteps", "gail_warm_start_epochs", "dagger_rounds"}
_OPTIONAL = {"bc_pairs", "fcn_max_episodes", "fcn_images"}
_FLOATS = {"fcn_bias", "shield_margin"}

#: Presets: training budgets, test episodes per set, training seeds and whether the
#: SeqGAIL ablation rows run when no methods are named.
PRESETS: dict[str, dict[str, Any]] = {
    # <= 10 min on 2 cores including training (see the report for the measured time).
    "quick": {
        "budget": Budget(
            bc_epochs=20,
            seqgail_pretrain_epochs=15,
            seqgail_timesteps=4_000,
            seqgail_n_rollouts=8,
            seqgail_batch_size=16,
            gail_timesteps=20_000,
            gail_warm_start_epochs=10,
            ppo_timesteps=20_000,
            fcn_epochs=2,
            fcn_max_episodes=60,
            dagger_rounds=1,
            dagger_episodes=10,
        ),
        "episodes": 20,
        "seeds": (0,),
        "ablations": False,
    },
    "full": {"budget": Budget(), "episodes": 100, "seeds": (0, 1, 2), "ablations": True},
}


def parse_budget(items: list[str], base: Budget) -> Budget:
    """``base`` with ``KEY=VALUE`` overrides (ints, ``none``, or floats for fcn_bias and
    shield_margin)."""
    changes: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--budget takes KEY=VALUE, got {item!r}")
        key = key.strip().replace("-", "_")
        text = text.strip()
        try:
            if text.lower() == "none":
                value: Any = None
            elif key in _FLOATS:
                value = float(text)
            else:
                value = int(text.replace("_", ""))
        except ValueError:
            raise ValueError(f"--budget {key}: {text!r} is not a number") from None
        changes[key] = value
    return base.replace(**changes)
