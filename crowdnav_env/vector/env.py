"""A natively batched Gymnasium vector env: every env's robot in one kernel call per step."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from crowdnav_env import metrics
from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.env import (
    RESET_OPTIONS,
    CrowdNavEnv,
    check_reset_options,
    check_scenario_seed,
    episode_seed,
)
from crowdnav_env.metrics_kernels import path_shapes
from crowdnav_env.scenarios import make_scenario
from crowdnav_env.sim import chipmunk
from crowdnav_env.sim.world import (
    COLLISION_NAMES,
    REWARD_TERMS,
    append_candidate_slots,
    lattice_and_reach,
    ray_directions,
    reward_params,
)
from crowdnav_env.vector import kernels
from crowdnav_env.vector.batch import WorldBatch

#: Reset options of the vector env: the single env's plus Gymnasium's ``reset_mask``.
VECTOR_RESET_OPTIONS = (*RESET_OPTIONS, "reset_mask")
_COLLISIONS = np.array([COLLISION_NAMES[k] for k in range(3)], dtype=object)


class StepRows(NamedTuple):
    """What stepping some envs (``rows``) gave, row ``j`` for env ``rows[j]``."""

    rows: np.ndarray  # (R,) env indices
    reward: np.ndarray  # (R,)
    terminated: np.ndarray  # (R,) bool
    truncated: np.ndarray  # (R,) bool: the episode reached its length
    success: np.ndarray  # (R,) bool
    collision: np.ndarray  # (R,) object: None / "human" / "obstacle"
    min_gap: np.ndarray  # (R,) m
    reward_terms: np.ndarray  # (R, 4) in REWARD_TERMS order
    episode_metrics: dict[int, dict[str, Any]]  # env -> metrics, for the episodes that ended


class CrowdNavVectorEnv(VectorEnv):
    """``num_envs`` CrowdNav envs stepped together: one compiled call a step advances the
    crowds that need frames, moves every robot (continuous collisions, rewards) and observes
    every env (observations, masks); the resets are one more for every family but the UPO
    scenes (the module docs of :mod:`crowdnav_env.vector.batch`). With
    ``robot_visible=True`` each env's crowd is stepped in Python first.

    Each env's trajectory is bit for bit that of a ``gym.make(id)`` env reset with the same
    seed (``reset(seed=s)`` seeds env ``i`` with ``s + i``, as ``SyncVectorEnv`` does), and
    the infos are laid out as Gymnasium's vector envs lay them out (``info[key]`` an array,
    ``info["_" + key]`` the mask of the envs that have it). Autoreset is Gymnasium 1.x's
    next-step mode: the step after an episode ends resets that env (its action is ignored,
    its reward 0) and returns the reset observation and info.

    :param num_envs: number of envs, >= 1.
    :param max_episode_steps: episode length in steps (truncation); None for the config's
        ``time_limit`` (default 25 s = 100 steps).
    :param render_mode: must be None (render single envs with ``gym.make``).
    :param config: the env options as a :class:`CrowdNavConfig`, or pass them as keywords.
    :param options: the single env's options (:class:`CrowdNavConfig`'s fields).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    single_action_space: spaces.Discrete

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        config: CrowdNavConfig | None = None,
        **options: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer):
            raise TypeError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if render_mode is not None:
            raise ValueError(
                f"CrowdNavVectorEnv does not render (render_mode must be None, got "
                f"{render_mode!r}); render a single env made with gym.make"
            )
        #: A single env with the same options (never stepped): spaces, config, horizon.
        self.crowdnav_template = CrowdNavEnv(config=config, **options)
        if max_episode_steps is not None:
            self.crowdnav_template.set_horizon(int(max_episode_steps))
        self.config = self.crowdnav_template.config
        self.horizon = self.crowdnav_template.horizon
        self.num_envs = int(num_envs)
        self.render_mode = None
        self.single_observation_space = self.crowdnav_template.observation_space
        self.single_action_space = self.crowdnav_template.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        n, h = self.num_envs, self.horizon
        self.worlds = WorldBatch(n, self.config, h)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._scenario_seeds = np.zeros(n, dtype=np.int64)
        self._pos = np.zeros((n, 2))
        self._disp = np.zeros((n, 2))
        self._t = np.zeros(n, dtype=np.int64)
        self._path = np.zeros((n, h + 1, 2))
        self._min_gap = np.full(n, np.inf)
        self._discomfort = np.zeros(n, dtype=np.int64)
        self._mask = np.zeros((n, self.single_action_space.n), dtype=bool)
        self._autoreset = np.zeros(n, dtype=bool)
        self._ready = np.zeros(n, dtype=bool)
        self._all_ready = False
        self._all = np.arange(n)
        c = self.config
        self._lattice, self._reach = lattice_and_reach(c)
        self._ray_local = ray_directions(c.n_rays)
        self._reward_params = reward_params(c)
        #: The open families' robot start, a row per env (``reset_rows``'s starts).
        #: Width of the kernels' flat observations (before the candidate slots).
        self._kernel_obs_dim = 4 + 6 * c.k_nearest + c.n_rays + len(self._lattice)
        self._fused_cache: tuple[int, tuple[tuple[Any, ...], ...]] | None = None

    # ------------------------------------------------------------------------ queries
    def action_masks(self) -> np.ndarray:
        """(num_envs, n) bool: each env's allowed actions at its current observation."""
        self._check_ready()
        return self._mask.copy()

    @property
    def robot_positions(self) -> np.ndarray:
        """(num_envs, 2) robot positions."""
        return self._pos.copy()

    @property
    def step_counts(self) -> np.ndarray:
        """(num_envs,) steps since each env's reset."""
        return self._t.copy()

    @property
    def scenario_seeds(self) -> np.ndarray:
        """(num_envs,) each env's current scenario seed."""
        return self._scenario_seeds.copy()

    #: Per-env state a single env has as an attribute, read by :meth:`env_attr`.
    ENV_ATTRS = (
        "robot_position",
        "step_count",
        "scenario",
        "robot_path",
        "last_displacement",
        "world",
    )

    def env_attr(self, env: int, name: str) -> Any:
        """Env ``env``'s value of a single env's per-env attribute (:data:`ENV_ATTRS`), a
        copy as the single env's properties return; ``ResetNeeded`` before its reset."""
        if not self._ready[env]:
            raise gym.error.ResetNeeded("call reset() before using the env")
        if name == "robot_position":
            return self._pos[env].copy()
        if name == "step_count":
            return int(self._t[env])
        if name == "scenario":
            return self.worlds.scenario(env)
        if name == "robot_path":
            return self._path[env, : self._t[env] + 1].copy()
        if name == "last_displacement":
            return self._disp[env].copy()
        if name == "world":
            return self.worlds.world(env)
        raise AttributeError(f"not a per-env attribute: {name!r}; they are {self.ENV_ATTRS}")

    def candidate_points(self, env: int) -> np.ndarray:
        """(n, 2) env ``env``'s action end points, as the single env's ``candidate_points()``."""
        world = self.env_attr(env, "world")
        return world.candidate_points(self._pos[env][None])[0]

    def _check_ready(self) -> None:
        if not self._all_ready:
            raise gym.error.ResetNeeded("call reset() before using the vector env")

    # ------------------------------------------------------------------------------ API
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[Any, dict[str, Any]]:
        """Reset every env (or those of ``options["reset_mask"]``).

        Every argument is checked before any env changes: a refused call leaves them all as
        they were. The errors are those of a ``SyncVectorEnv`` of single envs: a bad seed is
        the single env's ``gymnasium.error.Error``, a bad mask Gymnasium's ``TypeError`` /
        ``ValueError``.

        :param seed: None, an int (env ``i`` gets ``seed + i``) or one seed per env (each
            None or an int >= 0, as ``Env.reset`` takes).
        :param options: ``scenario_seed`` (an int for every env, or one per env) and
            ``reset_mask`` ((num_envs,) bool numpy array: reset only these envs). Gymnasium
            gives no observation for an env never reset (``SyncVectorEnv`` fails on it), so a
            mask must cover every env not reset yet: else a ``ValueError``.
        """
        seeds = self._seeds(seed)
        opts = check_reset_options(options, VECTOR_RESET_OPTIONS)
        rows = self._reset_mask_rows(opts.get("reset_mask"))
        scenario_seeds = self._option_scenario_seeds(opts.get("scenario_seed"))
        infos = self.reset_rows(rows, [seeds[e] for e in rows], scenario_seeds)
        obs = self.observe_rows(self._all)
        self._autoreset[rows] = False
        return obs, infos

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Step every env (next-step autoreset: envs whose episode ended last step reset)."""
        self._check_ready()
        a = self.check_actions(actions)
        if not self.config.robot_visible:
            return self._step_fused(a)
        n = self.num_envs
        resetting = self._autoreset
        any_reset = bool(resetting.any())
        stepping = np.flatnonzero(~resetting) if any_reset else self._all
        res = self.step_rows(stepping, a[stepping] if any_reset else a)
        if any_reset:
            reward = np.zeros(n)
            terminated = np.zeros(n, dtype=bool)
            truncated = np.zeros(n, dtype=bool)
            reward[stepping] = res.reward
            terminated[stepping] = res.terminated
            truncated[stepping] = res.truncated
        else:
            reward, terminated, truncated = res.reward, res.terminated, res.truncated
        infos = self._step_infos(res)
        if any_reset:
            rows = np.flatnonzero(resetting)
            reset_infos = self.reset_rows(rows, [None] * len(rows), None)
            infos = self._merge(infos, reset_infos)
        obs = self.observe_rows(self._all)
        self._autoreset = terminated | truncated
        return obs, reward, terminated, truncated, infos

    # ---------------------------------------------------------- rows (also for the SB3 VecEnv)
    def reset_rows(
        self,
        rows: np.ndarray,
        seeds: Sequence[int | None],
        scenario_seeds: Sequence[int | None] | None,
    ) -> dict[str, Any]:
        """Start a new episode in envs ``rows`` (re-seeding those given a seed); returns
        their reset infos, vector-laid-out. Observe them with :meth:`observe_rows`. A bad seed
        raises ``gymnasium.error.Error`` (as ``Env.reset`` does) before any env changes."""
        n = self.num_envs
        seed_out = np.zeros(n, dtype=np.int64)
        family_out = np.full(n, None, dtype=object)
        has = np.zeros(n, dtype=bool)
        fresh = {  # made first: a bad seed raises (the single env's error) before any change
            env: seeding.np_random(seeds[j])[0]
            for j, env in enumerate(rows.tolist())
            if seeds[j] is not None or self._rngs[env] is None
        }
        if self.worlds.batched:  # one compiled call for every env's world
            drawn = np.array(
                [self._next_seed(env, fresh, scenario_seeds) for env in rows.tolist()],
                dtype=np.int64,
            )
            starts, families = self.worlds.load_batched(rows, drawn)
            self._scenario_seeds[rows] = drawn
            seed_out[rows], family_out[rows], has[rows] = drawn, families, True
        else:  # the scenario objects made in Python, an env at a time (UPO, robot_visible)
            starts = np.empty((len(rows), 2))
            c = self.config
            for j, env in enumerate(rows.tolist()):
                s = self._next_seed(env, fresh, scenario_seeds)
                scenario = make_scenario(c.scenario, s, c.human_params, c.scenario_options)
                self.worlds.load(env, scenario)
                self._scenario_seeds[env] = s
                starts[j] = scenario.robot_start
                seed_out[env], family_out[env], has[env] = s, scenario.family, True
        self._all_ready = kernels.begin_rows(
            rows,
            starts,
            self._pos,
            self._path,
            self._disp,
            self._t,
            self._min_gap,
            self._discomfort,
            self._ready,
        )
        return {
            "scenario_seed": seed_out,
            "_scenario_seed": has,
            "scenario": family_out,
            "_scenario": has.copy(),
        }

    def _next_seed(
        self,
        env: int,
        fresh: dict[int, np.random.Generator],
        scenario_seeds: Sequence[int | None] | None,
    ) -> int:
        """Env ``env``'s next scenario seed: given in ``scenario_seeds``, or drawn from its
        generator (``fresh[env]`` replaces it first), as a single env's reset draws it."""
        rng = fresh[env] if env in fresh else self._rngs[env]
        assert rng is not None
        self._rngs[env] = rng
        given = scenario_seeds[env] if scenario_seeds is not None else None
        return episode_seed(self.config, rng, given)

    def _episode_metrics(
        self, env: int, success: bool, collision: str | None, shape: Any
    ) -> dict[str, Any]:
        """Env ``env``'s ``episode_metrics`` at the end of its episode, its path's
        (length, heading change, jerk) being ``shape``."""
        return metrics.metrics_of_episode(
            int(self._t[env]),
            self.config.dt,
            bool(success),
            collision,
            float(self._min_gap[env]),
            int(self._discomfort[env]),
            (float(shape[0]), float(shape[1]), float(shape[2])),
        )

    def step_rows(self, rows: np.ndarray, actions: np.ndarray) -> StepRows:
        """Move the robots of envs ``rows`` along ``actions`` (validated ints), one kernel
        call for all of them; updates their state and returns the outcome."""
        c, w = self.config, self.worlds
        if c.robot_visible:
            w.record(rows, self._pos[rows])
        w.ensure(rows, self._t[rows] + 1)
        code, gap, success, reward, terms, terminated, truncated = kernels.step_many(
            rows,
            self._pos,
            actions,
            self._t,
            self._disp,
            self._path,
            self._min_gap,
            self._discomfort,
            float(c.discomfort_dist),
            self.horizon,
            w.goals,
            self._lattice,
            w.tape_pos,
            w.human_r,
            w.n_humans,
            w.robot_r,
            w.seg_a,
            w.seg_b,
            w.n_segments,
            self._reward_params,
        )
        collision = _COLLISIONS[code]
        ended = {}
        done = np.flatnonzero(terminated | truncated)
        if len(done):  # the ended episodes' path shapes in one compiled call
            envs = rows[done]
            shapes = path_shapes(envs, self._path, self._t, float(c.dt), metrics.MIN_HEADING_STEP)
            for k, (j, env) in enumerate(zip(done.tolist(), envs.tolist(), strict=True)):
                shape = (shapes[0][k], shapes[1][k], shapes[2][k])
                ended[env] = self._episode_metrics(env, success[j], collision[j], shape)
        return StepRows(rows, reward, terminated, truncated, success, collision, gap, terms, ended)

    def observe_rows(self, rows: np.ndarray) -> Any:
        """Observations of envs ``rows`` (one kernel call; the costmaps of
        ``observation="dict"`` one call per env); updates their action masks."""
        c, w = self.config, self.worlds
        # Frame t of every env is packed already: load packs frame 0 and step_rows frame t.
        vec, masks = kernels.observe_many(
            rows,
            self._pos,
            self._disp,
            self._t,
            float(self.horizon),
            w.goals,
            w.tape_pos,
            w.tape_vel,
            w.human_r,
            w.n_humans,
            w.robot_r,
            float(c.sensor_range),
            c.k_nearest,
            self._ray_local,
            float(c.ray_range),
            w.seg_a,
            w.seg_b,
            w.n_segments,
            self._lattice,
            self._reach,
        )
        self._mask[rows] = masks
        return self._finish_observations(vec, rows)

    def _finish_observations(self, vec: np.ndarray, rows: np.ndarray) -> Any:
        """Envs ``rows``' observations from their kernel part ``vec``: the candidate slots
        appended and, for ``observation="dict"``, the costmaps (one call per env)."""
        c, w = self.config, self.worlds
        vec = append_candidate_slots(  # cost_to_go: one call per env (its own goal distance)
            vec,
            c,
            self._lattice,
            lambda: np.stack([w.world(e).cost_to_go(self._pos[e][None])[0] for e in rows.tolist()]),
        )
        if c.observation != "dict":
            return vec
        costmaps = [
            w.world(e).costmap(self._pos[e][None], self._t[e][None])[0] for e in rows.tolist()
        ]
        return {"vector": vec, "costmap": np.stack(costmaps)}

    # --------------------------------------------------------------------- fused step
    def _step_fused(self, a: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict]:
        """:meth:`step` for crowds that ignore the robot: the envs that reset first (their
        worlds do not touch the others'), then one compiled call steps the others and
        observes every env (:func:`~crowdnav_env.vector.kernels.step_observe_all`). The same
        episodes, observations and infos as stepping by rows, bit for bit."""
        n = self.num_envs
        resetting = self._autoreset
        reset_infos = None
        if resetting.any():
            rows = np.flatnonzero(resetting)
            reset_infos = self.reset_rows(rows, [None] * len(rows), None)
        stepping = ~resetting
        out = (
            np.empty(n),
            np.empty(n, dtype=bool),
            np.empty(n, dtype=bool),
            np.empty(n, dtype=bool),
            np.empty(n, dtype=np.int8),
            np.empty(n),
            np.empty((n, len(REWARD_TERMS))),
            np.empty((n, 3)),
            np.zeros((n, self._kernel_obs_dim), dtype=np.float32),  # empty slots stay 0
            self._mask,
        )
        robot, world, crowd, chip, consts = self._fused_arguments()
        kernels.step_observe_all(stepping, a, robot, world, crowd, chip, consts, out)
        reward, terminated, truncated, success, code, gap, terms, shapes, vec, _ = out
        infos: dict[str, Any] = {}
        stepped = np.flatnonzero(stepping)
        if len(stepped):
            collision = _COLLISIONS[code]
            ended = {}
            for env in stepped[(terminated | truncated)[stepped]].tolist():
                ended[env] = self._episode_metrics(env, success[env], collision[env], shapes[env])
            infos = self._infos_of(stepping.copy(), success, collision, gap, terms, ended)
        if reset_infos is not None:
            infos = self._merge(infos, reset_infos)
        obs = self._finish_observations(vec, self._all)
        self._autoreset = terminated | truncated
        return obs, reward, terminated, truncated, infos

    def _fused_arguments(self) -> tuple[tuple[Any, ...], ...]:
        """:func:`~crowdnav_env.vector.kernels.step_observe_all`'s grouped arguments (made
        again after the world batch's padded arrays grow)."""
        w = self.worlds
        if self._fused_cache is not None and self._fused_cache[0] == w.layout_version:
            return self._fused_cache[1]
        c = self.config
        robot = (self._pos, self._disp, self._t, self._path, self._min_gap, self._discomfort)
        world = (
            w.goals,
            w.tape_pos,
            w.tape_vel,
            w.human_r,
            w.n_humans,
            w.robot_r,
            w.seg_a,
            w.seg_b,
            w.n_segments,
            w.filled,
            w.n_waypoints,
            w.n_edges,
            w.edge_a,
            w.edge_b,
            w.cycle,
        )
        crowd = (
            w.crowd_pos,
            w.crowd_vel,
            w.crowd_head,
            w.waypoints,
            w.waypoint_index,
            w.speeds,
            w.stopped,
            w.speed_cap,
        )
        chip = (w.records, w.record_rows, w.blocks.view(np.int32), w.space, w.data)
        consts = (
            self.horizon,
            w.chunk,
            w.frames,
            float(c.discomfort_dist),
            self._lattice,
            self._reach,
            self._ray_local,
            float(c.ray_range),
            float(c.sensor_range),
            c.k_nearest,
            self._reward_params,
            w.constants,
            w.substeps,
            chipmunk.COUNTER_INDEX,
            chipmunk.SET_BODIES,
            chipmunk.GET_BODIES,
            chipmunk.EACH_BODY,
            chipmunk.SPACE_STEP,
            float(c.dt),
            metrics.MIN_HEADING_STEP,
        )
        args = (robot, world, crowd, chip, consts)
        self._fused_cache = (w.layout_version, args)
        return args

    # ------------------------------------------------------------------------- helpers
    def check_actions(self, actions: Any) -> np.ndarray:
        """``actions`` as (num_envs,) int64 in [0, n); ``TypeError`` / ``ValueError`` else."""
        n, k = self.num_envs, self.single_action_space.n
        a = np.asarray(actions)
        if a.dtype.kind not in "iu":
            raise TypeError(
                f"actions must be integers (one per env, shape ({n},)), got dtype {a.dtype}"
            )
        if a.shape != (n,):
            raise ValueError(f"actions must have shape ({n},) (one per env), got {a.shape}")
        a = a.astype(np.int64, copy=False)
        if kernels.out_of_range(a, k):
            raise ValueError(f"actions must be in [0, {k}), got {a.tolist()}")
        return a

    def _reset_mask_rows(self, mask: Any) -> np.ndarray:
        """The envs a ``reset_mask`` resets (all for None); Gymnasium's errors for a bad one,
        a ``ValueError`` for one leaving an env that was never reset."""
        n = self.num_envs
        if mask is None:
            return self._all
        if not isinstance(mask, np.ndarray):
            raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
        if mask.shape != (n,):
            raise ValueError(f"`options['reset_mask']` must have shape `({n},)`, got {mask.shape}")
        if mask.dtype != np.bool_:
            raise TypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
        if not mask.any():
            raise ValueError(
                "`options['reset_mask']` must contain a boolean array with at least one True "
                f"value, got reset_mask={mask}"
            )
        never = np.flatnonzero(~mask & ~self._ready)
        if len(never):
            raise ValueError(
                f"`options['reset_mask']` leaves envs {never.tolist()} that were never reset, "
                "which have no observation: reset them too (or reset every env first)"
            )
        return np.flatnonzero(mask)

    def _seeds(self, seed: int | Sequence[int | None] | None) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, int | np.integer):
            if isinstance(seed, bool):
                raise TypeError(f"seed must be None, an int or {n} seeds, got {seed!r}")
            return [int(seed) + i for i in range(n)]
        if isinstance(seed, str | bytes) or not isinstance(seed, Sequence | np.ndarray):
            seeding.np_random(seed)  # type: ignore[arg-type]  # the single env's error
            raise TypeError(f"seed must be None, an int or {n} seeds, got {seed!r}")
        seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"seed must be None, an int or {n} seeds, got {len(seeds)} seeds")
        return seeds

    def _option_scenario_seeds(self, value: Any) -> list[int | None] | None:
        if value is None:
            return None
        if isinstance(value, int | np.integer) and not isinstance(value, bool):
            return [check_scenario_seed(value)] * self.num_envs
        values = list(value)
        if len(values) != self.num_envs:
            raise ValueError(
                f"scenario_seed must be an int or {self.num_envs} seeds, got {len(values)}"
            )
        return [None if v is None else check_scenario_seed(v) for v in values]

    def _step_infos(self, res: StepRows) -> dict[str, Any]:
        """The stepped envs' infos as a vector env lays them out (``_key`` masks)."""
        n, rows = self.num_envs, res.rows
        if not len(rows):
            return {}
        if rows is self._all or np.array_equal(rows, self._all):  # every env, in order
            has = np.ones(n, dtype=bool)
            success, collision, gap = res.success, res.collision, res.min_gap
            columns = res.reward_terms.T.copy()
        else:
            has = np.zeros(n, dtype=bool)
            has[rows] = True
            success = np.zeros(n, dtype=bool)
            success[rows] = res.success
            collision = np.full(n, None, dtype=object)
            collision[rows] = res.collision
            gap = np.zeros(n)
            gap[rows] = res.min_gap
            columns = np.zeros((len(REWARD_TERMS), n))
            columns[:, rows] = res.reward_terms.T
        return self._infos_of(has, success, collision, gap, columns.T, res.episode_metrics)

    def _infos_of(
        self,
        has: np.ndarray,
        success: np.ndarray,
        collision: np.ndarray,
        gap: np.ndarray,
        terms: np.ndarray,
        ended: dict[int, dict[str, Any]],
    ) -> dict[str, Any]:
        """A step's infos as a vector env lays them out: the stepped envs ``has`` (bool),
        their success, collision, gap and reward terms (N, 4), per env (zeros elsewhere),
        and the ended episodes' metrics."""
        columns = terms.T.copy()
        reward_terms: dict[str, Any] = {}
        for k, name in enumerate(REWARD_TERMS):
            reward_terms[name], reward_terms["_" + name] = columns[k], has.copy()
        infos: dict[str, Any] = {
            "is_success": success,
            "_is_success": has,
            "collision": collision,
            "_collision": has.copy(),
            "min_human_distance": gap,
            "_min_human_distance": has.copy(),
            "reward_terms": reward_terms,
            "_reward_terms": has.copy(),
        }
        if ended:
            infos["episode_metrics"], infos["_episode_metrics"] = self._metrics_infos(ended)
        return infos

    def _metrics_infos(self, ended: dict[int, dict[str, Any]]) -> tuple[dict[str, Any], Any]:
        """The ended episodes' ``episode_metrics`` laid out as Gymnasium's ``_add_info``
        lays out a dict info (each key an array typed by the first env's value, its mask)
        and the envs' mask."""
        envs = list(ended)
        has = np.zeros(self.num_envs, dtype=bool)
        has[envs] = True
        out: dict[str, Any] = {}
        for key, value in ended[envs[0]].items():
            if type(value) in (int, float, bool):
                column = np.zeros(self.num_envs, dtype=type(value))
            else:
                column = np.full(self.num_envs, None, dtype=object)
            for env in envs:
                column[env] = ended[env][key]
            out[key], out["_" + key] = column, has.copy()
        return out, has

    def _merge(self, infos: dict[str, Any], other: dict[str, Any]) -> dict[str, Any]:
        """Infos of disjoint envs merged (keys absent on one side are added)."""
        for key, value in other.items():
            if key.startswith("_"):
                continue
            if key in infos:
                mask = other["_" + key]
                infos[key][mask] = value[mask]
                infos["_" + key] = infos["_" + key] | mask
            else:
                infos[key], infos["_" + key] = value, other["_" + key]
        return infos

    def __repr__(self) -> str:
        name = self.spec.id if self.spec is not None else self.config.scenario
        return f"CrowdNavVectorEnv({name}, num_envs={self.num_envs})"


def make_vec(env_id: str = "CrowdNav-v0", num_envs: int = 1, **options: Any) -> CrowdNavVectorEnv:
    """A :class:`CrowdNavVectorEnv` of a registered CrowdNav id: its options, overridden by
    ``options``, and its ``max_episode_steps`` (or ``options["max_episode_steps"]``).

    ``gym.make_vec(id, num_envs)`` builds the same (the ids' ``vector_entry_point``).
    """
    spec = gym.spec(env_id)
    if spec.entry_point != "crowdnav_env.env:CrowdNavEnv":
        raise ValueError(f"{env_id!r} is not a CrowdNav id (its entry point is {spec.entry_point})")
    kwargs = {**spec.kwargs, **options}
    kwargs.setdefault("max_episode_steps", spec.max_episode_steps)
    env = CrowdNavVectorEnv(num_envs, **kwargs)
    env.spec = spec
    return env
