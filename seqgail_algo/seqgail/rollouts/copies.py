"""Generation and Monte-Carlo completions by stepping deep copies of an env.

The generic engine: any env with a Discrete action space, and CrowdNav with
``robot_visible=True`` (people react to the robot, so there is no crowd tape). Every
completion steps a deep copy of the env snapshot taken after its prefix. Exact and slow: the
env's own step is the cost (about 25 ms in highway-env). ``workers > 1`` generates the paths
and completes the prefixes in that many processes; each path and each prefix samples from a
generator of its own seed, so paths and rewards do not depend on the number of workers.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch as th

from crowdnav_env.detection import is_crowdnav
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.features import path_feature_counts_on_tape
from crowdnav_env.metrics import directed_distance
from crowdnav_env.safety import SafetyShield
from crowdnav_parallel.processes import mp_context
from seqgail_algo.common.demonstrations import Demonstration
from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
from seqgail_algo.seqgail.policies import SeqGAILPolicy, sample_actions
from seqgail_algo.seqgail.rewards import RewardConfig, path_invalid
from seqgail_algo.seqgail.rollouts.base import (
    Completions,
    GeneratedPaths,
    Prefixes,
    RolloutEngine,
    make_paths,
    sigmoid,
)


def _flat(observation: Any) -> np.ndarray:
    """A Box observation of any shape as the (D,) float32 vector the policy reads."""
    return np.asarray(observation, dtype=np.float32).reshape(-1)


class CopyTrace(NamedTuple):
    """Env snapshots of a :class:`CopyRollouts` batch: ``snapshots[r][k]`` is path r's env
    after its first k actions (k < L_r: the start and every prefix that is completed)."""

    snapshots: list[list[gym.Env]]

    def head(self, k: int) -> CopyTrace:
        """The trace of the first ``k`` paths."""
        return CopyTrace(self.snapshots[:k])


class CopyRollouts(RolloutEngine):
    """Generation and completions by stepping deep copies of an env (any Discrete env).

    On a CrowdNav env Q and the refinement checks use the executed path and the crowd tape
    (exactly as :class:`~seqgail_algo.seqgail.rollouts.tape.TapeRollouts`); on other envs Q
    is undefined (``lambda_`` must be 1) and refinement only sees ``info["collision"]`` (or
    highway-env's ``info["crashed"]``).
    ``generate`` attaches a :class:`CopyTrace` (env snapshots) to its paths; ``step_rewards``
    completes from it.

    :param env: a single (not vectorised) env; it is copied, never stepped itself.
    :param demos: the demonstrations (scenario seeds are used to reset when known).
    :param reward: how completed paths are scored.
    :param seed: seeds the resets of demonstrations without a scenario seed.
    :param workers: processes a :meth:`generate` or :meth:`step_rewards` call runs its paths
        or completions in (1: this one); the env, its snapshots and the networks are pickled
        to them, for each call.
    """

    trace_type = CopyTrace

    def __init__(
        self,
        env: gym.Env,
        demos: Sequence[Demonstration],
        reward: RewardConfig,
        seed: int = 0,
        workers: int = 1,
    ) -> None:
        if not isinstance(env.action_space, gym.spaces.Discrete):
            raise ValueError(f"SeqGAIL needs a Discrete action space, got {env.action_space}")
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be an int >= 1, got {workers!r}")
        super().__init__(demos, reward, int(env.action_space.n))
        self.env = env
        self.workers = workers
        self.crowdnav = is_crowdnav(env)
        if not self.crowdnav and reward.lambda_ != 1.0:
            raise ValueError(
                "the feature-count objective Q needs a CrowdNav env; on other envs use "
                f"lambda_=1.0 (the discriminator alone), got lambda_={reward.lambda_}"
            )
        if reward.path_coef and (not self.crowdnav or any(d.positions is None for d in demos)):
            raise ValueError(
                "the path term (path_coef > 0) needs a CrowdNav env and demonstrations with "
                "robot paths (CrowdNav datasets made by `crowdnav demos generate`)"
            )
        #: Reset seeds of demonstrations without a scenario seed (advances over calls).
        self._rng = np.random.default_rng(seed)
        self._demo_counts: dict[int, np.ndarray] = {}

    def demo_counts(self, i: int) -> np.ndarray:
        """Feature counts (3,) of demonstration ``i`` on its own episode's crowd (CrowdNav):
        its actions replayed in a copy of the env reset to its scenario (with
        ``robot_visible=True`` the crowd reacts to the robot, so every path has a crowd of
        its own)."""
        if i not in self._demo_counts:
            env, _ = self._reset(i)
            for a in self.demos[i].actions:
                _, _, terminated, truncated, _ = env.step(int(a))
                if terminated or truncated:
                    break
            u = unwrapped_crowdnav(env)
            self._demo_counts[i] = path_feature_counts_on_tape(
                u.scenario, u.world.tape, u.robot_path
            )
        return self._demo_counts[i]

    def _reset(self, i: int, fallback: int | None = None) -> tuple[gym.Env, np.ndarray]:
        """A copy of the env reset to demonstration ``i``'s seed (``fallback``, else one
        drawn from this engine's generator, when the demonstration has none)."""
        env = copy.deepcopy(self.env)
        seed = self.demos[i].seed
        if self.crowdnav and seed is not None:
            obs, _ = env.reset(seed=int(seed), options={"scenario_seed": int(seed)})
        else:
            if seed is None:
                seed = fallback if fallback is not None else int(self._rng.integers(2**31))
            obs, _ = env.reset(seed=int(seed))
        return env, _flat(obs)

    def _finish(
        self, env: gym.Env, i: int, info: dict, d_logit: float
    ) -> tuple[float, float, float, bool, bool, np.ndarray]:
        """(D probability, Q, path term T, invalid, success, path) of a finished episode in
        ``env``."""
        # CrowdNav's info["collision"], highway-env's info["crashed"]
        collided = bool(info.get("collision") or info.get("crashed"))
        success = bool(info.get("is_success", False))
        d_prob = float(sigmoid(d_logit))
        if not self.crowdnav:
            return d_prob, float("nan"), float("nan"), collided, success, np.zeros((0, 2))
        u = unwrapped_crowdnav(env)
        path = u.robot_path
        counts = path_feature_counts_on_tape(u.scenario, u.world.tape, path)
        demo = self.demo_counts(i)
        goal_distance = float(np.linalg.norm(u.robot_position - u.scenario.robot_goal))
        invalid = path_invalid(path, collided, success, goal_distance, self.reward)
        q = float(self.reward.q_value(counts, demo))
        demo_path = self.demos[i].positions
        if not self.reward.path_coef or demo_path is None:
            t = float("nan")
        else:
            t = float(self.reward.path_value(directed_distance(path, demo_path)))
        return d_prob, q, t, invalid, success, path

    def _play(
        self,
        env: gym.Env,
        i: int,
        obs: np.ndarray,
        g_state: tuple[th.Tensor, th.Tensor],
        d_state: tuple[th.Tensor, th.Tensor],
        policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        deterministic: bool,
        generator: th.Generator | None,
        shield: SafetyShield | None,
        snapshots: list[gym.Env] | None = None,
    ) -> dict[str, Any]:
        """Step ``env`` with ``policy`` from ``obs`` to the end of the episode (sampling
        among a ``shield``'s ``safe_masks`` when given); ``snapshots`` collects a copy of the
        env before every action."""
        observations, actions, safe_masks, steps = [], [], [], 0
        while True:
            if snapshots is not None:
                snapshots.append(copy.deepcopy(env))
            o = th.as_tensor(obs)[None]
            safe = None if shield is None else shield.safe_masks(obs)
            logits, g_state = policy.step_logits(
                o, g_state, None if safe is None else th.as_tensor(safe)
            )
            a = sample_actions(logits, deterministic, generator)
            d_state = discriminator.step(o, a, d_state)
            observations.append(obs)
            if safe is not None:
                safe_masks.append(safe[0])
            actions.append(int(a[0]))
            obs, _, terminated, truncated, info = env.step(int(a[0]))
            obs = _flat(obs)
            steps += 1
            if terminated or truncated:
                break
        d_prob, q, t, invalid, success, path = self._finish(
            env, i, info, float(discriminator.logit(d_state)[0])
        )
        return {
            "obs": np.asarray(observations, dtype=np.float32),
            "act": np.asarray(actions, dtype=np.int64),
            "masks": np.asarray(safe_masks, dtype=bool).reshape(len(actions), -1),
            "d_prob": d_prob,
            "q": q,
            "t": t,
            "invalid": invalid,
            "success": success,
            "collision": bool(info.get("collision") or info.get("crashed")),
            "path": path,
            "steps": steps,
            "obs_next": obs,
        }

    def generate(
        self,
        policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        demo_index: np.ndarray,
        deterministic: bool = False,
        generator: th.Generator | None = None,
        shield: SafetyShield | None = None,
        trace: bool = True,
    ) -> GeneratedPaths:
        """Paths as the base class says, each sampled from a generator of its own seed
        (drawn from ``generator``), in ``workers`` processes; without ``trace`` no env
        snapshot is kept (paths for the discriminator: no completions start from them)."""
        demo_index = np.sort(np.asarray(demo_index), kind="stable")
        seeds = th.randint(0, 2**62, (len(demo_index),), generator=generator).tolist()
        resets = [  # drawn here, in order, for demonstrations without a seed
            None if self.demos[int(i)].seed is not None else int(self._rng.integers(2**31))
            for i in demo_index
        ]
        tasks = list(zip(demo_index.tolist(), seeds, resets, strict=True))
        job = (policy, discriminator, deterministic, shield, trace)
        runs = self._in_workers("_generate_paths", tasks, job, {int(i) for i in demo_index})
        snapshots = [run.pop("snapshots") for run in runs]
        lengths = np.array([len(r["act"]) for r in runs], dtype=np.int64)
        d_prob = np.array([r["d_prob"] for r in runs])
        q = np.array([r["q"] for r in runs])
        invalid = np.array([r["invalid"] for r in runs])
        return make_paths(
            demo_index,
            [r["obs"] for r in runs],
            [r["act"] for r in runs],
            lengths,
            [r["path"] for r in runs],
            np.array([r["success"] for r in runs]),
            np.array([r["collision"] for r in runs]),
            d_prob,
            q,
            invalid,
            self.reward.reward(d_prob, q, invalid, np.array([r["t"] for r in runs])),
            CopyTrace(snapshots) if trace else None,
            None if shield is None else [r["masks"] for r in runs],
        )

    def _generate_paths(
        self,
        tasks: Sequence[tuple[int, int, int | None]],
        policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        deterministic: bool,
        shield: SafetyShield | None,
        trace: bool,
    ) -> list[dict[str, Any]]:
        """One finished run per (demonstration, sampling seed, reset seed) task, with its
        ``snapshots`` (empty without ``trace``)."""
        runs = []
        with th.no_grad():
            for i, seed, reset in tasks:
                env, obs = self._reset(i, reset)
                snaps: list[gym.Env] = []
                run = self._play(
                    env,
                    i,
                    obs,
                    policy.core.initial_state(1),
                    discriminator.core.initial_state(1),
                    policy,
                    discriminator,
                    deterministic,
                    None if deterministic else th.Generator().manual_seed(seed),
                    shield,
                    snaps if trace else None,
                )
                runs.append({**run, "snapshots": snaps})
        return runs

    def _in_workers(self, method: str, tasks: list, job: tuple, demos: set[int]) -> list:
        """``self.<method>(tasks, *job)``'s results in task order: in this process, or in
        ``workers`` processes on interleaved shares of the tasks (early prefixes have the
        longest completions). ``demos``: the demonstrations whose feature counts the workers
        score against (CrowdNav), computed here once."""
        n_proc = min(self.workers, len(tasks))
        if n_proc <= 1:
            return getattr(self, method)(tasks, *job)
        if self.crowdnav:
            for i in sorted(demos):
                self.demo_counts(i)
        chunks = [tasks[k::n_proc] for k in range(n_proc)]
        with ProcessPoolExecutor(n_proc, mp_context=mp_context(_run_chunk.__module__)) as pool:
            parts = list(pool.map(_run_chunk, [(self, method, c, *job) for c in chunks]))
        return [parts[i % n_proc][i // n_proc] for i in range(len(tasks))]

    def _complete(
        self,
        paths: GeneratedPaths,
        prefixes: Prefixes,
        g_states: tuple[th.Tensor, th.Tensor],
        d_states: tuple[th.Tensor, th.Tensor],
        rollout_policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        n_rollouts: int,
        deterministic: bool,
        generator: th.Generator | None,
        shield: SafetyShield | None,
    ) -> Completions:
        """Each prefix's ``n_rollouts`` completions, each stepping a deep copy of the
        :class:`CopyTrace` snapshot after the prefix and sampling from a generator seeded for
        the prefix (its seed drawn from ``generator``), in ``workers`` processes."""
        snapshots = paths.trace.snapshots
        (gh, gc), (dh, dc) = g_states, d_states
        pairs = list(zip(prefixes.path.tolist(), prefixes.t.tolist(), strict=True))
        seeds = th.randint(0, 2**62, (len(pairs),), generator=generator).tolist()
        tasks = [
            _Prefix(
                snapshots[r][t + 1],
                int(paths.demo_index[r]),
                paths.observations[r, t + 1].numpy(),
                (gh[t + 1, :, r : r + 1], gc[t + 1, :, r : r + 1]),
                (dh[t + 1, :, r : r + 1], dc[t + 1, :, r : r + 1]),
                int(seed),
            )
            for (r, t), seed in zip(pairs, seeds, strict=True)
        ]
        job = (rollout_policy, discriminator, n_rollouts, deterministic, shield)
        runs = self._in_workers("_complete_prefixes", tasks, job, {task.demo for task in tasks})
        means, qs, invalids, successes, mc_steps = [], [], [], [], 0
        for scores, steps, q, invalid, success in runs:
            means.append(np.mean(scores))
            mc_steps += steps
            qs += q
            invalids += invalid
            successes += success
        return Completions(
            np.array(means),
            mc_steps,
            np.array(qs, dtype=np.float64),
            np.array(invalids, dtype=bool),
            np.array(successes, dtype=bool),
        )

    def _complete_prefixes(
        self,
        tasks: Sequence[_Prefix],
        rollout_policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        n_rollouts: int,
        deterministic: bool,
        shield: SafetyShield | None,
    ) -> list[tuple[list[float], int, list[float], list[bool], list[bool]]]:
        """Per prefix: (its completions' rewards, their steps, Q, invalid and success flags)."""
        out = []
        with th.no_grad():
            for task in tasks:
                gen = None if deterministic else th.Generator().manual_seed(task.seed)
                scores, steps, qs, invalids, successes = [], 0, [], [], []
                for _ in range(n_rollouts):
                    run = self._play(
                        copy.deepcopy(task.snapshot),
                        task.demo,
                        task.obs,
                        task.g_state,
                        task.d_state,
                        rollout_policy,
                        discriminator,
                        deterministic,
                        gen,
                        shield,
                    )
                    steps += run["steps"]
                    qs.append(run["q"])
                    invalids.append(run["invalid"])
                    successes.append(run["success"])
                    scores.append(
                        float(
                            self.reward.reward(
                                np.array([run["d_prob"]]),
                                np.array([run["q"]]),
                                np.array([run["invalid"]]),
                                np.array([run["t"]]),
                            )[0]
                        )
                    )
                out.append((scores, steps, qs, invalids, successes))
        return out


class _Prefix(NamedTuple):
    """One prefix to complete: the env after it, its demonstration, the observation and
    the LSTM states there, and the seed of its completions' sampling."""

    snapshot: gym.Env
    demo: int
    obs: np.ndarray
    g_state: tuple[th.Tensor, th.Tensor]
    d_state: tuple[th.Tensor, th.Tensor]
    seed: int


def _run_chunk(args: tuple) -> list:
    """A worker process's share of :meth:`CopyRollouts._in_workers` (one torch thread)."""
    th.set_num_threads(1)
    engine, method, tasks, *job = args
    return getattr(engine, method)(tasks, *job)
