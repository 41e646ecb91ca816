"""How well do the BC and GAIL baselines imitate the RRT* expert in the room?

Trains on the shipped ``crowdnav/room/rrtstar-v0`` demonstrations (200 episodes):

* BC: ``MaskableActorCriticPolicy`` MLP, masked NLL, up to ``--bc-epochs`` epochs with early
  stopping on a 10 % validation split;
* GAIL: ``MaskablePPO`` generator (4 envs, n_steps=256, batch_size=256, SB3 defaults
  otherwise), ``--gail-steps`` env steps, without and with a BC warm start;

then evaluates each (deterministic, action masks) on the first ``--n-test`` test scenarios of
``CrowdNav-v0`` (``SPLITS["test"].start + i``), beside the uniform random masked policy, and
prints success / collision / timeout rates with wall times. 1 torch thread.

    nice -n 10 python benchmarks/baselines_quality.py [--gail-steps 100000] [--seed 0]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.env_util import make_vec_env

import crowdnav_env
from crowdnav_env.env import unwrapped_crowdnav
from seqgail_algo import BC, GAIL
from seqgail_algo.common.demonstrations import load_episodes

ENV_ID = "CrowdNav-v0"
DATASET = "crowdnav/room/rrtstar-v0"


def evaluate(model: BC | GAIL | None, n: int = 100, seed: int = 0) -> dict[str, float]:
    """Outcome rates over the first ``n`` test scenarios (None: uniform random masked)."""
    env = gym.make(ENV_ID)
    rng = np.random.default_rng(seed)
    counts = {"success": 0, "collision": 0, "timeout": 0}
    for i in range(n):
        s = crowdnav_env.SPLITS["test"].start + i
        obs, _ = env.reset(seed=s, options={"scenario_seed": s})
        while True:
            mask = unwrapped_crowdnav(env).action_masks()
            if model is None:
                action = rng.choice(np.flatnonzero(mask))
            else:
                action, _ = model.predict(obs, action_masks=mask, deterministic=True)
            obs, _, terminated, truncated, info = env.step(int(action))
            if terminated or truncated:
                m = info["episode_metrics"]
                key = "success" if m["success"] else ("collision" if m["collision"] else "timeout")
                counts[key] += 1
                break
    env.close()
    return {k: v / n for k, v in counts.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gail-steps", type=int, default=100_000, help="env steps per run")
    parser.add_argument("--bc-epochs", type=int, default=50, help="max BC epochs")
    parser.add_argument("--n-test", type=int, default=100, help="test scenarios")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    demos = load_episodes(DATASET, gym.make(ENV_ID))
    expert = float(np.mean([bool(e.success) for e in demos]))
    print(f"{DATASET}: {len(demos)} episodes, expert success on them {expert:.2f}")

    def bc() -> BC:
        return BC("MlpPolicy", gym.make(ENV_ID), demos, n_epochs=args.bc_epochs, seed=args.seed)

    def gail(warm: int) -> Callable[[], GAIL]:
        def run() -> GAIL:
            env = make_vec_env(ENV_ID, n_envs=4, seed=args.seed)
            model = GAIL(
                "MlpPolicy",
                env,
                demos,
                generator="maskable-ppo",
                bc_warm_start_epochs=warm,
                generator_kwargs={"n_steps": 256, "batch_size": 256},
                seed=args.seed,
            )
            return model.learn(args.gail_steps)

        return run

    runs: dict[str, Callable[[], BC | GAIL | None]] = {
        "random masked": lambda: None,
        f"BC (<= {args.bc_epochs} epochs)": lambda: bc().learn(),
        f"GAIL ({args.gail_steps // 1000}k steps)": gail(0),
        f"GAIL + BC warm start ({args.gail_steps // 1000}k)": gail(args.bc_epochs),
    }
    rows = []
    for name, make in runs.items():
        t0 = time.perf_counter()
        model = make()
        t1 = time.perf_counter()
        rates = evaluate(model, args.n_test, seed=args.seed)
        t2 = time.perf_counter()
        extra = ""
        if isinstance(model, BC):
            extra = f" (val acc {model.evaluate().accuracy:.2f}, {model._n_updates} updates)"
        rows.append((name + extra, rates, t1 - t0, t2 - t1))
        print(f"done: {name}{extra} {rates} train {t1 - t0:.0f} s", flush=True)
    print(f"\n{ENV_ID}, first {args.n_test} test scenarios, seed {args.seed}:\n")
    print("| method | success | collision | timeout | train (s) | eval (s) |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, r, train, ev in rows:
        print(
            f"| {name} | {r['success']:.2f} | {r['collision']:.2f} | {r['timeout']:.2f} "
            f"| {train:.0f} | {ev:.0f} |"
        )


if __name__ == "__main__":
    main()
