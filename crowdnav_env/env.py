"""The ``CrowdNav-v0`` Gymnasium environment."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from crowdnav_env import metrics
from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.scenarios import Scenario, make_scenario
from crowdnav_env.sim.crowd import CrowdSimulator
from crowdnav_env.sim.tape import CrowdTape
from crowdnav_env.sim.world import (
    COLLISION_NAMES,
    COST_TO_GO_CLIP,
    COSTMAP_CHANNELS,
    GAP_RANGE,
    PERSON_FEATURES,
    REWARD_TERMS,
    CrowdWorld,
    flat_dim,
    mask_slice_of,
)
from crowdnav_env.sim.world_kernels import OBS_MAX_DISTANCE, OBS_MAX_SPEED
from crowdnav_env.splits import SPLITS
from crowdnav_env.time_limit import calling_time_limit, time_limit_steps

if TYPE_CHECKING:
    from crowdnav_env.rendering import PygameView

RESET_OPTIONS = ("scenario_seed",)
DEFAULT_TIME_LIMIT = 25.0


def check_scenario_seed(scenario_seed: Any) -> int:
    """A ``scenario_seed`` reset option as an int; ``ValueError`` unless it is an int >= 0."""
    if isinstance(scenario_seed, bool) or not isinstance(scenario_seed, int | np.integer):
        raise ValueError(f"scenario_seed must be an int, got {scenario_seed!r}")
    if scenario_seed < 0:
        raise ValueError(f"scenario_seed must be >= 0, got {scenario_seed}")
    return int(scenario_seed)


def episode_scenario(
    config: CrowdNavConfig, rng: np.random.Generator, scenario_seed: int | None = None
) -> tuple[int, Scenario]:
    """An episode's scenario seed and scenario: ``scenario_seed`` (a checked int) or, when
    None, one drawn from ``rng`` in the config's seed split."""
    c = config
    scenario_seed = episode_seed(c, rng, scenario_seed)
    return scenario_seed, make_scenario(
        c.scenario, scenario_seed, c.human_params, c.scenario_options
    )


def episode_seed(
    config: CrowdNavConfig, rng: np.random.Generator, scenario_seed: int | None = None
) -> int:
    """An episode's scenario seed: ``scenario_seed`` (a checked int) or, when None, one
    drawn from ``rng`` in the config's seed split (:func:`episode_scenario`'s draw)."""
    if scenario_seed is not None:
        return scenario_seed
    split = SPLITS[config.seed_split]
    return int(rng.integers(split.start, split.stop))


def new_crowd(scenario: Scenario, config: CrowdNavConfig) -> tuple[CrowdSimulator, CrowdTape]:
    """A fresh crowd simulator for ``scenario`` and the tape of its frames (simulated in
    chunks, or recorded step by step when the robot is visible)."""
    sim = CrowdSimulator(scenario, config.dt)
    return sim, CrowdTape(sim, chunk=0 if config.robot_visible else config.tape_chunk)


def check_reset_options(options: Any, valid: Sequence[str]) -> Mapping[str, Any]:
    """Reset ``options`` as a mapping ({} for None); ``TypeError`` for a non-mapping and
    ``ValueError`` for keys not in ``valid``."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(
            f"reset options must be a dict or None, got {options!r}; valid keys: {list(valid)}"
        )
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; valid: {list(valid)}")
    return options


class CrowdNavEnv(gym.Env):
    """A robot crosses a room among moving people; each step picks the next path point.

    ## Description
    A disc robot (radius 0.3 m, preferred speed 1 m/s) must reach its goal among people
    (discs walking to their goals with social-force steering, integrated by pymunk) and
    static obstacles (walls, furniture). Every step of dt = 0.25 s the agent chooses the next
    path point among candidate points around the robot. By default people ignore the robot
    (``robot_visible=False``): the crowd is simulated once per episode as a *tape* and every
    observation, mask, collision and reward is a pure batched function of
    (scenario, tape, positions, steps), exposed as ``env.unwrapped.world``
    (:class:`~crowdnav_env.sim.world.CrowdWorld`) for planners and Monte-Carlo rollouts.

    ## Action Space
    ``Discrete(n_headings * len(speed_fractions) + 1)``. Action ``i * n_headings + k`` moves
    ``speed_fractions[i] * robot_speed * dt`` metres along heading ``2 pi k / n_headings``
    measured counter-clockwise from the robot-to-goal direction; the last action stays.
    Defaults: 16 headings x (0.5, 1.0) + stay = 33. ``env.unwrapped.candidate_points()`` gives
    their world coordinates and ``env.unwrapped.action_masks()`` marks with False those that
    would touch an obstacle or leave the arena (sb3-contrib ``MaskablePPO`` convention).
    A masked action can still be stepped: the robot moves there and the episode terminates
    with ``info["collision"] == "obstacle"`` and the collision penalty. ``step()`` takes a
    Python int, a numpy integer or a 0-d integer array; anything else (a float, even 5.0, a
    bool, a string, a 1-element array) raises ``TypeError``, an int out of range ``ValueError``.

    ## Observation Space
    ``observation="flat"`` (default): ``Box(obs_dim,)`` float32 in the goal-aligned robot frame
    (+x from the robot towards the goal, +y to its left), with K = ``k_nearest``,
    R = ``n_rays`` and n actions; obs_dim = 4 + 6 K + R + n (default 4 + 30 + 16 + 33 = 83).

    | Slot            | Observation                                                  | Unit |
    |-----------------|--------------------------------------------------------------|------|
    | 0               | distance to the goal                                         | m    |
    | 1, 2            | last displacement of the robot (x, y)                        | m    |
    | 3               | fraction of the episode's time left, 1 -> 0                  | -    |
    | 4 + 6j + 0, 1   | person j (j-th nearest visible) relative position (x, y)     | m    |
    | 4 + 6j + 2, 3   | person j velocity (x, y)                                     | m/s  |
    | 4 + 6j + 4      | person j gap: centre distance minus both radii               | m    |
    | 4 + 6j + 5      | person j present flag (0 for padding / beyond sensor_range)  | -    |
    | 4 + 6K + r      | ray r (heading 2 pi r / R from the goal direction): distance  | m    |
    |                 | to the nearest obstacle or arena side, capped at ray_range   |      |
    | 4 + 6K + R + a  | action mask of action a (1 = allowed)                        | -    |

    ``cost_to_go=True`` appends n + 1 slots (:mod:`crowdnav_env.geodesic`): at 4 + 6K + R + n
    the free-path length from the robot to the goal through the static map (m; the Euclidean
    slot 0 ignores furniture), then at 4 + 6K + R + n + 1 + a how much action a's point
    shortens or lengthens it, in longest steps, clipped to +-2 (+2 where the point is cut
    off from the goal).
    ``predicted_gaps=True`` then appends n slots: action a's smallest surface gap to the
    observed people over the next ``gap_lookahead`` steps (default 2), all moving at constant
    velocity (m, clipped to [-1, 2]; 2 where nobody is observed), what the safety layer
    predicts.

    Distances and positions are clipped to +-100 m and velocities to +-10 m/s (never reached
    in the shipped scenarios; they make the Box finite). Padded person slots are all zero.
    ``observation="dict"`` gives
    ``{"vector": <the Box above>, "costmap": Box(5, S, S)}``: a local goal-aligned image of
    ``costmap_size`` cells of ``costmap_resolution`` m centred on the robot, channels
    obstacles / people / people vx / people vy / goal (row index along +x, column along +y;
    float32, so SB3 treats it as a vector unless given a CNN features extractor with
    ``normalize_images=False``).

    ## Rewards
    CrowdNav's terms: +1 on reaching the goal, -0.25 on a collision, otherwise
    (gap - 0.2) * 0.5 * dt when the closest gap to a person during the step is below 0.2 m;
    plus potential-based progress shaping ``progress_coef * (previous - current goal
    distance)`` (default 0.25 per metre, chosen so that PPO learns: see
    ``CrowdNavConfig.progress_coef``). ``info["reward_terms"]`` holds the named terms.

    ## Starting State
    ``reset()`` draws a scenario seed from the ``seed_split`` range (default: training seeds)
    with the env's RNG, or takes ``options={"scenario_seed": s}``; the scenario family makes
    the obstacles, people, and robot start and goal from it. Same seed, same episode, bit for
    bit, in any process.

    ## Episode End
    Terminated on success (goal within the robot radius) or collision (continuous check over
    the step, people moving too). Truncated by the ``TimeLimit`` wrapper (100 steps = 25 s
    for the registered ids; ``gym.make(id, max_episode_steps=N)`` changes it, and the env's
    time-left slot and metrics follow; a ``CrowdNavEnv`` built directly uses ``time_limit``).
    ``info`` on every step: ``is_success``, ``collision`` (None / "human" / "obstacle"),
    ``min_human_distance`` (smallest gap during the step, m; inf without people),
    ``reward_terms``; on the last step of the episode also ``episode_metrics`` (success,
    collision, timeout, time_to_goal, path_length, min_human_distance, discomfort_frequency,
    heading_change, jerk, steps). Stepping a finished episode raises ``ResetNeeded``.

    ## Arguments
    ``gym.make("CrowdNav-v0", render_mode=None, **options)``; the options and their units are
    :class:`crowdnav_env.config.CrowdNavConfig`'s fields. Unknown or invalid options raise
    ``ValueError`` naming the valid ones.

    >>> import gymnasium as gym, crowdnav_env
    >>> env = gym.make("CrowdNav-v0", n_humans=3)
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, env.action_space
    ((83,), Discrete(33))

    ## Version History
    * v0: initial release.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 4}
    action_space: spaces.Discrete

    def __init__(
        self,
        render_mode: str | None = None,
        config: CrowdNavConfig | None = None,
        **options: Any,
    ) -> None:
        if config is None:
            config = CrowdNavConfig.from_kwargs(options)
        elif options:
            CrowdNavConfig.from_kwargs(options)  # validates key names
            config = dataclasses.replace(config, **options)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.config = config
        self.render_mode = render_mode
        n = config.n_actions
        self.action_space = spaces.Discrete(n)
        k, r = config.k_nearest, config.n_rays
        high = np.full(flat_dim(config), OBS_MAX_DISTANCE, dtype=np.float32)
        # A step is at most the longest lattice step (float32 rounding margin added).
        high[1:3] = max(config.speed_fractions) * config.robot_speed * config.dt * 1.001 + 1e-6
        high[3] = 1.0
        person = 4 + np.arange(k) * PERSON_FEATURES
        high[person + 2] = high[person + 3] = OBS_MAX_SPEED
        low = -high
        low[0] = low[3] = 0.0
        low[person + 5], high[person + 5] = 0.0, 1.0
        rays = 4 + k * PERSON_FEATURES + np.arange(r)
        low[rays], high[rays] = 0.0, config.ray_range
        mask = mask_slice_of(config)
        low[mask], high[mask] = 0.0, 1.0
        tail = mask.stop
        if config.cost_to_go:
            low[tail] = 0.0
            low[tail + 1 : tail + n + 1] = -COST_TO_GO_CLIP
            high[tail + 1 : tail + n + 1] = COST_TO_GO_CLIP
            tail += n + 1
        if config.predicted_gaps:
            low[tail:], high[tail:] = GAP_RANGE
        vector = spaces.Box(low, high, dtype=np.float32)
        if config.observation == "dict":
            s = config.costmap_size
            shape = (len(COSTMAP_CHANNELS), s, s)
            img_high = np.ones(shape, dtype=np.float32)
            img_high[2:4] = OBS_MAX_SPEED  # summed person velocities, clipped
            img_low = np.where(img_high > 1, -img_high, 0.0).astype(np.float32)
            img = spaces.Box(img_low, img_high, dtype=np.float32)
            self.observation_space = spaces.Dict({"vector": vector, "costmap": img})
        else:
            self.observation_space = vector
        self._scenario: Scenario | None = None
        self._world: CrowdWorld[CrowdTape] | None = None
        self._horizon: int | None = None
        self._view: PygameView | None = None

    # --------------------------------------------------------------------------- helpers
    @property
    def scenario(self) -> Scenario:
        """The episode's scenario (obstacles, people, robot start and goal), drawn by
        ``reset()``; raises ``ResetNeeded`` before the first reset."""
        if self._scenario is None:
            raise gym.error.ResetNeeded("call reset() before using the env")
        return self._scenario

    @property
    def world(self) -> CrowdWorld[CrowdTape]:
        """The episode's :class:`~crowdnav_env.sim.world.CrowdWorld` (scenario + crowd tape),
        built by ``reset()``; raises ``ResetNeeded`` before the first reset."""
        return self._check_ready()

    @property
    def mask_slice(self) -> slice:
        """Where the action mask sits in the flat observation (:func:`mask_slice_of`)."""
        return mask_slice_of(self.config)

    @property
    def horizon(self) -> int:
        """Episode length in steps: the ``TimeLimit``'s ``max_episode_steps`` under
        ``gym.make`` (read when it resets the env, or by :func:`unwrapped_crowdnav` before),
        else ``time_limit / dt`` (default 25 s = 100 steps)."""
        if self._horizon is not None:
            return self._horizon
        c = self.config
        return round((c.time_limit or DEFAULT_TIME_LIMIT) / c.dt)

    def set_horizon(self, steps: int) -> None:
        """Set the episode length in steps (``gym.make`` does it from its ``TimeLimit``).

        Raises ``ValueError`` when it contradicts an explicit ``time_limit`` option.
        """
        c = self.config
        if steps < 1:
            raise ValueError(f"the episode length must be >= 1 step, got {steps}")
        if c.time_limit is not None and round(c.time_limit / c.dt) != steps:
            raise ValueError(
                f"time_limit={c.time_limit:g} s is {round(c.time_limit / c.dt)} steps of "
                f"{c.dt:g} s but the TimeLimit wrapper truncates at max_episode_steps={steps}: "
                "with gym.make, set the length with max_episode_steps="
                f"{round(c.time_limit / c.dt)} (time_limit is for a CrowdNavEnv built directly)"
            )
        self._horizon = int(steps)

    def _check_ready(self) -> CrowdWorld[CrowdTape]:
        if self._world is None:
            raise gym.error.ResetNeeded("call reset() before using the env")
        return self._world

    def action_masks(self) -> np.ndarray:
        """(n,) bool: True for actions that keep the robot clear of obstacles and in the arena."""
        self._check_ready()
        return self._mask.copy()

    def candidate_points(self) -> np.ndarray:
        """(n, 2) world coordinates of every action's end point from the current position."""
        return self._check_ready().candidate_points(self._pos[None])[0]

    @property
    def robot_position(self) -> np.ndarray:
        return self._pos.copy()

    @property
    def step_count(self) -> int:
        return self._t

    @property
    def last_displacement(self) -> np.ndarray:
        """(2,) the robot's last move, m (zero after ``reset``): the observation's velocity
        slots come from it, so a batched world's ``observe`` of the robot needs it."""
        return self._disp.copy()

    @property
    def robot_path(self) -> np.ndarray:
        """(t + 1, 2) robot positions since reset."""
        return np.asarray(self._path)

    # ------------------------------------------------------------------------------ API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        steps = calling_time_limit(self)  # gym.make's TimeLimit, resetting us
        if steps is not None and steps != self._horizon:
            self.set_horizon(steps)
        opts = check_reset_options(options, RESET_OPTIONS)
        c = self.config
        given = opts.get("scenario_seed")
        scenario_seed, scenario = episode_scenario(
            c, self.np_random, None if given is None else check_scenario_seed(given)
        )
        self._scenario = scenario
        self._sim, tape = new_crowd(scenario, c)
        self._world = CrowdWorld(scenario, tape, c, self.horizon)
        self._pos = np.array(scenario.robot_start, dtype=np.float64)
        self._t = 0
        self._disp = np.zeros(2)
        self._path = [self._pos.copy()]
        self._min_gap = np.inf
        self._discomfort_steps = 0
        self._done = False
        obs = self._observe()
        info = {"scenario_seed": scenario_seed, "scenario": scenario.family}
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        world = self._check_ready()
        a = self._action_index(action)
        c = self.config
        if self._done:
            raise gym.error.ResetNeeded("the episode has terminated; call reset()")
        if self._t >= world.horizon:
            raise gym.error.ResetNeeded(
                f"the episode reached its length of {world.horizon} steps; call reset() (a "
                "CrowdNavEnv built without gym.make has no TimeLimit: wrap it in one, or "
                "use gym.make, which also keeps the env's horizon in sync)"
            )
        if c.robot_visible:
            world.tape.append(
                *self._sim.step(robot_position=self._pos, robot_radius=self.scenario.robot_radius)
            )
        t = self._t
        world.tape.ensure(t + 1)
        tr = world.transition(self._pos[None], np.array([a]), np.array([t]), validate=False)
        reward, terms = tr.reward, tr.reward_terms
        assert reward is not None and terms is not None  # CrowdWorld.transition fills both
        new_pos = tr.positions[0]
        self._disp = new_pos - self._pos
        self._pos = new_pos
        self._t += 1
        self._path.append(new_pos)
        gap = float(tr.min_gap[0])
        self._min_gap = min(self._min_gap, gap)
        self._discomfort_steps += gap < c.discomfort_dist
        collision = COLLISION_NAMES[int(tr.collision[0])]
        success = bool(tr.success[0])
        terminated = success or collision is not None
        self._done = terminated
        obs = self._observe()
        info: dict[str, Any] = {
            "is_success": success,
            "collision": collision,
            "min_human_distance": gap,
            "reward_terms": dict(zip(REWARD_TERMS, terms[0].tolist(), strict=True)),
        }
        if terminated or self._t >= world.horizon:
            info["episode_metrics"] = self.episode_metrics(success, collision)
        if self.render_mode == "human":
            self.render()
        return obs, float(reward[0]), terminated, False, info

    def _action_index(self, action: Any) -> int:
        """``action`` as an int in ``[0, n)``: a Python int, a numpy integer or a 0-d integer
        array (what ``action_space.sample()`` and SB3's ``predict`` give); ``TypeError`` for
        anything else (floats, bools, strings, other arrays), ``ValueError`` out of range."""
        n = self.action_space.n
        if type(action) is int:  # the common cases first, one cheap type test each
            a = action
        elif (
            isinstance(action, np.integer)
            or (isinstance(action, np.ndarray) and action.ndim == 0 and action.dtype.kind in "iu")
            or (isinstance(action, int) and not isinstance(action, bool))  # an int subclass
        ):
            a = int(action)
        else:
            what = type(action).__name__
            if isinstance(action, np.ndarray):
                what = f"array of shape {action.shape} and dtype {action.dtype}"
            raise TypeError(
                f"action must be an int in [0, {n}) (a Python int, a numpy integer or a 0-d "
                f"integer array), got {action!r} ({what})"
            )
        if not 0 <= a < n:
            raise ValueError(f"action must be an int in [0, {n}), got {action!r}")
        return a

    def episode_metrics(self, success: bool, collision: str | None) -> dict[str, Any]:
        """Navigation metrics of the episode so far (:func:`metrics.episode_metrics`)."""
        return metrics.episode_metrics(
            self.robot_path,
            self.config.dt,
            success,
            collision,
            self._min_gap,
            self._discomfort_steps,
        )

    def _observe(self) -> Any:
        world = self._check_ready()
        pos, steps = self._pos[None], np.array([self._t])
        world.tape.ensure(self._t)
        vec, mask = world.observe(pos, self._disp[None], steps, validate=False)
        self._mask = mask[0]
        if self.config.observation == "dict":
            return {"vector": vec[0], "costmap": world.costmap(pos, steps)[0]}
        return vec[0]

    # ------------------------------------------------------------------------- rendering
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; use gym.make(..., render_mode='rgb_array')"
            )
            return None
        world = self._check_ready()
        scenario = self.scenario
        from crowdnav_env.rendering import PygameView

        if self._view is None:
            self._view = PygameView(scenario, self.render_mode, fps=self.metadata["render_fps"])
        elif self._view.scenario is not scenario:
            self._view.set_scenario(scenario)
        pos, _, head = world.tape.frames(np.array([self._t]))
        return self._view.draw(
            pos[0],
            head[0],
            scenario.human_radii,
            self._pos,
            self.robot_path,
            self._t * self.config.dt,
        )

    def close(self) -> None:
        if self._view is not None:
            self._view.close()
            self._view = None


def unwrapped_crowdnav(env: gym.Env) -> CrowdNavEnv:
    """The :class:`CrowdNavEnv` under ``env`` (a CrowdNav env, wrapped or not), typed.

    Raises ``TypeError`` when ``env.unwrapped`` is another env. For vector envs and SB3
    ``VecEnv``s, or to test without raising, see :func:`crowdnav_env.detection.crowdnav_of`.
    """
    base = env.unwrapped
    if not isinstance(base, CrowdNavEnv):
        raise TypeError(
            f"expected a CrowdNav env (a CrowdNavEnv, wrapped or not), got {env!r} whose "
            f"unwrapped env is a {type(base).__qualname__}"
        )
    sync_horizon(env, base)
    return base


def sync_horizon(env: gym.Env, base: CrowdNavEnv) -> None:
    """Give ``base`` (``env.unwrapped``) the length of the ``TimeLimit`` around it in ``env``'s
    chain, if any, as its reset will (so that it holds before the first reset)."""
    steps = time_limit_steps(env)
    if steps is not None and steps != base._horizon:
        base.set_horizon(steps)
