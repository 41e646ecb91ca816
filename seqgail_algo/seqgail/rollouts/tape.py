"""Batched generation and Monte-Carlo completions on CrowdNav's crowd tape.

With ``robot_visible=False`` the crowd's future is a tape, so observations, masks,
collisions and feature counts of *any* batch of hypothetical robot positions are pure batched
functions (:class:`crowdnav_env.sim.world.CrowdWorld`). All N completions of all prefixes of
all paths of a batch advance together: one batched LSTM step of the rollout network, one of
the discriminator, and one ``observe``/``transition`` call per scenario per step. No env
copies, no Python loop per completion.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import torch as th

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.env import CrowdNavEnv
from crowdnav_env.features import path_feature_counts_on_tape, segment_feature_counts_on_tape
from crowdnav_env.metrics import distances_to_polyline, headings, turn_angles
from crowdnav_env.safety import SafetyShield
from crowdnav_env.sim.world import CrowdWorld
from seqgail_algo.common.demonstrations import Demonstration
from seqgail_algo.common.observations import pack, packed_layout
from seqgail_algo.common.recurrent import LSTMState
from seqgail_algo.seqgail.discriminator import SequenceDiscriminator
from seqgail_algo.seqgail.policies import SeqGAILPolicy, sample_actions
from seqgail_algo.seqgail.rewards import RewardConfig
from seqgail_algo.seqgail.rollouts.base import (
    N_COUNTS,
    CommonNoise,
    Completions,
    GeneratedPaths,
    Prefixes,
    RolloutEngine,
    make_paths,
    prefix_states,
    sigmoid,
)

#: The rows :meth:`TapeRollouts._simulate` starts from: its arguments ``wid`` to ``heading``.
_Starts = tuple[
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    LSTMState,
    LSTMState,
    np.ndarray,
    np.ndarray,
    np.ndarray,
]


class TapeTrace(NamedTuple):
    """Per path and step of a :class:`TapeRollouts` batch (entry t: after t actions, so
    (B, L + 1, ...)): where a completion of the prefix restarts from."""

    positions: np.ndarray  # (B, L + 1, 2) robot positions
    #: (B, L + 1, N_COUNTS) cumulative feature counts, then the summed distance of the
    #: points after the start to the demonstrated path (0 without a path term)
    counts: np.ndarray
    invalid: np.ndarray  # (B, L + 1) refinement failed so far (sharp turn)
    heading: np.ndarray  # (B, L + 1) heading of the last move (NaN before any)

    def head(self, k: int) -> TapeTrace:
        """The trace of the first ``k`` paths."""
        return TapeTrace(*(x[:k] for x in self))


class TapeRollouts(RolloutEngine):
    """Batched generation and completions on CrowdNav's crowd tape (see the module doc).

    ``generate`` attaches a :class:`TapeTrace` to its paths; ``step_rewards`` completes from
    it (the engine keeps only its per-scenario world cache between calls).

    :param config: the env options (must have ``robot_visible=False``).
    :param horizon: the episode length, steps.
    :param demos: the demonstrations (with scenario seeds and robot paths).
    :param reward: how completed paths are scored.
    """

    trace_type = TapeTrace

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
        self._packed_dim, image = packed_layout(self._env.observation_space)
        self._vector_dim = self._packed_dim if image is None else image[0]
        self._images = image is not None

    def _observe(self, w: int, pos: np.ndarray, disp: np.ndarray, step: np.ndarray) -> np.ndarray:
        """(B, D) the (packed) observations of rows in world ``w``: for dict observations,
        the costmaps of all rows in one call after the vectors."""
        world = self._worlds[w]
        vec = world.observe(pos, disp, step)[0]
        if not self._images:
            return vec
        return pack({"vector": vec, "costmap": world.costmap(pos, step)})

    def _simulate_chunks(
        self,
        starts: _Starts,
        policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        deterministic: bool,
        generator: th.Generator | None,
        shield: SafetyShield | None,
        noise: CommonNoise | None = None,
    ) -> dict[str, Any]:
        """:meth:`_simulate` on all rows at once, or ``row_chunk`` rows at a time."""
        rows = len(starts[0])
        size = self.row_chunk or rows
        if size >= rows:
            return self._simulate(
                *starts, policy, discriminator, deterministic, generator, shield, noise=noise
            )
        outs = []
        wid, pos, disp, step, obs, g_state, d_state, counts, invalid, heading = starts
        for a in range(0, rows, size):
            r = slice(a, a + size)
            part: _Starts = (
                wid[r],
                pos[r],
                disp[r],
                step[r],
                obs[r],
                (g_state[0][:, r], g_state[1][:, r]),
                (d_state[0][:, r], d_state[1][:, r]),
                counts[r],
                invalid[r],
                heading[r],
            )
            # numpy slices are views: the in-place results land in ``starts``
            outs.append(
                self._simulate(
                    *part,
                    policy,
                    discriminator,
                    deterministic,
                    generator,
                    shield,
                    noise=None if noise is None else noise.rows(r),
                )
            )
        merged: dict[str, Any] = {
            k: np.concatenate([o[k] for o in outs]) for k in outs[0] if k not in ("steps", "record")
        }
        merged.update(steps=sum(o["steps"] for o in outs), record=None)
        return merged

    def world(self, i: int) -> CrowdWorld:
        """The world (scenario + tape) of demonstration ``i`` (built once)."""
        if i not in self._worlds:
            demo = self.demos[i]
            assert demo.seed is not None and demo.positions is not None  # checked by __init__
            seed = int(demo.seed)
            self._env.reset(seed=seed, options={"scenario_seed": seed})
            world = self._env.world
            assert world is not None
            self._worlds[i] = world
            self._demo_counts[i] = path_feature_counts_on_tape(
                world.scenario, world.tape, demo.positions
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
        shield: SafetyShield | None = None,
        record: bool = False,
        first_actions: np.ndarray | None = None,
        noise: CommonNoise | None = None,
    ) -> dict[str, Any]:
        """Run every row (a robot in world ``wid[r]``, rows sorted by world) until it
        succeeds, collides or reaches the horizon, sampling among a ``shield``'s
        ``safe_masks`` when given (``first_actions``: each row's first action instead of a
        sample; ``noise``: common random numbers instead of ``generator``'s). Arrays are
        updated in place."""
        rows = len(pos)
        d_logit, goal_dist = np.zeros(rows), np.zeros(rows)
        success, collision = np.zeros(rows, dtype=bool), np.zeros(rows, dtype=bool)
        steps_run = 0
        rec = _new_record(pos, counts, invalid, heading) if record else None
        ids = np.arange(rows)  # dense state of the rows still moving (compacted as they finish)
        P, M, S, cur = pos.copy(), disp.copy(), step.copy(), obs
        C, inv, hd, W = counts.copy(), invalid.copy(), heading.copy(), wid.copy()
        (gh, gc), (dh, dc) = g_state, d_state
        out_rows = (pos, disp, step, counts, invalid, heading)  # updated in place
        while len(ids):
            o = th.as_tensor(cur)
            safe = None if shield is None else shield.safe_masks(cur[:, : self._vector_dim])
            masks = None if safe is None else th.as_tensor(safe)
            logits, (gh, gc) = policy.step_logits(o, (gh, gc), masks)
            first = first_actions if steps_run == 0 else None
            a = _choose(logits, ids, S, first, deterministic, generator, noise)
            dh, dc = discriminator.step(o, a, (dh, dc))
            a_np = a.numpy()
            if rec is not None:
                rec["obs"].append((ids, cur.copy()))
                rec["act"].append((ids, a_np.copy()))
                rec["mask"].append((ids, safe))
            new_pos, seg, coll, succ, gdist = self._transitions(W, P, a_np, S)
            steps_run += len(ids)
            M = new_pos - P
            hd = _turn(hd, M, inv, self.reward.max_turn)
            C += seg
            P, S = new_pos, S + 1
            done = coll | succ | (self.horizon <= S)
            if record or done.any():  # write the finished (recorded: all) rows back
                _write_back(out_rows, (P, M, S, C, inv, hd), ids, None if record else done)
            if done.any():
                fin = ids[done]
                d_logit[fin] = discriminator.logit((dh[:, done], dc[:, done])).numpy()
                success[fin], collision[fin], goal_dist[fin] = succ[done], coll[done], gdist[done]
                keep = ~done
                ids, P, M, S, C, inv, hd, W = (x[keep] for x in (ids, P, M, S, C, inv, hd, W))
                keep_t = th.as_tensor(keep)
                gh, gc, dh, dc = (x[:, keep_t] for x in (gh, gc, dh, dc))
            if rec is not None:
                _snapshot(rec, pos, counts, invalid, heading)
            cur = np.empty((len(ids), obs.shape[1]), dtype=np.float32)
            for w, lo, hi in self._groups(W):  # the moving rows' next observations
                cur[lo:hi] = self._observe(w, P[lo:hi], M[lo:hi], S[lo:hi])
        invalid |= collision | (~success & (goal_dist > self.reward.goal_tolerance))
        return {
            "d_logit": d_logit,
            "success": success,
            "collision": collision,
            "goal_distance": goal_dist,
            "steps": steps_run,
            "record": rec,
        }

    def _transitions(
        self, W: np.ndarray, P: np.ndarray, a: np.ndarray, S: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One move of every row (in world ``W[r]``, at ``P[r]`` after ``S[r]`` steps, taking
        action ``a[r]``): its new position, its segment's feature counts and path-term
        distance (N_COUNTS columns), collision, success and goal distance."""
        n = len(P)
        new_pos, seg = np.empty((n, 2)), np.empty((n, N_COUNTS))
        coll, succ, gdist = np.empty(n, dtype=bool), np.empty(n, dtype=bool), np.empty(n)
        for w, lo, hi in self._groups(W):
            world = self._worlds[w]
            tr = world.transition(P[lo:hi], a[lo:hi], S[lo:hi])
            new_pos[lo:hi] = tr.positions
            coll[lo:hi] = tr.collision > 0
            succ[lo:hi] = tr.success
            gdist[lo:hi] = tr.goal_distance
            seg[lo:hi, :3] = segment_feature_counts_on_tape(
                world.scenario, world.tape, P[lo:hi], tr.positions, S[lo:hi]
            )
            seg[lo:hi, 3] = self._track(w, tr.positions)
        return new_pos, seg, coll, succ, gdist

    def _track(self, w: int, points: np.ndarray) -> np.ndarray:
        """(n,) distances of ``points`` to demonstration ``w``'s path (zeros without a path
        term: it costs a polyline query per scenario and step)."""
        if not self.reward.path_coef:
            return np.zeros(len(points))
        demo = self.demos[w].positions
        assert demo is not None  # checked by __init__
        return distances_to_polyline(points, demo)

    def _score(
        self,
        demo_rows: np.ndarray,
        out: dict,
        counts: np.ndarray,
        invalid: np.ndarray,
        steps: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(D probability, Q, R) of completed rows after ``steps`` actions each."""
        d_prob = sigmoid(out["d_logit"])
        demo_f = np.stack([self._demo_counts[int(i)] for i in demo_rows])
        q = self.reward.q_value(counts[:, :3], demo_f)
        # the start point lies on the demonstrated path: distance 0
        t = self.reward.path_value(counts[:, 3] / (np.asarray(steps) + 1))
        return d_prob, q, self.reward.reward(d_prob, q, invalid, t)

    def generate(
        self,
        policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        demo_index: np.ndarray,
        deterministic: bool = False,
        generator: th.Generator | None = None,
        shield: SafetyShield | None = None,
        trace: bool = True,  # the tape's trace costs nothing: always kept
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
        obs = np.empty((b, self._packed_dim), dtype=np.float32)
        for w, lo, hi in self._groups(demo_index):
            obs[lo:hi] = self._observe(w, pos[lo:hi], disp[lo:hi], step[lo:hi])
        counts = np.zeros((b, N_COUNTS))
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
                shield,
                record=True,
            )
        rec = out["record"]
        lengths = step.copy()
        n = self.n_actions
        obs_seq = [np.zeros((k, obs.shape[1]), dtype=np.float32) for k in lengths]
        act_seq = [np.zeros(k, dtype=np.int64) for k in lengths]
        mask_seq = None if shield is None else [np.zeros((k, n), dtype=bool) for k in lengths]
        steps = zip(rec["obs"], rec["act"], rec["mask"], strict=True)
        for t, ((idx, o), (_, a), (_, m)) in enumerate(steps):
            for k, r in enumerate(idx):
                obs_seq[r][t] = o[k]
                act_seq[r][t] = a[k]
                if mask_seq is not None:
                    mask_seq[r][t] = m[k]
        kept = TapeTrace(*(np.stack(rec[k], 1) for k in ("pos", "counts", "invalid", "heading")))
        positions = [kept.positions[r, : lengths[r] + 1] for r in range(b)]
        d_prob, q, reward = self._score(demo_index, out, counts, invalid, lengths)
        return make_paths(
            demo_index,
            obs_seq,
            act_seq,
            lengths,
            positions,
            out["success"],
            out["collision"],
            d_prob,
            q,
            invalid,
            reward,
            kept,
            mask_seq,
        )

    @staticmethod
    def _restarts(
        paths: GeneratedPaths,
        path: np.ndarray,
        k: np.ndarray,
        g_states: LSTMState,
        d_states: LSTMState,
    ) -> _Starts:
        """The rows :meth:`_simulate` starts from to go on from path ``path[r]`` after its
        first ``k[r]`` actions (fresh arrays: it updates them in place); the states are
        :func:`prefix_states`'s, entry k after k actions."""
        trace: TapeTrace = paths.trace
        (gh, gc), (dh, dc) = g_states, d_states
        pos = trace.positions[path, k].copy()
        prev = trace.positions[path, np.maximum(k - 1, 0)]  # the start: no move yet
        return (
            paths.demo_index[path],
            pos,
            pos - prev,
            k.copy(),
            paths.observations[path, k].numpy().copy(),
            (gh[k, :, path].transpose(0, 1), gc[k, :, path].transpose(0, 1)),
            (dh[k, :, path].transpose(0, 1), dc[k, :, path].transpose(0, 1)),
            trace.counts[path, k].copy(),
            trace.invalid[path, k].copy(),
            trace.heading[path, k].copy(),
        )

    def action_values(
        self,
        paths: GeneratedPaths,
        path: np.ndarray,
        t: np.ndarray,
        actions: np.ndarray,
        rollout_policy: SeqGAILPolicy,
        discriminator: SequenceDiscriminator,
        n_rollouts: int,
        deterministic: bool = False,
        generator: th.Generator | None = None,
        shield: SafetyShield | None = None,
    ) -> np.ndarray:
        """Q(s, a): the mean reward of ``n_rollouts`` completions after taking ``actions[j]``
        in the state before action ``t[j]`` of path ``path[j]`` (instead of the generated
        action), e.g. the expert's or sampled alternatives; (P,) float64. Completion k of
        entry j samples with common random numbers drawn from ``generator`` for (j, k): two
        calls with equally seeded generators compare actions under the same noise.

        :param paths: paths from this engine's :meth:`generate`.
        """
        path, t = np.asarray(path, dtype=np.int64), np.asarray(t, dtype=np.int64)
        if not len(path):
            return np.zeros(0)
        if (t < 0).any() or (t >= paths.lengths.numpy()[path]).any():
            raise ValueError("every t must be a step of its path (0 <= t < length)")
        for i in np.unique(paths.demo_index[path]):
            self.world(int(i))
        order = np.argsort(paths.demo_index[path], kind="stable")  # rows sorted by world
        row_path = np.repeat(path[order], n_rollouts)
        noise = None
        if not deterministic:
            gumbel = CommonNoise.draw(
                len(path), n_rollouts, self.horizon, self.n_actions, generator
            )
            copy_of = np.tile(np.arange(n_rollouts), len(path))
            noise = CommonNoise(gumbel, np.stack([np.repeat(order, n_rollouts), copy_of], 1))
        with th.no_grad():
            states = prefix_states(rollout_policy, discriminator, paths)
            starts = self._restarts(paths, row_path, np.repeat(t[order], n_rollouts), *states)
            out = self._simulate(
                *starts,
                rollout_policy,
                discriminator,
                deterministic,
                generator,
                shield,
                first_actions=np.repeat(np.asarray(actions, dtype=np.int64)[order], n_rollouts),
                noise=noise,
            )
        wid, steps, counts, invalid = starts[0], starts[3], starts[7], starts[8]
        _, _, r = self._score(wid, out, counts, invalid, steps)
        values = np.empty(len(path))
        values[order] = r.reshape(-1, n_rollouts).mean(1)
        return values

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
        """All ``n_rollouts`` completions of all prefixes as one batch of rows (path r,
        prefix t, copy n), restarted from the :class:`TapeTrace` after action t; copy n of
        every prefix of path r samples with the same :class:`CommonNoise`."""
        path_of = np.repeat(prefixes.path, n_rollouts)
        for i in np.unique(paths.demo_index):
            self.world(int(i))
        k = np.repeat(prefixes.t, n_rollouts) + 1  # actions taken before the restart
        starts = self._restarts(paths, path_of, k, g_states, d_states)
        wid, out_steps, out_counts, out_invalid = starts[0], starts[3], starts[7], starts[8]
        noise = None
        if not deterministic:  # common random numbers across the prefixes of a path
            b = len(paths.lengths)
            gumbel = CommonNoise.draw(b, n_rollouts, self.horizon, self.n_actions, generator)
            copy_of = np.tile(np.arange(n_rollouts), len(prefixes.path))
            noise = CommonNoise(gumbel, np.stack([path_of, copy_of], axis=1))
        out = self._simulate_chunks(
            starts, rollout_policy, discriminator, deterministic, generator, shield, noise
        )
        _, q, r = self._score(wid, out, out_counts, out_invalid, out_steps)
        return Completions(
            r.reshape(-1, n_rollouts).mean(1), out["steps"], q, out_invalid, out["success"]
        )


def _choose(
    logits: th.Tensor,
    rows: np.ndarray,
    steps: np.ndarray,
    first_actions: np.ndarray | None,
    deterministic: bool,
    generator: th.Generator | None,
    noise: CommonNoise | None,
) -> th.Tensor:
    """The actions of ``rows`` (after ``steps`` steps): ``first_actions`` when given, else
    from the common random numbers ``noise`` when given (and not ``deterministic``), else
    sampled with ``generator``."""
    if first_actions is not None:
        return th.as_tensor(np.asarray(first_actions, dtype=np.int64))
    if noise is not None and not deterministic:
        return noise.actions(logits, rows, steps)
    return sample_actions(logits, deterministic, generator)


def _turn(
    heading: np.ndarray, moves: np.ndarray, invalid: np.ndarray, max_turn: float
) -> np.ndarray:
    """The headings after ``moves`` (kept where a row did not move); marks ``invalid`` (in
    place) the rows that turned by more than ``max_turn`` (rad)."""
    h_new = headings(moves)
    invalid |= turn_angles(heading, h_new) > max_turn
    return np.where(np.isnan(h_new), heading, h_new)


def _write_back(
    out: Sequence[np.ndarray], state: Sequence[np.ndarray], ids: np.ndarray, done: np.ndarray | None
) -> None:
    """Write the dense ``state`` of the rows ``ids`` (only those ``done``; None: all) into
    the rows' arrays ``out``."""
    rows, sel = (ids, slice(None)) if done is None else (ids[done], done)
    for o, x in zip(out, state, strict=True):
        o[rows] = x[sel]


#: What :meth:`TapeRollouts._simulate` records of every row after each step (and before the
#: first), besides each step's observations, actions and masks.
_RECORDED = ("pos", "counts", "invalid", "heading")


def _new_record(*arrays: np.ndarray) -> dict[str, list]:
    """An empty record of a simulation, with the ``_RECORDED`` ``arrays`` at its start."""
    rec: dict[str, list] = {k: [] for k in ("obs", "act", "mask", *_RECORDED)}
    _snapshot(rec, *arrays)
    return rec


def _snapshot(rec: dict[str, list], *arrays: np.ndarray) -> None:
    """Append copies of the ``_RECORDED`` ``arrays`` to ``rec``."""
    for k, v in zip(_RECORDED, arrays, strict=True):
        rec[k].append(v.copy())
