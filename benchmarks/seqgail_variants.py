"""SeqGAIL variants against their own pre-training, on validation scenarios (never the test
seeds): what the adversarial phase buys, behind the safety layer.

For each training seed the MLE + discriminator pre-training runs once (that model is the
``bc-lstm`` row); every variant continues from it for the same adversarial budget. All are
played deterministically behind the safety layer on the first ``--episodes`` validation
scenarios and compared with the RRT* expert's paths there.

    python benchmarks/seqgail_variants.py [--seeds 0 1 2] [--timesteps 20000] \\
        [--variants thesis advantage+shield ...] [--set room] [--observation dict]

``--observation dict`` gives both the pre-training and the variants the costmap beside the
vector (``"MultiInputLstmPolicy"``, a CNN over ``--costmap-size`` cells of
``--costmap-resolution`` m); the expert's reference paths are the same.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from torch.nn import functional as F

import crowdnav_env  # noqa: F401
from crowdnav_env.evaluation import compare, play, summarize_comparison
from crowdnav_env.planning import RRTStarExpert
from crowdnav_env.splits import SPLITS
from seqgail_algo import SeqGAIL, shielded
from seqgail_algo.benchmark.sets import DEFAULT_SETS, TEST_SETS
from seqgail_algo.common.demonstrations import pad_episodes

#: name -> SeqGAIL attributes set on the pre-trained model before its adversarial phase.
VARIANTS: dict[str, dict[str, Any]] = {
    "thesis": {
        "state_baseline": False,
        "shield_generation": False,
        "shield_rollouts": False,
        "normalize_rewards": False,
    },
    "thesis normalized": {
        "state_baseline": False,
        "shield_generation": False,
        "shield_rollouts": False,
        "normalize_rewards": True,
    },
    "advantage+shield": {"normalize_rewards": False},
    "advantage+shield normalized": {},  # the defaults
    "advantage+shield normalized, last round": {"val_selection": False},
    "advantage+shield lr3e-4": {"normalize_rewards": False, "pg_learning_rate": 3e-4},
    "advantage+shield lr1e-3": {"normalize_rewards": False, "pg_learning_rate": 1e-3},
    "advantage+shield Q only": {"normalize_rewards": False, "lambda_": 0.0},
    "advantage+shield normalized mle0.3": {"mle_coef": 0.3},
    "advantage+shield normalized mle1": {"mle_coef": 1.0},
    # the path term: closeness to the scenario's demonstrated path added to the reward
    "advantage+shield normalized path1": {"path_coef": 1.0},
    "advantage+shield normalized path3": {"path_coef": 3.0},
    # a discriminator that tells generated paths apart before the adversarial phase: 27 more
    # pre-training epochs (after the defaults' 3) and rounds at 10x its learning rate
    "advantage+shield normalized strongD": {"d_learning_rate": 1e-3, "d_pretrain_epochs": 27},
    # fewer Monte-Carlo completions per prefix (the defaults' N = 16): the completions are
    # most of a round's cost, and two N = 16 estimates of R_t correlate at 0.98
    "advantage+shield normalized N4": {"n_rollouts": 4},
    "advantage+shield normalized N8": {"n_rollouts": 8},
}
KEYS = ("success_rate", "collision_rate", "mean_distance_metric", "mean_feature_count_error")


def validation_runs(env: gym.Env, episodes: int) -> tuple[list[int], list]:
    """The first ``episodes`` validation scenario seeds and the RRT* expert's runs there (the
    reference of :func:`evaluate`)."""
    seeds = [SPLITS["validation"].start + i for i in range(episodes)]
    return seeds, play(env, RRTStarExpert(env), seeds)


def evaluate(model: SeqGAIL, env: gym.Env, seeds: list[int], expert: list) -> dict[str, float]:
    """The model behind the safety layer on ``seeds``, against the expert's runs."""
    s = summarize_comparison(compare(play(env, shielded(model, env), seeds), expert))
    return {k: round(s[k], 4) for k in KEYS}


def drift(model: SeqGAIL, base: SeqGAIL) -> dict[str, float]:
    """How far the adversarial phase moved the generator from its pre-training, on the
    held-out demonstrations: mean KL(pre-trained || trained) per step, and both accuracies."""
    val = model.prepare().val
    batch = pad_episodes(val, int(model.action_space.n), model.policy.mask_slice)
    with th.no_grad():
        new = F.log_softmax(model.policy.sequence_logits(batch.observations, batch.masks), -1)
        old = F.log_softmax(base.policy.sequence_logits(batch.observations, batch.masks), -1)
    v = batch.valid
    kl = (old.exp() * (old - new)).sum(-1)[v].mean()

    def acc(logp: th.Tensor) -> float:
        return float((logp.argmax(-1) == batch.actions)[v].float().mean())

    return {
        "kl_to_pretrained": round(float(kl), 4),
        "val_accuracy": round(acc(new), 4),
        "val_accuracy_pretrained": round(acc(old), 4),
    }


def parse_args() -> argparse.Namespace:
    """The command line (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--set", default="room", choices=sorted(DEFAULT_SETS), help="benchmark set (CrowdNav)"
    )
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds")
    p.add_argument("--timesteps", type=int, default=20_000, help="adversarial env steps")
    p.add_argument("--episodes", type=int, default=100, help="validation scenarios")
    p.add_argument(
        "--variants",
        nargs="*",
        default=list(VARIANTS),
        choices=list(VARIANTS),
        help="variants after the bc-lstm row (none: the pre-training only)",
    )
    p.add_argument("--demos", help="another dataset of the set's env (default: the shipped one)")
    p.add_argument("--out", type=Path, help="append one JSON line per result here")
    p.add_argument("--observation", default="flat", choices=("flat", "dict"))
    p.add_argument("--costmap-size", type=int, default=16, help="cells (dict observations)")
    p.add_argument("--costmap-resolution", type=float, default=0.4, help="m per cell (dict)")
    p.add_argument(
        "--cost-to-go", action="store_true", help="the goal-distance slots (cost_to_go=True)"
    )
    p.add_argument(
        "--predicted-gaps", action="store_true", help="the people-gap slots (predicted_gaps=True)"
    )
    p.add_argument("--gap-lookahead", type=int, default=2, help="their look-ahead, steps")
    return p.parse_args()


def envs(args: argparse.Namespace, env_id: str) -> tuple[gym.Env, gym.Env, str]:
    """The plain env (the expert's), the models' env with the observation ``args`` asks for,
    and the policy for it."""
    flat = gym.make(env_id)
    view: dict[str, Any] = {"cost_to_go": args.cost_to_go, "predicted_gaps": args.predicted_gaps}
    if args.predicted_gaps:
        view["gap_lookahead"] = args.gap_lookahead
    env, policy = gym.make(env_id, **view), "MlpLstmPolicy"
    if args.observation == "dict":
        view |= dict(costmap_size=args.costmap_size, costmap_resolution=args.costmap_resolution)
        env, policy = gym.make(env_id, observation="dict", **view), "MultiInputLstmPolicy"
    return flat, env, policy


def emit(row: dict[str, Any], out: Path | None) -> None:
    """Prints ``row`` as a JSON line, and appends it to ``out`` when given."""
    print(json.dumps(row), flush=True)
    if out:
        with out.open("a") as f:
            f.write(json.dumps(row) + "\n")


def row_head(args: argparse.Namespace, demos: str, variant: str, seed: int) -> dict[str, Any]:
    """The identifying fields of a result row."""
    row = {"set": args.set, "demos": demos, "obs": args.observation}
    row |= {
        "cost_to_go": args.cost_to_go,
        "gaps": args.predicted_gaps,
        "gap_lookahead": args.gap_lookahead if args.predicted_gaps else None,
        "variant": variant,
        "seed": seed,
    }
    return row


def run_variant(
    name: str, path: Path, base: SeqGAIL, env: gym.Env, demos: str, timesteps: int
) -> tuple[SeqGAIL, dict[str, Any]]:
    """Variant ``name`` continued from the pre-trained model saved at ``path`` (``base``) for
    ``timesteps`` adversarial steps; its training statistics and drift from ``base``."""
    model = SeqGAIL.load(path, env=env, demonstrations=demos, device="cpu")
    model.configure(**VARIANTS[name])
    t0 = time.perf_counter()
    if "d_pretrain_epochs" in VARIANTS[name]:  # more D pre-training first
        model.pretrain_discriminator()
    model.learn(timesteps)
    train_s = time.perf_counter() - t0
    extra: dict[str, Any] = {
        "train_s": round(train_s, 1),
        "mc_steps": model.mc_timesteps,
    }
    extra |= {"selected_round": model.selected_round, "rounds": model._rounds}
    extra |= drift(model, base)
    return model, extra


def run_seed(
    args: argparse.Namespace,
    seed: int,
    setup: tuple[gym.Env, str, str],
    validation: tuple[list[int], list],
    tmp: str,
) -> None:
    """The pre-training of training seed ``seed`` and every variant from it, each evaluated
    on the ``validation`` (seeds, expert runs) and emitted; ``setup`` is (env, policy,
    demonstrations), ``tmp`` a directory for the pre-trained model."""
    env, policy, demos = setup
    seeds, expert = validation
    t0 = time.perf_counter()
    base = SeqGAIL(policy, env, demos, seed=seed).learn(0)
    path = Path(tmp) / f"pretrained{seed}.zip"
    base.save(path)
    row = row_head(args, demos, "bc-lstm", seed)
    result = evaluate(base, env, seeds, expert) | {"train_s": time.perf_counter() - t0}
    emit(row | result, args.out)
    for name in args.variants:
        model, extra = run_variant(name, path, base, env, demos, args.timesteps)
        row = row_head(args, demos, name, seed)
        emit(row | evaluate(model, env, seeds, expert) | extra, args.out)


def main() -> None:
    args = parse_args()
    th.set_num_threads(1)
    tset = TEST_SETS[args.set]
    demos = args.demos or tset.demos
    flat, env, policy = envs(args, tset.env_id)
    t0 = time.perf_counter()
    seeds, expert = validation_runs(flat, args.episodes)
    print(f"expert on {len(seeds)} validation scenarios: {time.perf_counter() - t0:.0f} s")
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            run_seed(args, seed, (env, policy, demos), (seeds, expert), tmp)
    print(f"done; numpy {np.__version__}, torch {th.__version__}")


if __name__ == "__main__":
    main()
