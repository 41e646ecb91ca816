"""SeqGAIL's settings: one frozen, validated :class:`SeqGAILConfig` of six parts.

``SeqGAIL(policy, env, demonstrations, config=SeqGAILConfig(...), **settings)`` takes it (or
the flat settings, e.g. ``n_rollouts=4``), ``SeqGAIL.configure(**settings)`` replaces the
configurable ones, a saved model stores it as plain data, and the benchmark's budgets and
``crowdnav tune`` name its fields as they are.

>>> SeqGAILConfig.from_kwargs(n_rollouts=4, lambda_=0.7).rollouts.n_rollouts
4
"""

from __future__ import annotations

from dataclasses import dataclass

from seqgail_algo.common.config import ConfigPart, Flag, Int, LearnerConfig, Real, setting


@dataclass(frozen=True)
class Pretraining(ConfigPart):
    """Maximum-likelihood pre-training of the generator and the discriminator's start."""

    pretrain_batch_size: int = setting(
        32, Int(1), "demonstrations per maximum-likelihood minibatch", configurable=False
    )
    pretrain_epochs: int = setting(
        100, Int(0), "maximum epochs of MLE pre-training (early-stopped)", configurable=False
    )
    pretrain_patience: int = setting(
        5, Int(1), "epochs without a better validation NLL before stopping", configurable=False
    )
    val_fraction: float = setting(
        0.1,
        Real(0, 1, high_open=True),
        "share of demonstrations held out for early stopping",
        configurable=False,
    )
    max_demos: int | None = setting(
        None,
        Int(1, optional=True),
        "use only the first demonstrations (None: all)",
        configurable=False,
    )
    d_pretrain_epochs: int = setting(
        3, Int(0), "discriminator pre-training epochs on fresh negatives"
    )


@dataclass(frozen=True)
class Reward(ConfigPart):
    """How a completed path is scored: ``lambda_ * (D - baseline) + (1 - lambda_) * Q``."""

    lambda_: float = setting(
        0.5, Real(0, 1), "weight of the discriminator in the reward (1 - lambda_ weighs Q)"
    )
    baseline: float = setting(0.5, Real(0, 1), "the constant baseline b subtracted from D")
    invalid_penalty: float = setting(-0.5, Real(), "reward of completed paths that fail refinement")
    refinement: bool = setting(
        True,
        Flag(),
        "penalise invalid completions (collision, steering sharper than `max_turn_deg`, "
        "ending farther than `goal_tolerance` from the goal)",
    )
    q_scale: float = setting(
        1.0, Real(0, low_open=True), "weighted feature-count error at which Q = 1/e"
    )
    max_turn_deg: float = setting(
        150.0,
        Real(0, 180, low_open=True),
        "sharpest allowed turn between consecutive moves, degrees",
    )
    goal_tolerance: float = setting(
        1.0,
        Real(0, low_open=True),
        "farthest allowed end point from the goal for a timed-out path, m",
    )
    path_coef: float = setting(
        0.0,
        Real(0),
        "weight of the path term T = exp(-D(P, P_demo) / path_scale) added to the reward, D "
        "the mean distance of the path's points to the demonstrated path of the same "
        "scenario (0: none, the thesis); CrowdNav only",
    )
    path_scale: float = setting(
        0.5, Real(0, low_open=True), "mean distance to the demonstrated path at which T = 1/e, m"
    )


@dataclass(frozen=True)
class Rollouts(ConfigPart):
    """The Monte-Carlo completions of every prefix."""

    n_rollouts: int = setting(16, Int(1), "Monte-Carlo completions N per prefix (SeqGAN: 16)")
    rollout_workers: int = setting(
        1,
        Int(1),
        "processes the completions on env copies run in (the generic engine; the crowd "
        "tape's batched completions ignore it); the rewards are the same for any number",
    )
    rollout_update_rate: float = setting(
        0.8,
        Real(0, 1),
        "the rollout network follows G as theta_roll <- rate * theta_roll + (1 - rate) * "
        "theta_G after each update",
    )
    monte_carlo: bool = setting(
        True, Flag(), "False gives every step the whole path's reward (ablation)"
    )
    state_baseline: bool = setting(
        True,
        Flag(),
        "train on the advantage R_t - V_t, V_t the value of the state before action t under "
        "the rollout network (its completions), so the gradient credits the action rather "
        "than the state (needs `monte_carlo`)",
    )


@dataclass(frozen=True)
class Shield(ConfigPart):
    """The safety layer inside generation and completions (CrowdNav only)."""

    shield_generation: bool = setting(
        True,
        Flag(),
        "sample generated paths (policy-gradient batches and the discriminator's negatives) "
        "among the safety layer's moves: the states the shielded planner visits",
    )
    shield_rollouts: bool = setting(
        True, Flag(), "the same layer inside the Monte-Carlo completions"
    )
    shield_margin: float = setting(0.1, Real(0), "the layer's margin, m (as `SafetyShield`)")
    shield_lookahead: int = setting(2, Int(1), "the layer's constant-velocity look-ahead, steps")


@dataclass(frozen=True)
class Optimisation(ConfigPart):
    """The adversarial phase's updates of the generator and the discriminator."""

    pg_learning_rate: float = setting(
        1e-4, Real(0, low_open=True), "Adam step size of the policy-gradient updates"
    )
    d_learning_rate: float = setting(
        1e-4, Real(0, low_open=True), "Adam step size of the discriminator"
    )
    batch_size: int = setting(32, Int(1), "paths per generator update and discriminator minibatch")
    g_steps: int = setting(1, Int(1), "generator updates per adversarial round")
    d_steps: int = setting(
        1, Int(0), "discriminator phases per adversarial round (each on fresh negatives)"
    )
    d_epochs: int = setting(3, Int(0), "epochs k of each discriminator phase")
    pg_epochs: int = setting(
        1,
        Int(1),
        "passes of each policy-gradient update over its batch (1: the thesis's REINFORCE "
        "step); more reuse the Monte-Carlo rewards on PPO's clipped surrogate",
    )
    pg_clip: float = setting(
        0.2,
        Real(0, 1, low_open=True, high_open=True),
        "PPO's clip range of the probability ratio (`pg_epochs` > 1)",
    )
    ent_coef: float = setting(0.0, Real(0), "entropy bonus of the policy-gradient loss")
    mle_coef: float = setting(
        0.0,
        Real(0),
        "weight of a maximum-likelihood term on a demonstration minibatch added to every "
        "policy-gradient update (0 in the thesis)",
    )
    normalize_rewards: bool = setting(
        True,
        Flag(),
        "standardise the advantage over each batch before the update (the thesis uses R_t as is)",
    )
    max_grad_norm: float = setting(
        5.0, Real(0, low_open=True), "gradient-norm clip of generator updates (SeqGAN: 5)"
    )
    clip_value: float | None = setting(
        1.0,
        Real(0, low_open=True, none="no clamping"),
        "discriminator weight clamp to [-clip_value, clip_value]",
    )
    val_selection: bool = setting(
        True,
        Flag(),
        "`learn` keeps the round's generator (the pre-training included) whose deterministic "
        "paths in the held-out demonstrations' scenarios are closest to the demonstrated "
        "paths (CrowdNav)",
    )


@dataclass(frozen=True)
class Networks(ConfigPart):
    """The discriminator's size (the generator's is in ``policy_kwargs``, as in SB3)."""

    d_hidden_size: int = setting(
        64, Int(1), "discriminator LSTM units per layer", configurable=False
    )
    d_layers: int = setting(2, Int(1), "discriminator LSTM layers", configurable=False)


@dataclass(frozen=True)
class SeqGAILConfig(LearnerConfig):
    """Every SeqGAIL setting, in six parts (see each part's fields)."""

    learner = "SeqGAIL config"

    pretraining: Pretraining = Pretraining()
    reward: Reward = Reward()
    rollouts: Rollouts = Rollouts()
    shield: Shield = Shield()
    optimisation: Optimisation = Optimisation()
    networks: Networks = Networks()


if __name__ == "__main__":
    print(SeqGAILConfig.markdown())
