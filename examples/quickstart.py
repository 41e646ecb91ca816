"""The README's quick start: make the env, step it, query the batched world.

python examples/quickstart.py
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import crowdnav_env  # noqa: F401  (registers the ids)
from crowdnav_env.agents.policies import GoalSeekingPolicy


def main() -> None:
    env = gym.make("CrowdNav-v0", n_humans=10, scenario="room")
    obs, info = env.reset(seed=0)  # or options={"scenario_seed": 2_000_000} (a test seed)
    print(f"scenario seed {info['scenario_seed']}, observation {obs.shape}, {env.action_space}")
    mask = env.unwrapped.action_masks()  # False = the move would hit an obstacle / leave
    points = env.unwrapped.candidate_points()  # (33, 2) world coordinates of the candidates
    print(f"{mask.sum()} of {len(mask)} candidates allowed; first at {points[0].round(2)}")

    # One episode with the goal-seeking reference policy (reads only the observation).
    policy = GoalSeekingPolicy(env.unwrapped.config)
    while True:
        action, _ = policy.predict(obs)
        obs, _reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    print("episode metrics:", {k: v for k, v in info["episode_metrics"].items()})

    # Batched queries: 10,000 hypothetical robot positions at once, no env copies.
    world = env.unwrapped.world
    rng = np.random.default_rng(0)
    pos = rng.uniform(-4, 4, size=(10_000, 2))
    steps = np.full(10_000, 8)  # frame index of each position
    obs_b, masks = world.observe(pos, np.zeros_like(pos), steps)
    tr = world.transition(pos, np.full(10_000, 16), steps)  # action 16: full step to the goal
    goal_dist = np.linalg.norm(pos - env.unwrapped.scenario.robot_goal, axis=1)
    reward_b, _terms = world.rewards(goal_dist, tr)
    print(
        f"batch: obs {obs_b.shape}, {masks.mean():.0%} of moves allowed, "
        f"{(tr.collision > 0).mean():.1%} collide, mean reward {reward_b.mean():+.4f}"
    )


if __name__ == "__main__":
    main()
