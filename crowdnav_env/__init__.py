"""CrowdNav-v0: robot path planning among moving people, as a Gymnasium environment.

Importing this package registers the environment ids (see :data:`ENV_IDS`).
"""

from __future__ import annotations

from gymnasium.envs.registration import WrapperSpec, register

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.datasets import generate_demonstrations, load_demonstrations
from crowdnav_env.env import CrowdNavEnv
from crowdnav_env.scenarios import SCENARIOS, HumanParams, Scenario, make_scenario
from crowdnav_env.sim.world import CrowdWorld, Transition
from crowdnav_env.splits import SPLITS

__version__ = "0.1.0"

#: Registered ids and their options. All are 100 steps (25 s) long.
ENV_IDS: dict[str, dict] = {
    "CrowdNav-v0": {"scenario": "room", "n_humans": 5},
    "CrowdNav-CircleCrossing-v0": {"scenario": "circle_crossing", "n_humans": 5},
    "CrowdNav-SquareCrossing-v0": {"scenario": "square_crossing", "n_humans": 5},
    "CrowdNav-Corridor-v0": {"scenario": "corridor", "n_humans": 10},
    "CrowdNav-DenseCrossing-v0": {"scenario": "circle_crossing", "n_humans": 20},
    "CrowdNav-Mixed-v0": {"scenario": "mixed", "n_humans": 5},
}

#: Applied by gym.make outside the TimeLimit: tells the env its episode length.
_SYNC_HORIZON = WrapperSpec("SyncHorizon", "crowdnav_env.wrappers:SyncHorizon", {})

for _id, _kwargs in ENV_IDS.items():
    register(
        id=_id,
        entry_point="crowdnav_env.env:CrowdNavEnv",
        max_episode_steps=100,
        kwargs=_kwargs,
        additional_wrappers=(_SYNC_HORIZON,),
    )

__all__ = [
    "ENV_IDS",
    "SCENARIOS",
    "SPLITS",
    "CrowdNavConfig",
    "CrowdNavEnv",
    "CrowdWorld",
    "HumanParams",
    "Scenario",
    "Transition",
    "generate_demonstrations",
    "load_demonstrations",
    "make_scenario",
]
