"""Does PPO learn CrowdNav with the default progress shaping? A sweep over ``progress_coef``.

Trains sb3-contrib MaskablePPO ("MlpPolicy", 4 envs, n_steps=256, batch_size=256,
gamma=0.99, other SB3 defaults, 1 torch thread) on CrowdNav-CircleCrossing-v0 for each
coefficient and seed, then evaluates each model deterministically with action masks on the
first 100 test scenarios, beside the uniform random masked policy.

    python benchmarks/ppo_shaping.py [--coefs 0 0.1 0.25] [--seeds 0 1 2] [--steps 150000]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

import crowdnav_env
from crowdnav_env.env import unwrapped_crowdnav

ENV_ID = "CrowdNav-CircleCrossing-v0"


def evaluate(model: MaskablePPO | int | None, n: int = 100, seed: int = 0) -> dict[str, float]:
    """Outcome rates over the first ``n`` test scenarios.

    ``model``: a trained model, an int (that action every step) or None (random masked).
    """
    env = gym.make(ENV_ID)
    rng = np.random.default_rng(seed)
    counts = {"success": 0, "collision": 0, "timeout": 0}
    for i in range(n):
        obs, _ = env.reset(options={"scenario_seed": crowdnav_env.SPLITS["test"].start + i})
        while True:
            mask = unwrapped_crowdnav(env).action_masks()
            if model is None:
                action = rng.choice(np.flatnonzero(mask))
            elif isinstance(model, int):
                action = model
            else:
                action, _ = model.predict(obs, action_masks=mask, deterministic=True)
            obs, _, terminated, truncated, info = env.step(int(action))
            if terminated or truncated:
                m = info["episode_metrics"]
                key = "success" if m["success"] else ("collision" if m["collision"] else "timeout")
                counts[key] += 1
                break
    return {k: v / n for k, v in counts.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--coefs", type=float, nargs="*", default=[0.0, 0.1, 0.25])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=150_000, help="env steps per run")
    args = parser.parse_args()
    torch.set_num_threads(1)

    print(
        f"{'policy':<24} {'coef':>5} {'seed':>4} {'wall s':>7} {'success':>8} "
        f"{'collision':>9} {'timeout':>8}"
    )
    baselines = {"random masked": None, "always straight (16)": 16, "always 45 deg left (18)": 18}
    for name, policy in baselines.items():
        r = evaluate(policy)
        print(
            f"{name:<24} {'-':>5} {'-':>4} {'-':>7} {r['success']:>8.2f} "
            f"{r['collision']:>9.2f} {r['timeout']:>8.2f}"
        )
    for coef in args.coefs:
        rates = []
        for seed in args.seeds:
            venv = make_vec_env(
                ENV_ID,
                n_envs=4,
                seed=seed,
                vec_env_cls=DummyVecEnv,
                env_kwargs={"progress_coef": coef},
            )
            model = MaskablePPO(
                "MlpPolicy", venv, n_steps=256, batch_size=256, gamma=0.99, seed=seed, verbose=0
            )
            start = time.perf_counter()
            model.learn(total_timesteps=args.steps)
            wall = time.perf_counter() - start
            r = evaluate(model)
            rates.append(r["success"])
            print(
                f"{'MaskablePPO':<24} {coef:>5.2f} {seed:>4} {wall:>7.0f} {r['success']:>8.2f} "
                f"{r['collision']:>9.2f} {r['timeout']:>8.2f}",
                flush=True,
            )
        print(f"  coef {coef}: mean test success {np.mean(rates):.2f} over seeds {args.seeds}")


if __name__ == "__main__":
    main()
