"""CrowdNav-v0: robot path planning among moving people, as a Gymnasium environment.

Importing this package registers the environment ids (see :data:`ENV_IDS`,
:mod:`crowdnav_env.registration`).
"""

from __future__ import annotations

from crowdnav_env._version import __version__ as __version__
from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.datasets import generate_demonstrations, load_demonstrations
from crowdnav_env.env import CrowdNavEnv
from crowdnav_env.registration import ENV_IDS
from crowdnav_env.scenarios import SCENARIOS, HumanParams, Scenario, make_scenario
from crowdnav_env.sim.world import CrowdWorld, Transition
from crowdnav_env.splits import SPLITS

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
