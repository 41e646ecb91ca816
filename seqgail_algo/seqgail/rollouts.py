"""Path generation and Monte-Carlo rewards R_t for SeqGAIL (METHOD.md eq. 3.6-3.7).

Two engines, one contract (:class:`RolloutEngine`):

- :class:`TapeRollouts` (CrowdNav with ``robot_visible=False``): the crowd's future is a tape,
  so observations, masks, collisions and feature counts of *any* batch of hypothetical robot
  positions are pure batched functions (:class:`crowdnav_env.sim.world.CrowdWorld`). All N
  completions of all prefixes of all paths of a batch advance together: one batched LSTM step
  of the rollout network, one of the discriminator, and one ``observe``/``transition`` call
  per scenario per step. No env copies, no Python loop per completion.
- :class:`CopyRollouts` (any env with a Discrete action space, and CrowdNav with
  ``robot_visible=True``): every completion steps a deep copy of the env. Exact and slow.

Both score a completed path with :class:`~seqgail_algo.seqgail.rewards.RewardConfig` and return the
same quantities, so they are interchangeable (a test checks they agree exactly with greedy
completions).
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch as th

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.detection import is_crowdnav
from crowdnav_env.env import CrowdNavEnv
from crowdnav_env.features import path_feature_counts_on_tape, segment_feature_counts_on_tape
from crowdnav_env.sim.world import CrowdWorld
from seqgail_algo.common.demonstrations import Demonstration
from seqgail_algo.seqgail.policies import SeqGAILPolicy, SequenceDiscriminator, sample_actions
from seqgail_algo.seqgail.rewards import RewardConfig, headings, path_invalid, turn_angles


class GeneratedPaths(NamedTuple):
    """A batch of generated paths (padded, batch first) and their outcomes."""

    demo_index: np.ndarray  # (B,) the demonstration whose scenario each path was made in
    observations: th.Tensor  # (B, L, D) observations 0..T-1
    actions: th.Tensor  # (B, L) int64
    valid: th.Tensor  # (B, L) bool
    lengths: th.Tensor  # (B,) int64
    positions: list[np.ndarray]  # B arrays (T + 1, 2) (empty for non-CrowdNav envs)
    success: np.ndarray  # (B,) bool
    collision: np.ndarray  # (B,) bool
    d_prob: np.ndarray  # (B,) D of the whole path
    q: np.ndarray  # (B,) Q of the whole path (NaN without a feature-count objective)
    invalid: np.ndarray  # (B,) failed refinement
    reward: np.ndarray  # (B,) R of the whole path


class StepRewards(NamedTuple):
    """R_t of every step of a :class:`GeneratedPaths` batch, with diagnostics."""

    rewards: th.Tensor  # (B, L) float32 (0 on padding)
    mc_steps: int  # env steps simulated by the completions
    mean_q: float  # mean Q over completed paths (NaN without an objective)
    invalid_rate: float  # share of completed paths that failed refinement
    success_rate: float  # share of completed paths that reached the goal


class RolloutEngine(ABC):
    """Generates paths in demonstration scenarios and scores them step by step."""

    def __init__(
        self, demos: Sequence[Demonstration], reward: RewardConfig, n_actions: int
    ) -> None:
        self.demos = list(demos)
        self.reward = reward
        self.n_actions = n_actions

    @abstractmethod
    def generate(
        self,
        policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        demo_index: np.ndarray,
        deterministic: bool = False,
        generator: th.Generator | None = None,
    ) -> GeneratedPaths:
        """One path per demonstration index, sampled from ``policy`` in its scenario."""

    @abstractmethod
    def step_rewards(
        self,
        paths: GeneratedPaths,
        rollout_policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        n_rollouts: int,
        deterministic: bool = False,
        generator: th.Generator | None = None,
    ) -> StepRewards:
        """R_t for every step: the mean reward of ``n_rollouts`` completions of each prefix by
        ``rollout_policy``; the path's own reward at its last step."""

    @staticmethod
    def sequence_rewards(paths: GeneratedPaths) -> StepRewards:
        """The "no Monte Carlo" ablation: every step gets the whole path's reward."""
        rewards = np.broadcast_to(paths.reward[:, None], tuple(paths.valid.shape))
        return _step_rewards(paths, rewards, 0, [paths.q], [paths.invalid], [paths.success])


def _step_rewards(
    paths: GeneratedPaths,
    rewards: np.ndarray,
    mc_steps: int,
    qs: list,
    invalids: list,
    successes: list,
) -> StepRewards:
    """Assemble :class:`StepRewards` (padding zeroed) from the completed paths' scores."""
    q = np.concatenate([np.asarray(x, dtype=np.float64).ravel() for x in qs])
    return StepRewards(
        th.as_tensor(np.array(rewards), dtype=th.float32) * paths.valid.float(),
        mc_steps,
        float(np.nanmean(q)) if np.isfinite(q).any() else float("nan"),
        float(np.concatenate([np.ravel(x) for x in invalids]).mean()),
        float(np.concatenate([np.ravel(x) for x in successes]).mean()),
    )


def _pad(seqs: list[np.ndarray], dtype: Any) -> th.Tensor:
    top = max(len(s) for s in seqs)
    out = np.zeros((len(seqs), top, *seqs[0].shape[1:]), dtype=dtype)
    for i, s in enumerate(seqs):
        out[i, : len(s)] = s
    return th.as_tensor(out)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.asarray(x, dtype=np.float64)))


def _prefix_states(
    policy: SeqGAILPolicy, discriminator: SequenceDiscriminator, paths: GeneratedPaths
) -> tuple[tuple[th.Tensor, th.Tensor], tuple[th.Tensor, th.Tensor]]:
    """Rollout-network and discriminator states after every prefix: each (L, layers, B, H)."""
    g = policy.core.states_along(paths.observations)
    d = discriminator.core.states_along(discriminator.inputs(paths.observations, paths.actions))
    return g, d


class TapeRollouts(RolloutEngine):
    """Batched generation and completions on CrowdNav's crowd tape (see the module doc).

    :param config: the env options (must have ``robot_visible=False``).
    :param horizon: the episode length, steps.
    :param demos: the demonstrations (with scenario seeds and robot paths).
    :param reward: how completed paths are scored.
    """

    def __init__(
        self,
        config: CrowdNavConfig,
        horizon: int,
        demos: Sequence[Demonstration],
        reward: RewardConfig,
    ) -> None:
        super().__init__(demos, reward, config.n_actions)
        if config.robot_visible:
            raise ValueError("TapeRollouts needs robot_visible=False (use CopyRollouts)")
        for d in demos:
            if d.seed is None or d.positions is None:
                raise ValueError(
                    "TapeRollouts needs demonstrations with scenario seeds and robot paths "
                    "(CrowdNav datasets made by `crowdnav demos generate`)"
                )
        self.config, self.horizon = config, int(horizon)
        self._env = CrowdNavEnv(config=config)
        self._env.set_horizon(self.horizon)
        self._worlds: dict[int, CrowdWorld] = {}
        self._demo_counts: dict[int, np.ndarray] = {}
        #: Completions simulated together (None: all of them, the point of this class; 1
        #: gives the naive one-completion-at-a-time loop, for benchmarks).
        self.row_chunk: int | None = None

    def _simulate_chunks(
        self,
        starts: tuple,
        policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        deterministic: bool,
        generator: th.Generator | None,
    ) -> dict[str, Any]:
        """:meth:`_simulate` on all rows at once, or ``row_chunk`` rows at a time."""
        rows = len(starts[0])
        size = self.row_chunk or rows
        if size >= rows:
            return self._simulate(*starts, policy, discriminator, deterministic, generator)
        outs = []
        for a in range(0, rows, size):
            part = tuple(
                (x[0][:, a : a + size], x[1][:, a : a + size])
                if isinstance(x, tuple)
                else x[a : a + size]
                for x in starts
            )
            # numpy slices are views: the in-place results land in ``starts``
            outs.append(self._simulate(*part, policy, discriminator, deterministic, generator))
        merged = {
            k: np.concatenate([o[k] for o in outs]) for k in outs[0] if k not in ("steps", "record")
        }
        merged.update(steps=sum(o["steps"] for o in outs), record=None)
        return merged

    def world(self, i: int) -> CrowdWorld:
        """The world (scenario + tape) of demonstration ``i`` (built once)."""
        if i not in self._worlds:
            seed = int(self.demos[i].seed)  # type: ignore[arg-type]
            self._env.reset(seed=seed, options={"scenario_seed": seed})
            world = self._env.world
            assert world is not None
            self._worlds[i] = world
            self._demo_counts[i] = path_feature_counts_on_tape(
                world.scenario, world.tape, self.demos[i].positions
            )
        return self._worlds[i]

    def demo_counts(self, i: int) -> np.ndarray:
        """Feature counts (3,) of demonstration ``i``'s executed path."""
        self.world(i)
        return self._demo_counts[i]

    # ------------------------------------------------------------- batched world calls
    @staticmethod
    def _groups(wid: np.ndarray) -> list[tuple[int, int, int]]:
        """(world, start, stop) runs of a non-decreasing row -> world array."""
        if not len(wid):
            return []
        cuts = np.flatnonzero(np.diff(wid)) + 1
        starts = np.concatenate([[0], cuts])
        stops = np.concatenate([cuts, [len(wid)]])
        return [(int(wid[a]), int(a), int(b)) for a, b in zip(starts, stops, strict=True)]

    def _simulate(
        self,
        wid: np.ndarray,
        pos: np.ndarray,
        disp: np.ndarray,
        step: np.ndarray,
        obs: np.ndarray,
        g_state: tuple[th.Tensor, th.Tensor],
        d_state: tuple[th.Tensor, th.Tensor],
        counts: np.ndarray,
        invalid: np.ndarray,
        heading: np.ndarray,
        policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        deterministic: bool,
        generator: th.Generator | None,
        record: bool = False,
    ) -> dict[str, Any]:
        """Run every row (a robot in world ``wid[r]``, rows sorted by world) until it
        succeeds, collides or reaches the horizon. Arrays are updated in place."""
        rows = len(pos)
        d_logit = np.zeros(rows)
        success = np.zeros(rows, dtype=bool)
        collision = np.zeros(rows, dtype=bool)
        goal_dist = np.zeros(rows)
        steps_run = 0
        names = ("pos", "counts", "invalid", "heading")
        rec: dict[str, list] = {k: [] for k in ("obs", "act", *names)}
        if record:
            for k, v in zip(names, (pos, counts, invalid, heading), strict=True):
                rec[k].append(v.copy())
        # Dense state of the rows still moving (compacted as rows finish).
        ids = np.arange(rows)
        P, M, S, cur = pos.copy(), disp.copy(), step.copy(), obs
        C, inv, hd, W = counts.copy(), invalid.copy(), heading.copy(), wid.copy()
        gh, gc = g_state
        dh, dc = d_state
        while len(ids):
            o = th.as_tensor(cur)
            logits, (gh, gc) = policy.step_logits(o, (gh, gc))
            a = sample_actions(logits, deterministic, generator)
            dh, dc = discriminator.step(o, a, (dh, dc))
            a_np = a.numpy()
            if record:
                rec["obs"].append((ids, cur.copy()))
                rec["act"].append((ids, a_np.copy()))
            n = len(ids)
            new_pos, seg = np.empty((n, 2)), np.empty((n, 3))
            coll, succ, gdist = np.empty(n, dtype=bool), np.empty(n, dtype=bool), np.empty(n)
            for w, lo, hi in self._groups(W):
                world = self._worlds[w]
                tr = world.transition(P[lo:hi], a_np[lo:hi], S[lo:hi])
                new_pos[lo:hi] = tr.positions
                coll[lo:hi] = tr.collision > 0
                succ[lo:hi] = tr.success
                gdist[lo:hi] = tr.goal_distance
                seg[lo:hi] = segment_feature_counts_on_tape(
                    world.scenario, world.tape, P[lo:hi], tr.positions, S[lo:hi]
                )
            steps_run += n
            M = new_pos - P
            h_new = headings(M)
            inv |= turn_angles(hd, h_new) > self.reward.max_turn
            hd = np.where(np.isnan(h_new), hd, h_new)
            C += seg
            P, S = new_pos, S + 1
            done = coll | succ | (self.horizon <= S)
            if record or done.any():
                rows_done = ids if record else ids[done]
                sel = slice(None) if record else done
                pos[rows_done], disp[rows_done], step[rows_done] = P[sel], M[sel], S[sel]
                counts[rows_done], invalid[rows_done], heading[rows_done] = (
                    C[sel],
                    inv[sel],
                    hd[sel],
                )
            if done.any():
                fin = ids[done]
                d_logit[fin] = discriminator.logit((dh[:, done], dc[:, done])).numpy()
                success[fin], collision[fin], goal_dist[fin] = succ[done], coll[done], gdist[done]
                keep = ~done
                ids, P, M, S, C, inv, hd, W = (x[keep] for x in (ids, P, M, S, C, inv, hd, W))
                keep_t = th.as_tensor(keep)
                gh, gc, dh, dc = (x[:, keep_t] for x in (gh, gc, dh, dc))
            if record:
                for k, v in zip(names, (pos, counts, invalid, heading), strict=True):
                    rec[k].append(v.copy())
            cur = np.empty((len(ids), obs.shape[1]), dtype=np.float32)
            for w, lo, hi in self._groups(W):
                cur[lo:hi] = self._worlds[w].observe(P[lo:hi], M[lo:hi], S[lo:hi])[0]
        invalid |= collision | (~success & (goal_dist > self.reward.goal_tolerance))
        return {
            "d_logit": d_logit,
            "success": success,
            "collision": collision,
            "goal_distance": goal_dist,
            "steps": steps_run,
            "record": rec if record else None,
        }

    def _score(
        self, demo_rows: np.ndarray, out: dict, counts: np.ndarray, invalid: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(D probability, Q, R) of completed rows."""
        d_prob = _sigmoid(out["d_logit"])
        demo_f = np.stack([self._demo_counts[int(i)] for i in demo_rows])
        q = self.reward.q_value(counts, demo_f)
        return d_prob, q, self.reward.reward(d_prob, q, invalid)

    def generate(
        self,
        policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        demo_index: np.ndarray,
        deterministic: bool = False,
        generator: th.Generator | None = None,
    ) -> GeneratedPaths:
        order = np.argsort(demo_index, kind="stable")
        demo_index = np.asarray(demo_index)[order]
        b = len(demo_index)
        for i in np.unique(demo_index):
            self.world(int(i))
        pos = np.stack([self._worlds[int(i)].scenario.robot_start for i in demo_index]).astype(
            np.float64
        )
        disp = np.zeros((b, 2))
        step = np.zeros(b, dtype=np.int64)
        obs = np.empty((b, self._env.observation_space.shape[0]), dtype=np.float32)
        for w, lo, hi in self._groups(demo_index):
            obs[lo:hi] = self._worlds[w].observe(pos[lo:hi], disp[lo:hi], step[lo:hi])[0]
        counts = np.zeros((b, 3))
        invalid = np.zeros(b, dtype=bool)
        heading = np.full(b, np.nan)
        with th.no_grad():
            out = self._simulate(
                demo_index,
                pos,
                disp,
                step,
                obs,
                policy.core.initial_state(b),
                discriminator.core.initial_state(b),
                counts,
                invalid,
                heading,
                policy,
                discriminator,
                deterministic,
                generator,
                record=True,
            )
        rec = out["record"]
        lengths = step.copy()
        obs_seq = [np.zeros((n, obs.shape[1]), dtype=np.float32) for n in lengths]
        act_seq = [np.zeros(n, dtype=np.int64) for n in lengths]
        for t, ((idx, o), (_, a)) in enumerate(zip(rec["obs"], rec["act"], strict=True)):
            for k, r in enumerate(idx):
                obs_seq[r][t] = o[k]
                act_seq[r][t] = a[k]
        all_pos = np.stack(rec["pos"], 1)  # (B, Lmax + 1, 2)
        positions = [all_pos[r, : lengths[r] + 1] for r in range(b)]
        d_prob, q, reward = self._score(demo_index, out, counts, invalid)
        paths = GeneratedPaths(
            demo_index,
            _pad(obs_seq, np.float32),
            _pad(act_seq, np.int64),
            th.as_tensor(np.arange(lengths.max())[None] < lengths[:, None]),
            th.as_tensor(lengths),
            positions,
            out["success"],
            out["collision"],
            d_prob,
            q,
            invalid,
            reward,
        )
        # per path and step: position, cumulative feature counts, refinement flag, heading
        self._last_record = tuple(
            np.stack(rec[k], 1) for k in ("pos", "counts", "invalid", "heading")
        )
        return paths

    def step_rewards(
        self,
        paths: GeneratedPaths,
        rollout_policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        n_rollouts: int,
        deterministic: bool = False,
        generator: th.Generator | None = None,
    ) -> StepRewards:
        lengths = paths.lengths.numpy()
        b = len(lengths)
        all_pos, all_counts, all_invalid, all_heading = self._last_record
        # rows: path r, prefix t (0 <= t < L_r - 1: the path continues after action t), copy n
        path_of = np.repeat(np.arange(b), np.maximum(lengths - 1, 0) * n_rollouts)
        t_of = np.concatenate(
            [np.repeat(np.arange(max(n - 1, 0)), n_rollouts) for n in lengths]
        ).astype(np.int64)
        rewards = np.zeros(tuple(paths.valid.shape))
        rewards[np.arange(b), lengths - 1] = paths.reward
        mc_steps, q_all, inv_all, succ_all = 0, [paths.q], [paths.invalid], [paths.success]
        if len(path_of):
            with th.no_grad():
                (gh, gc), (dh, dc) = _prefix_states(rollout_policy, discriminator, paths)
                pos = all_pos[path_of, t_of + 1].copy()
                prev = all_pos[path_of, t_of]
                obs_next = paths.observations[path_of, t_of + 1].numpy().copy()
                out_counts = all_counts[path_of, t_of + 1].copy()
                out_invalid = all_invalid[path_of, t_of + 1].copy()
                heading = all_heading[path_of, t_of + 1].copy()
                wid = paths.demo_index[path_of]
                starts = (
                    wid,
                    pos,
                    pos - prev,
                    t_of + 1,
                    obs_next,
                    (gh[t_of, :, path_of].transpose(0, 1), gc[t_of, :, path_of].transpose(0, 1)),
                    (dh[t_of, :, path_of].transpose(0, 1), dc[t_of, :, path_of].transpose(0, 1)),
                    out_counts,
                    out_invalid,
                    heading,
                )
                out = self._simulate_chunks(
                    starts, rollout_policy, discriminator, deterministic, generator
                )
            _, q, r = self._score(wid, out, out_counts, out_invalid)
            mean_r = r.reshape(-1, n_rollouts).mean(1)
            first = np.repeat(np.arange(b), np.maximum(lengths - 1, 0))
            t_first = np.concatenate([np.arange(max(n - 1, 0)) for n in lengths]).astype(int)
            rewards[first, t_first] = mean_r
            mc_steps = out["steps"]
            q_all.append(q)
            inv_all.append(out_invalid)
            succ_all.append(out["success"])
        return _step_rewards(paths, rewards, mc_steps, q_all, inv_all, succ_all)


class CopyRollouts(RolloutEngine):
    """Generation and completions by stepping deep copies of an env (any Discrete env).

    On a CrowdNav env Q and the refinement checks use the executed path and the crowd tape
    (exactly as :class:`TapeRollouts`); on other envs Q is undefined (``lambda_`` must be 1)
    and refinement only sees ``info["collision"]``.

    :param env: a single (not vectorised) env; it is copied, never stepped itself.
    :param demos: the demonstrations (scenario seeds are used to reset when known).
    :param reward: how completed paths are scored.
    :param seed: seeds the resets of demonstrations without a scenario seed.
    """

    def __init__(
        self, env: gym.Env, demos: Sequence[Demonstration], reward: RewardConfig, seed: int = 0
    ) -> None:
        if not isinstance(env.action_space, gym.spaces.Discrete):
            raise ValueError(f"SeqGAIL needs a Discrete action space, got {env.action_space}")
        super().__init__(demos, reward, int(env.action_space.n))
        self.env = env
        self.crowdnav = is_crowdnav(env)
        if not self.crowdnav and reward.lambda_ != 1.0:
            raise ValueError(
                "the feature-count objective Q needs a CrowdNav env; on other envs use "
                f"lambda_=1.0 (the discriminator alone), got lambda_={reward.lambda_}"
            )
        self._rng = np.random.default_rng(seed)
        self._snapshots: list[list[gym.Env]] = []

    def _reset(self, i: int) -> tuple[gym.Env, np.ndarray]:
        env = copy.deepcopy(self.env)
        seed = self.demos[i].seed
        if self.crowdnav and seed is not None:
            obs, _ = env.reset(seed=int(seed), options={"scenario_seed": int(seed)})
        else:
            s = int(seed) if seed is not None else int(self._rng.integers(2**31))
            obs, _ = env.reset(seed=s)
        return env, np.asarray(obs, dtype=np.float32)

    def _finish(
        self, env: gym.Env, i: int, info: dict, d_logit: float
    ) -> tuple[float, float, bool, bool, np.ndarray]:
        """(D probability, Q, invalid, success, path) of a finished episode in ``env``."""
        collided = bool(info.get("collision"))
        success = bool(info.get("is_success", False))
        d_prob = float(_sigmoid(d_logit))
        if not self.crowdnav:
            return d_prob, float("nan"), collided, success, np.zeros((0, 2))
        u = env.unwrapped
        path = u.robot_path
        counts = path_feature_counts_on_tape(u.scenario, u.world.tape, path)
        demo = path_feature_counts_on_tape(u.scenario, u.world.tape, self.demos[i].positions)
        goal_distance = float(np.linalg.norm(u.robot_position - u.scenario.robot_goal))
        invalid = path_invalid(path, collided, success, goal_distance, self.reward)
        return d_prob, float(self.reward.q_value(counts, demo)), invalid, success, path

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
        snapshots: list[gym.Env] | None = None,
    ) -> dict[str, Any]:
        """Step ``env`` with ``policy`` from ``obs`` to the end of the episode."""
        observations, actions, steps = [], [], 0
        while True:
            o = th.as_tensor(obs)[None]
            logits, g_state = policy.step_logits(o, g_state)
            a = sample_actions(logits, deterministic, generator)
            d_state = discriminator.step(o, a, d_state)
            observations.append(obs)
            actions.append(int(a[0]))
            obs, _, terminated, truncated, info = env.step(int(a[0]))
            obs = np.asarray(obs, dtype=np.float32)
            steps += 1
            if terminated or truncated:
                break
            if snapshots is not None:
                snapshots.append(copy.deepcopy(env))
        d_prob, q, invalid, success, path = self._finish(
            env, i, info, float(discriminator.logit(d_state)[0])
        )
        return {
            "obs": np.asarray(observations, dtype=np.float32),
            "act": np.asarray(actions, dtype=np.int64),
            "d_prob": d_prob,
            "q": q,
            "invalid": invalid,
            "success": success,
            "collision": bool(info.get("collision")),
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
    ) -> GeneratedPaths:
        demo_index = np.sort(np.asarray(demo_index), kind="stable")
        runs, self._snapshots = [], []
        with th.no_grad():
            for i in demo_index:
                env, obs = self._reset(int(i))
                snaps: list[gym.Env] = []
                runs.append(
                    self._play(
                        env,
                        int(i),
                        obs,
                        policy.core.initial_state(1),
                        discriminator.core.initial_state(1),
                        policy,
                        discriminator,
                        deterministic,
                        generator,
                        snaps,
                    )
                )
                self._snapshots.append(snaps)
        lengths = np.array([len(r["act"]) for r in runs], dtype=np.int64)
        d_prob = np.array([r["d_prob"] for r in runs])
        q = np.array([r["q"] for r in runs])
        invalid = np.array([r["invalid"] for r in runs])
        return GeneratedPaths(
            demo_index,
            _pad([r["obs"] for r in runs], np.float32),
            _pad([r["act"] for r in runs], np.int64),
            th.as_tensor(np.arange(lengths.max())[None] < lengths[:, None]),
            th.as_tensor(lengths),
            [r["path"] for r in runs],
            np.array([r["success"] for r in runs]),
            np.array([r["collision"] for r in runs]),
            d_prob,
            q,
            invalid,
            self.reward.reward(d_prob, q, invalid),
        )

    def step_rewards(
        self,
        paths: GeneratedPaths,
        rollout_policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        n_rollouts: int,
        deterministic: bool = False,
        generator: th.Generator | None = None,
    ) -> StepRewards:
        lengths = paths.lengths.numpy()
        rewards = np.zeros(tuple(paths.valid.shape))
        rewards[np.arange(len(lengths)), lengths - 1] = paths.reward
        qs, invalids, successes, mc_steps = [paths.q], [paths.invalid], [paths.success], 0
        with th.no_grad():
            (gh, gc), (dh, dc) = _prefix_states(rollout_policy, discriminator, paths)
            for r, i in enumerate(paths.demo_index):
                for t in range(lengths[r] - 1):
                    scores = []
                    for _ in range(n_rollouts):
                        run = self._play(
                            copy.deepcopy(self._snapshots[r][t]),
                            int(i),
                            paths.observations[r, t + 1].numpy(),
                            (gh[t, :, r : r + 1], gc[t, :, r : r + 1]),
                            (dh[t, :, r : r + 1], dc[t, :, r : r + 1]),
                            rollout_policy,
                            discriminator,
                            deterministic,
                            generator,
                        )
                        mc_steps += run["steps"]
                        qs.append([run["q"]])
                        invalids.append([run["invalid"]])
                        successes.append([run["success"]])
                        scores.append(
                            self.reward.reward(
                                np.array([run["d_prob"]]),
                                np.array([run["q"]]),
                                np.array([run["invalid"]]),
                            )[0]
                        )
                    rewards[r, t] = np.mean(scores)
        return _step_rewards(paths, rewards, mc_steps, qs, invalids, successes)
