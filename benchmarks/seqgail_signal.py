"""Does SeqGAIL's step reward credit the expert's choice? R_t and the advantage R_t - V_t.

After MLE and discriminator pre-training on the room's shipped demonstrations, a batch of
paths is generated in training scenarios. The RRT* expert is asked at every generated state
(a fresh plan from that state) which point it would pick. For each way of scoring the steps
the script prints the correlation of the step score with "the chosen point is the expert's"
(and "within one heading of it"), over all steps and within a path (per-path means
removed), plus the completions' penalty rate and the share of prefixes whose every
completion failed:

- ``R``: the thesis's R_t, completions by the unshielded rollout network;
- ``R, shielded``: R_t with the safety layer inside the completions;
- ``A`` / ``A, shielded``: the advantage R_t - V_t (V_t = R_{t-1}; the start completed too);
- ``D prefix`` / ``dD prefix``: the discriminator's logit of each prefix and its increment.

Last, the oracle question: at the states where the generated action is not the expert's, is
Q(s, expert's action) above Q(s, generated action) (``TapeRollouts.action_values``)? For the
whole reward, each of its parts alone, Q with ``q_mode="cost"`` alone and in the reward,
and the path term (``path_coef``) alone and added. ``--greedy-completions`` asks it of one
argmax completion per action instead of N sampled ones. ``--step-discriminator PATHS`` also
asks it of a per-step MLP D(s, a) trained to tell the demonstrations' (state, action) pairs
from those of PATHS generated paths, and of the generator's own logits.

    python benchmarks/seqgail_signal.py [--paths 24] [--n 16] [--seed 0] [--shield-generation]
        [--greedy-completions] [--step-discriminator 200]
"""

from __future__ import annotations

import argparse
import platform
import time
from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

import crowdnav_env  # noqa: F401
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.metrics import within_one_heading
from crowdnav_env.planning import RRTStarExpert
from seqgail_algo import SeqGAIL
from seqgail_algo.seqgail.data import TrainingData
from seqgail_algo.seqgail.rewards import RewardConfig
from seqgail_algo.seqgail.rollouts import GeneratedPaths, TapeRollouts


def expert_choices(env: gym.Env, paths: GeneratedPaths, seeds: list[int]) -> list[np.ndarray]:
    """The expert's action at every state of every path (the path replayed in ``env``)."""
    out = []
    for r, seed in enumerate(seeds):
        env.reset(seed=seed, options={"scenario_seed": seed})
        n = int(paths.lengths[r])
        labels = np.empty(n, dtype=np.int64)
        for t in range(n):
            expert = RRTStarExpert(env, seed=0)
            labels[t] = expert.act(env)
            env.step(int(paths.actions[r, t]))
        out.append(labels)
    return out


def step_discriminator(
    demos: list, generated: GeneratedPaths, n_actions: int, epochs: int, seed: int
) -> tuple[th.nn.Module, float, float]:
    """A per-step discriminator: an MLP D(s, a) trained (Adam, BCE, balanced batches) to tell
    the demonstrations' (state, action) pairs from the generated paths'. Returns it and its
    accuracy on held-out expert / generated pairs (a tenth of each)."""
    obs_e = np.concatenate([d.observations[:-1] for d in demos]).astype(np.float32)
    act_e = np.concatenate([d.actions for d in demos])
    valid = generated.valid.numpy()
    obs_g = generated.observations.numpy()[valid]
    act_g = generated.actions.numpy()[valid]
    rng = np.random.default_rng(seed)
    th.manual_seed(seed)

    def split(n: int) -> tuple[np.ndarray, np.ndarray]:
        order = rng.permutation(n)
        return order[n // 10 :], order[: n // 10]

    (tr_e, te_e), (tr_g, te_g) = split(len(act_e)), split(len(act_g))
    net = th.nn.Sequential(
        th.nn.Linear(obs_e.shape[1] + n_actions, 128),
        th.nn.ReLU(),
        th.nn.Linear(128, 128),
        th.nn.ReLU(),
        th.nn.Linear(128, 1),
    )
    opt = th.optim.Adam(net.parameters(), lr=1e-3)

    def inputs(obs: np.ndarray, act: np.ndarray) -> th.Tensor:
        one_hot = th.nn.functional.one_hot(th.as_tensor(act), n_actions).float()
        return th.cat([th.as_tensor(obs), one_hot], -1)

    for _ in range(epochs):
        for _ in range(max(len(tr_e), len(tr_g)) // 256):
            e, g = rng.choice(tr_e, 256), rng.choice(tr_g, 256)
            x = th.cat([inputs(obs_e[e], act_e[e]), inputs(obs_g[g], act_g[g])])
            y = th.cat([th.ones(256), th.zeros(256)])
            loss = th.nn.functional.binary_cross_entropy_with_logits(net(x).squeeze(-1), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
    with th.no_grad():
        acc_e = float((net(inputs(obs_e[te_e], act_e[te_e])) > 0).float().mean())
        acc_g = float((net(inputs(obs_g[te_g], act_g[te_g])) <= 0).float().mean())
    return net, acc_e, acc_g


def correlations(score: np.ndarray, hit: np.ndarray, path: np.ndarray) -> tuple[float, float]:
    """(overall, within-path) Pearson correlation of step scores with a 0/1 outcome."""
    overall = float(np.corrcoef(score, hit)[0, 1])
    s, h = score.astype(float).copy(), hit.astype(float).copy()
    for p in np.unique(path):
        k = path == p
        s[k] -= s[k].mean()
        h[k] -= h[k].mean()
    within = float(np.corrcoef(s, h)[0, 1]) if s.std() > 0 and h.std() > 0 else float("nan")
    return overall, within


def generate(
    model: SeqGAIL, data: Any, idx: np.ndarray, gen: th.Generator, layer: Any
) -> GeneratedPaths:
    """Paths in the scenarios of training demonstrations ``idx``, sampled with ``gen`` by
    the generator (behind ``layer`` when not None), as the adversarial phase makes them."""
    return data.engine.generate(model.policy, model.discriminator, idx, generator=gen, shield=layer)


def step_oracle(
    model: SeqGAIL,
    data: Any,
    paths: GeneratedPaths,
    states: tuple[np.ndarray, np.ndarray],
    choices: tuple[np.ndarray, np.ndarray],
    gen: th.Generator,
    layer: Any,
    n_paths: int,
    seed: int,
) -> None:
    """The oracle question of a per-step D(s, a) (:func:`step_discriminator`, its negatives
    ``n_paths`` paths generated as the adversarial phase generates), and of the generator's
    own logits, at ``states`` (path rows, steps) of ``paths`` between ``choices`` (the
    expert's actions, the generated ones)."""
    t0 = time.perf_counter()
    idx = np.random.default_rng(seed + 2).integers(0, len(data.train), n_paths)
    negatives = generate(model, data, idx, gen, layer)
    n = int(model.action_space.n)
    net, acc_e, acc_g = step_discriminator(data.train, negatives, n, 30, seed)
    obs = paths.observations[states]
    with th.no_grad():
        hot = th.nn.functional.one_hot
        score = [
            net(th.cat([obs, hot(th.as_tensor(a), n).float()], -1)).squeeze(-1).numpy()
            for a in choices
        ]
        logits = model.policy.sequence_logits(paths.observations)[states]
    gap = score[0] - score[1]
    own = logits.gather(1, th.as_tensor(np.stack(choices, 1)))
    own_gap = (own[:, 0] - own[:, 1]).numpy()
    print(
        f"per-step D(s, a) on {int(negatives.valid.sum())} generated steps "
        f"({time.perf_counter() - t0:.0f} s; held-out accuracy {acc_e:.2f} expert, "
        f"{acc_g:.2f} generated), at the {len(gap)} states where they differ:"
    )
    for name, g in (("D(s, a) logit", gap), ("generator logit", own_gap)):
        print(
            f"  {name:<18} {g.mean():+.3f} +- {g.std() / np.sqrt(len(g)):.3f} (SE), "
            f"expert better on {(g > 0).mean():.2f}",
            flush=True,
        )


def parse_args() -> argparse.Namespace:
    """The command line (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--paths", type=int, default=24, help="generated paths")
    p.add_argument("--n", type=int, default=16, help="completions per prefix (N)")
    p.add_argument("--seed", type=int, default=0, help="training seed")
    p.add_argument("--demos", default="crowdnav/room/rrtstar-v0", help="dataset id")
    p.add_argument("--env", default="CrowdNav-v0", help="env id of the dataset")
    p.add_argument(
        "--shield-generation", action="store_true", help="generate the paths behind the layer"
    )
    p.add_argument(
        "--path-coef", type=float, default=0.5, help="path term weight of 'reward + path'"
    )
    p.add_argument(
        "--greedy-completions",
        action="store_true",
        help="the oracle question with one deterministic (argmax) completion per action",
    )
    p.add_argument(
        "--step-discriminator",
        type=int,
        default=0,
        metavar="PATHS",
        help="also ask it of a per-step D(s, a) trained on this many generated paths",
    )
    p.add_argument("--d-lr", type=float, default=1e-4, help="discriminator learning rate")
    p.add_argument("--d-epochs", type=int, default=3, help="discriminator pre-training epochs")
    return p.parse_args()


def pretrained(args: argparse.Namespace, env: gym.Env) -> tuple[SeqGAIL, TrainingData]:
    """SeqGAIL after MLE and discriminator pre-training on ``args.demos``, and its data;
    prints the time and D's accuracies."""
    t0 = time.perf_counter()
    model = SeqGAIL(
        "MlpLstmPolicy",
        env,
        args.demos,
        seed=args.seed,
        d_learning_rate=args.d_lr,
        d_pretrain_epochs=args.d_epochs,
    )
    data = model.prepare()
    model.pretrain_generator(data.train, data.val)
    d_stats = model.pretrain_discriminator(data)
    print(
        f"pre-training {time.perf_counter() - t0:.0f} s; D accuracy on demonstrations "
        f"{d_stats['d_pretrain/accuracy_expert']:.2f}, on generated paths "
        f"{d_stats['d_pretrain/accuracy_generated']:.2f}",
        flush=True,
    )
    return model, data


@dataclass(frozen=True)
class Labelled:
    """Generated paths and, at their valid steps (in row-major order), the expert's choice."""

    paths: GeneratedPaths
    valid: np.ndarray  # (B, L) the paths' valid steps
    acts: np.ndarray  # the generated actions
    expert: np.ndarray  # the expert's
    path_of: np.ndarray  # the path of each step
    hit: np.ndarray  # the generated action is the expert's
    near: np.ndarray  # within one heading of it


def labelled_paths(
    args: argparse.Namespace,
    model: SeqGAIL,
    data: TrainingData,
    gen: th.Generator,
    layer: Any,
    env: gym.Env,
) -> Labelled:
    """``args.paths`` paths generated (behind ``layer`` when not None) in distinct training
    scenarios and labelled by the expert (a fresh ``args.env``; ``env`` gives the action
    lattice); prints the labelling time and the hit rates."""
    idx = np.random.default_rng(args.seed).choice(len(data.train), args.paths, replace=False)
    paths = generate(model, data, idx, gen, layer)
    seeds = [int(data.train[int(i)].seed) for i in paths.demo_index]  # type: ignore[arg-type]
    t1 = time.perf_counter()
    labels = expert_choices(gym.make(args.env), paths, seeds)
    print(f"expert labels of {sum(map(len, labels))} states {time.perf_counter() - t1:.0f} s")
    valid = paths.valid.numpy()
    acts = paths.actions.numpy()[valid]
    expert = np.concatenate(labels)
    path_of = np.nonzero(valid)[0]
    cfg = unwrapped_crowdnav(env).config
    hit = acts == expert
    near = within_one_heading(acts, expert, cfg.n_headings, cfg.n_actions)
    print(f"generated actions: {hit.mean():.2f} exact, {near.mean():.2f} within one heading")
    return Labelled(paths, valid, acts, expert, path_of, hit, near)


def print_prefix_scores(model: SeqGAIL, lab: Labelled) -> None:
    """The score table's header, and its rows of D's logit of every prefix and of its
    increments (a dense step score)."""
    print(
        f"{'score':<14}{'r exact':>9}{'within':>8}{'r near':>8}{'within':>8}"
        f"{'penalty':>9}{'all-failed':>11}{'std':>7}{'mc s':>7}"
    )
    paths, valid = lab.paths, lab.valid
    with th.no_grad():  # D's logit of every prefix: its increments are a dense step score
        d = model.discriminator
        h, _ = d.core.states_along(d.inputs(paths.observations, paths.actions))
        logits = d.head(h[:, -1]).squeeze(-1).T.numpy()  # (B, L): after action t
    prev = np.concatenate([np.zeros((len(logits), 1)), logits[:, :-1]], axis=1)
    for name, score in (("D prefix", logits[valid]), ("dD prefix", (logits - prev)[valid])):
        c_hit, w_hit = correlations(score, lab.hit, lab.path_of)
        c_near, w_near = correlations(score, lab.near, lab.path_of)
        print(f"{name:<14}{c_hit:>9.2f}{w_hit:>8.2f}{c_near:>8.2f}{w_near:>8.2f}")


def print_step_rewards(
    model: SeqGAIL, data: TrainingData, lab: Labelled, n: int, gen: th.Generator, shield: Any
) -> None:
    """The score table's rows of R_t and of the advantage R_t - V_t (``n`` completions),
    without and with ``shield`` inside the completions."""
    valid = lab.valid
    for shielded in (False, True):
        t2 = time.perf_counter()
        scored = data.engine.step_rewards(
            lab.paths,
            model.rollout_policy,
            model.discriminator,
            n,
            generator=gen,
            shield=shield if shielded else None,
            state_values=True,
        )
        mc_s = time.perf_counter() - t2
        assert scored.values is not None
        r = scored.rewards.numpy()[valid]
        a = r - scored.values.numpy()[valid]
        tag = ", shielded" if shielded else ""
        for name, score in ((f"R{tag}", r), (f"A{tag}", a)):
            c_hit, w_hit = correlations(score, lab.hit, lab.path_of)
            c_near, w_near = correlations(score, lab.near, lab.path_of)
            print(
                f"{name:<14}{c_hit:>9.2f}{w_hit:>8.2f}{c_near:>8.2f}{w_near:>8.2f}"
                f"{scored.invalid_rate:>9.2f}{scored.all_failed_rate:>11.2f}"
                f"{score.std():>7.2f}{mc_s:>7.1f}",
                flush=True,
            )


def reward_parts(full: RewardConfig, path_coef: float) -> dict[str, RewardConfig]:
    """The rewards of the oracle question: the whole reward (``full``) and its parts."""
    return {
        "reward": full,
        "D only": replace(full, lambda_=1.0, refinement=False),
        "Q only": replace(full, lambda_=0.0, refinement=False),
        # Q of the expert's cost above the demonstration's only (q_mode="cost")
        "Q cost only": replace(full, lambda_=0.0, refinement=False, q_mode="cost"),
        "reward, Q cost": replace(full, q_mode="cost"),
        "refinement only": replace(full, lambda_=0.0, q_scale=1e12),
        # the path term T (closeness to the scenario's demonstrated path), alone and added
        "path only": replace(full, lambda_=0.0, q_scale=1e12, refinement=False, path_coef=1.0),
        f"reward + path {path_coef:g}": replace(full, path_coef=path_coef),
    }


def rollout_horizon(env: gym.Env, env_id: str) -> int:
    """The env's ``max_episode_steps`` (the rollouts' horizon)."""
    spec = env.spec
    if spec is None or spec.max_episode_steps is None:
        raise ValueError(f"{env_id} has no max_episode_steps (the rollouts' horizon)")
    return spec.max_episode_steps


def print_oracle(
    args: argparse.Namespace,
    model: SeqGAIL,
    data: TrainingData,
    lab: Labelled,
    parts: dict[str, RewardConfig],
    shield: Any,
    engine_of: tuple[Any, int],
) -> None:
    """Q(s, expert's action) - Q(s, generated action) at the states where they differ, for
    each reward of ``parts``, without and with ``shield`` in the completions; ``engine_of``
    is the (env config, horizon) of the rollouts."""
    config, horizon = engine_of
    rows, ts = np.nonzero(lab.valid)
    differ = ~lab.hit
    print(f"Q(expert) - Q(generated) at the {int(differ.sum())} states where they differ:")
    for shielded in (False, True):
        layer = shield if shielded else None
        for part, reward in parts.items():
            engine = TapeRollouts(config, horizon, data.train, reward)
            q = [
                engine.action_values(
                    lab.paths,
                    rows[differ],
                    ts[differ],
                    a,
                    model.rollout_policy,
                    model.discriminator,
                    1 if args.greedy_completions else args.n,
                    deterministic=args.greedy_completions,
                    generator=th.Generator().manual_seed(args.seed + 1),
                    shield=layer,
                )
                for a in (lab.expert[differ], lab.acts[differ])
            ]
            gap = q[0] - q[1]
            lo, hi = reward.bounds
            print(
                f"  {part:<18}{' shielded' if shielded else '         '} "
                f"{gap.mean():+.3f} +- {gap.std() / np.sqrt(len(gap)):.3f} (SE), "
                f"expert better on {(gap > 0).mean():.2f}, equal on {(gap == 0).mean():.2f}, "
                f"|gap| {np.abs(gap).mean():.3f} (reward range {hi - lo:.2f})",
                flush=True,
            )


def main() -> None:
    args = parse_args()
    th.set_num_threads(1)
    env = gym.make(args.env)
    model, data = pretrained(args, env)
    shield = model.safety_shield
    gen_layer = shield if args.shield_generation else None
    gen = th.Generator().manual_seed(args.seed)
    lab = labelled_paths(args, model, data, gen, gen_layer, env)
    print_prefix_scores(model, lab)
    print_step_rewards(model, data, lab, args.n, gen, shield)
    # The oracle question: at the states where the generator's action is not the expert's,
    # is Q(s, expert's action) above Q(s, generated action)? N completions each, under the
    # same random numbers; for the whole reward and for each of its parts alone.
    parts = reward_parts(model.reward_config, args.path_coef)
    if args.step_discriminator:
        rows, ts = np.nonzero(lab.valid)
        differ = ~lab.hit
        differing = (rows[differ], ts[differ]), (lab.expert[differ], lab.acts[differ])
        step_oracle(
            model, data, lab.paths, *differing, gen, gen_layer, args.step_discriminator, args.seed
        )
    config = unwrapped_crowdnav(env).config
    print_oracle(args, model, data, lab, parts, shield, (config, rollout_horizon(env, args.env)))
    print(f"machine: {platform.machine()}, {platform.python_version()}, torch {th.__version__}")


if __name__ == "__main__":
    main()
