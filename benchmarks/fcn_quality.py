"""FCN baseline quality: train on a shipped RRT* dataset, evaluate on test scenario seeds.

For each dataset: train :class:`seqgail_algo.fcn.FCN` (wall time reported), then play the
first ``--episodes`` test seeds with the FCN's greedy following (pure, and with the
costmap-based person clearance check), the FCN-biased RRT* (:class:`FCNRRTStarExpert`),
a random masked policy and the RRT* expert itself.
A goal-greedy policy with the same clearance check shows what the learned map adds. Prints
success / human / obstacle / timeout rates and the thesis's distance metric mu
(m) between each policy's executed path and the expert's on the same seed.

    python benchmarks/fcn_quality.py [--datasets crowdnav/room/rrtstar-v0] [--episodes 100]
        [--epochs 6] [--threads 1] [--save fcn_room.pt]
"""

from __future__ import annotations

import argparse
import copy
import platform
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

OUTCOMES = ("success", "human", "obstacle", "timeout")


def play(env: gym.Env, seed: int, act: Callable[[Any], int]) -> tuple[str, np.ndarray]:
    """One episode on scenario ``seed``: its outcome and the robot's path (T + 1, 2)."""
    from crowdnav_env.env import unwrapped_crowdnav

    obs, _ = env.reset(seed=seed, options={"scenario_seed": seed})
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        if terminated or truncated:
            break
    m = info["episode_metrics"]
    outcome = "success" if m["success"] else (m["collision"] or "timeout")
    return outcome, unwrapped_crowdnav(env).robot_path


def goal_greedy(model: Any, obs: Any) -> int:
    """The allowed move with the most progress to the goal among those with 0.05 m clearance
    (the FCN policy without the network: what the learned map adds is the difference)."""
    n = len(model.lattice)
    d = float(obs["vector"][0])
    progress = d - np.hypot(d - model.lattice[:, 0], model.lattice[:, 1])
    allowed = obs["vector"][-n:] > 0.5
    safe = allowed & (model.clearances(obs)[0] >= 0.05)
    score = np.where(safe if safe.any() else allowed, progress, -np.inf)
    score[-1] = -np.inf  # stay only when no move is left
    return int(np.argmax(score)) if np.isfinite(score).any() else n - 1


def evaluate(dataset_id: str, episodes: int, epochs: int, save: str | None) -> None:
    """Train on ``dataset_id`` and print the table for its env on the first test seeds."""
    import crowdnav_env
    from crowdnav_env.datasets import dataset_info, load_demonstrations
    from crowdnav_env.env import unwrapped_crowdnav
    from crowdnav_env.metrics import distance_metric
    from crowdnav_env.planning import RRTStarExpert
    from seqgail_algo.fcn import FCN, FCNRRTStarExpert

    info = dataset_info(load_demonstrations(dataset_id))
    env = gym.make(info["env_id"], observation="dict", **info["env_kwargs"])
    model = FCN(env, demonstrations=dataset_id, n_epochs=epochs, seed=0)
    t0 = time.perf_counter()
    model.learn()
    wall = time.perf_counter() - t0
    n_img = model.n_training_images
    last = model.history[-1]
    print(
        f"\n{dataset_id} ({info['env_id']}): trained on {n_img} images in {wall:.1f} s "
        f"({len(model.history)} epochs, best val loss "
        f"{min(h['val_loss'] for h in model.history):.4f}, last train loss "
        f"{last['train_loss']:.4f})"
    )
    if save:
        model.save(save)
    safe = copy.copy(model)  # shares the network; only the action choice differs
    safe.configure(safety_margin=0.05)
    seeds = list(crowdnav_env.SPLITS["test"][:episodes])
    expert = RRTStarExpert(env)

    def expert_act(obs: Any) -> int:
        return int(expert.predict(obs)[0])

    expert_paths, expert_outcomes = [], []
    t1 = time.perf_counter()
    for s in seeds:
        expert.reset(env)
        o, p = play(env, s, expert_act)
        expert_outcomes.append(o)
        expert_paths.append(p)
    expert_time = time.perf_counter() - t1
    rng = np.random.default_rng(0)
    mask = unwrapped_crowdnav(env).mask_slice
    fcn_rrt = FCNRRTStarExpert(model, env, fcn_bias=0.5)

    def fcn_rrt_act(obs: Any) -> int:
        return int(fcn_rrt.predict(obs)[0])

    policies: dict[str, tuple[Callable[[Any], int], Callable[[], None] | None]] = {
        "FCN greedy": (lambda obs: int(model.predict(obs)[0]), None),
        "FCN greedy + clearance 0.05 m": (lambda obs: int(safe.predict(obs)[0]), None),
        "goal-greedy + clearance 0.05 m": (lambda obs: goal_greedy(safe, obs), None),
        "random masked": (
            lambda obs: int(rng.choice(np.flatnonzero(obs["vector"][mask] > 0.5))),
            None,
        ),
        "FCN-RRT* (fcn_bias 0.5)": (fcn_rrt_act, lambda: fcn_rrt.reset(env)),
    }
    rows = []
    for name, (act, reset) in policies.items():
        t1 = time.perf_counter()
        outcomes, mus = [], []
        for s, ref in zip(seeds, expert_paths, strict=True):
            if reset is not None:
                reset()
            o, p = play(env, s, act)
            outcomes.append(o)
            mus.append(distance_metric(p, ref))
        rows.append((name, outcomes, np.asarray(mus), time.perf_counter() - t1))
    rows.append(("RRT* expert", expert_outcomes, np.zeros(len(seeds)), expert_time))
    head = " ".join(f"{k:>9}" for k in OUTCOMES)
    print(f"{'policy':<32} {head}   mu mean  mu median  play s")
    for name, outcomes, mu, play_time in rows:
        rates = " ".join(f"{outcomes.count(k) / len(outcomes):>9.1%}" for k in OUTCOMES)
        print(f"{name:<32} {rates}   {mu.mean():7.3f}  {np.median(mu):9.3f}  {play_time:6.1f}")
    print(
        f"({len(seeds)} test seeds from {seeds[0]}; mu = distance metric to the expert's path, m)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", nargs="+", default=["crowdnav/room/rrtstar-v0"])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--epochs", type=int, default=6)
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--save", default=None, help="save the (last) trained model here")
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    print(
        f"machine: {platform.machine()}, python {platform.python_version()}, "
        f"torch {th.__version__}, {args.threads} thread(s)"
    )
    for dataset_id in args.datasets:
        evaluate(dataset_id, args.episodes, args.epochs, args.save)


if __name__ == "__main__":
    main()
