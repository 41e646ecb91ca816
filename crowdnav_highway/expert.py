"""Experts for highway-env tasks with ``DiscreteMetaAction`` (LANE_LEFT, IDLE, LANE_RIGHT,
FASTER, SLOWER).

- :class:`IDMExpert` drives with highway-env's own behaviour models: MOBIL (the lane-change
  rule of its ``IDMVehicle``, with a keep-right bias) picks a lane change, else IDM's
  acceleration towards the top target speed picks FASTER, SLOWER or IDLE. About 0.5 ms a
  decision, timed around each one on the highway set's 100 test seeds (2026-12-20), against
  about 25 ms of CPU for the env's own step.
- :class:`LookaheadExpert` tries each available action on a deep copy of the env, continues
  every copy for a few steps with :class:`IDMExpert`, and takes the action of the best return
  (a crash ends a copy with the env's own collision reward).

Both read the simulator's state (``env.unwrapped.road``, the ego vehicle): they are experts,
and the learners see only the env's observations. Both follow the dataset
:class:`~crowdnav_env.agents.demonstrators.Demonstrator` interface and have an SB3-style
``predict``.
"""

from __future__ import annotations

import copy
import time
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from highway_env.envs.common.action import DiscreteMetaAction
from highway_env.vehicle.behavior import IDMVehicle

_LANE_LEFT, _IDLE, _LANE_RIGHT, _FASTER, _SLOWER = (
    "LANE_LEFT",
    "IDLE",
    "LANE_RIGHT",
    "FASTER",
    "SLOWER",
)


@dataclass(frozen=True)
class IDMParams:
    """How :class:`IDMExpert` maps IDM / MOBIL to meta-actions (accelerations in m/s^2).

    :param politeness: MOBIL's weight of the other drivers' acceleration changes, in [0, 1].
    :param min_gain: MOBIL's least acceleration gain for a lane change, >= 0.
    :param max_braking: the most braking a lane change may impose on the new follower, > 0.
    :param keep_right: gain added to changes to the right (and taken from changes to the
        left): the asymmetric MOBIL of keep-right traffic, >= 0.
    :param accelerate: IDM acceleration above which the expert asks for the next target speed.
    :param brake: IDM acceleration below which it asks for the previous one (< ``accelerate``).
    """

    politeness: float = 0.0
    min_gain: float = 0.2
    max_braking: float = 2.0
    keep_right: float = 0.2
    accelerate: float = 0.5
    brake: float = -0.5

    def __post_init__(self) -> None:
        if not 0.0 <= self.politeness <= 1.0:
            raise ValueError(f"politeness must lie in [0, 1], got {self.politeness}")
        if self.min_gain < 0 or self.keep_right < 0:
            raise ValueError(
                f"min_gain and keep_right must be >= 0, got {self.min_gain}, {self.keep_right}"
            )
        if self.max_braking <= 0:
            raise ValueError(f"max_braking must be > 0, got {self.max_braking}")
        if not self.brake < self.accelerate:
            raise ValueError(f"brake must be < accelerate, got {self.brake}, {self.accelerate}")


def meta_actions(env: gym.Env) -> DiscreteMetaAction:
    """The env's ``DiscreteMetaAction`` (``ValueError`` for another action type)."""
    action_type = getattr(env.unwrapped, "action_type", None)
    if not isinstance(action_type, DiscreteMetaAction):
        raise ValueError(
            "the highway experts need a highway-env env with "
            f'config["action"]["type"] = "DiscreteMetaAction", got {type(action_type).__name__}'
        )
    return action_type


def ego_vehicle(env: gym.Env) -> Any:
    """The controlled vehicle of a highway-env env (its first, for several)."""
    base: Any = env.unwrapped
    return base.vehicle


def idm_decision(env: gym.Env, params: IDMParams) -> int:
    """:class:`IDMExpert`'s meta-action in ``env``'s current state."""
    action_type = meta_actions(env)
    index = action_type.actions_indexes
    available = set(action_type.get_available_actions())
    ego = ego_vehicle(env)
    road = ego.road
    # IDM's view of the ego: the same state, driving towards the top target speed.
    idm = IDMVehicle.create_from(ego)
    idm.target_speed = float(ego.target_speeds[-1])

    if ego.lane_index == ego.target_lane_index and abs(ego.speed) >= 1.0:
        best: tuple[float, str] | None = None
        for lane in road.network.side_lanes(ego.lane_index):
            name = _LANE_RIGHT if lane[2] > ego.lane_index[2] else _LANE_LEFT
            if index.get(name) not in available:
                continue
            gain = _mobil_gain(road, ego, idm, lane, params)
            if gain is None:
                continue
            gain += params.keep_right if name == _LANE_RIGHT else -params.keep_right
            if gain >= params.min_gain and (best is None or gain > best[0]):
                best = (gain, name)
        if best is not None:
            return int(index[best[1]])

    acceleration = _lane_acceleration(road, ego, idm, ego.lane_index)
    if ego.target_lane_index != ego.lane_index:
        acceleration = min(acceleration, _lane_acceleration(road, ego, idm, ego.target_lane_index))
    if acceleration < params.brake and index.get(_SLOWER) in available:
        return int(index[_SLOWER])
    if acceleration > params.accelerate and index.get(_FASTER) in available:
        return int(index[_FASTER])
    return int(index[_IDLE])


def _lane_acceleration(road: Any, ego: Any, idm: IDMVehicle, lane: Any) -> float:
    front, _ = road.neighbour_vehicles(ego, lane)
    return float(idm.acceleration(ego_vehicle=idm, front_vehicle=front))


def _mobil_gain(road: Any, ego: Any, idm: IDMVehicle, lane: Any, params: IDMParams) -> float | None:
    """MOBIL's acceleration gain of moving the ego to ``lane`` (``IDMVehicle.mobil``'s terms;
    the real ego is the one the neighbour search skips), or None when the change would make
    the new follower brake harder than ``params.max_braking``."""
    new_front, new_rear = road.neighbour_vehicles(ego, lane)
    new_rear_a = idm.acceleration(ego_vehicle=new_rear, front_vehicle=new_front)
    new_rear_pred_a = idm.acceleration(ego_vehicle=new_rear, front_vehicle=idm)
    if new_rear_pred_a < -params.max_braking:
        return None
    old_front, old_rear = road.neighbour_vehicles(ego)
    self_pred_a = idm.acceleration(ego_vehicle=idm, front_vehicle=new_front)
    self_a = idm.acceleration(ego_vehicle=idm, front_vehicle=old_front)
    old_rear_a = idm.acceleration(ego_vehicle=old_rear, front_vehicle=idm)
    old_rear_pred_a = idm.acceleration(ego_vehicle=old_rear, front_vehicle=old_front)
    others = new_rear_pred_a - new_rear_a + old_rear_pred_a - old_rear_a
    return float(self_pred_a - self_a + params.politeness * others)


class _Expert:
    """What both experts share: the Demonstrator attributes and an SB3-style ``predict``."""

    name = "highway"

    def __init__(self, env: gym.Env | None) -> None:
        self.env = env
        self.last_path = np.zeros((1, 2))
        self.last_planning_time = 0.0

    @property
    def metadata(self) -> dict:
        """The settings stored in a dataset's metadata."""
        raise NotImplementedError

    def decide(self, env: gym.Env) -> int:
        """The meta-action in ``env``'s current state."""
        raise NotImplementedError

    def reset(self, env: gym.Env) -> None:
        """Start an episode (called right after ``env.reset``)."""
        meta_actions(env)
        self.last_path = np.asarray(ego_vehicle(env).position, dtype=np.float64)[None].copy()
        self.last_planning_time = 0.0

    def act(self, env: gym.Env, observation: Any) -> int:
        """The meta-action for this step; ``last_path`` is the ego's position."""
        start = time.perf_counter()
        action = self.decide(env)
        self.last_planning_time = time.perf_counter() - start
        self.last_path = np.asarray(ego_vehicle(env).position, dtype=np.float64)[None].copy()
        return action

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """SB3-style: the action in the env given at construction (its current state)."""
        if self.env is None:
            raise ValueError(f"{type(self).__name__}.predict needs the env: pass env=...")
        return np.array(self.decide(self.env)), None


class IDMExpert(_Expert):
    """highway-env's IDM and MOBIL as meta-actions (see :func:`idm_decision`).

    :param env: the env :meth:`predict` acts in (not needed for ``act``).
    :param params: the mapping's constants; keyword arguments override single fields.
    """

    name = "highway-idm"

    def __init__(
        self, env: gym.Env | None = None, params: IDMParams | None = None, **fields: Any
    ) -> None:
        super().__init__(env)
        base = params or IDMParams()
        self.params = IDMParams(**{**asdict(base), **fields})

    @property
    def metadata(self) -> dict:
        """The settings stored in a dataset's metadata."""
        return {"expert": self.name, **asdict(self.params)}

    def decide(self, env: gym.Env) -> int:
        """The meta-action in ``env``'s current state."""
        return idm_decision(env, self.params)


class LookaheadExpert(_Expert):
    """Each available meta-action tried on a deep copy of the env, continued ``horizon - 1``
    steps by :class:`IDMExpert`; the action with the best discounted return wins (ties: the
    IDM expert's own choice, then the lower action index).

    :param env: the env :meth:`predict` acts in (not needed for ``act``).
    :param horizon: steps simulated per candidate action, >= 1.
    :param gamma: discount of the look-ahead return, in (0, 1].
    :param params: the continuation's IDM constants.
    """

    name = "highway-lookahead"

    def __init__(
        self,
        env: gym.Env | None = None,
        horizon: int = 3,
        gamma: float = 0.9,
        params: IDMParams | None = None,
    ) -> None:
        if int(horizon) < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must lie in (0, 1], got {gamma}")
        super().__init__(env)
        self.horizon = int(horizon)
        self.gamma = float(gamma)
        self.params = params or IDMParams()

    @property
    def metadata(self) -> dict:
        """The settings stored in a dataset's metadata."""
        return {
            "expert": self.name,
            "horizon": self.horizon,
            "gamma": self.gamma,
            **asdict(self.params),
        }

    def decide(self, env: gym.Env) -> int:
        """The meta-action in ``env``'s current state."""
        base = env.unwrapped
        default = idm_decision(base, self.params)
        best_key: tuple[float, int, int] | None = None
        best = default
        for action in sorted(meta_actions(base).get_available_actions()):
            value = self._rollout(copy.deepcopy(base), int(action))
            key = (value, int(action == default), -int(action))
            if best_key is None or key > best_key:
                best_key, best = key, int(action)
        return best

    def _rollout(self, sim: Any, action: int) -> float:
        total, discount = 0.0, 1.0
        for _ in range(self.horizon):
            _, reward, terminated, truncated, _ = sim.step(action)
            total += discount * float(reward)
            discount *= self.gamma
            if terminated or truncated:
                break
            action = idm_decision(sim, self.params)
        return total
