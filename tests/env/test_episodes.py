"""The one episode loop (:func:`crowdnav_env.episodes.play_policy`) and the reports on it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from crowdnav_env.agents.policies import GoalSeekingPolicy
from crowdnav_env.episodes import play_policy, run_episode


class Recording:
    """The goal-seeking policy, keeping what ``predict`` was given; its state counts steps."""

    def __init__(self, env: gym.Env) -> None:
        self.inner = GoalSeekingPolicy(env.unwrapped.config)
        self.calls: list[tuple[object, bool]] = []

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        self.calls.append((state, bool(np.asarray(episode_start).all()), deterministic))
        action, _ = self.inner.predict(observation)
        return action, (0 if state is None else state) + 1


def test_the_loop_carries_the_state_and_calls_the_hooks():
    env = gym.make("CrowdNav-v0", scenario="room", n_humans=5)
    policy = Recording(env)
    seen = {"reset": 0, "steps": []}

    def on_reset(e):
        assert e is env
        seen["reset"] += 1

    played = play_policy(
        env,
        policy,
        options={"scenario_seed": 2_000_001},
        on_reset=on_reset,
        on_step=lambda e, action: seen["steps"].append(int(action)),
    )
    assert seen["reset"] == 1 and len(seen["steps"]) == played.steps == len(policy.calls)
    assert played.reset_info["scenario_seed"] == 2_000_001
    assert "episode_metrics" in played.last_info
    # the state returned by one predict is given to the next; only the first step starts
    assert [c[0] for c in policy.calls] == [None, *range(1, played.steps)]
    assert [c[1] for c in policy.calls] == [True] + [False] * (played.steps - 1)
    assert all(c[2] for c in policy.calls)  # deterministic


def test_run_episode_is_the_plain_gymnasium_loop():
    """:func:`run_episode` (on the one loop) gives what a hand-written step loop gives."""
    env = gym.make("CrowdNav-v0", scenario="room", n_humans=5)
    policy = GoalSeekingPolicy(env.unwrapped.config)
    rec = run_episode(env, policy, scenario_seed=2_000_002)
    obs, _ = env.reset(options={"scenario_seed": 2_000_002})
    total = 0.0
    while True:
        action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        if terminated or truncated:
            break
    assert rec.metrics == info["episode_metrics"] and rec.total_reward == total
    np.testing.assert_array_equal(rec.robot_path, env.unwrapped.robot_path)
