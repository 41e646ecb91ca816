"""Seeded scenario generators. Each family is registered in :data:`SCENARIOS`."""

from crowdnav_env.scenarios import corridor, crossing, mixed, room, upo  # noqa: F401  (registers)
from crowdnav_env.scenarios.base import (
    ON_GOAL_CHOICES,
    SCENARIOS,
    HumanParams,
    Scenario,
    make_scenario,
    register_scenario,
    scenario_option_names,
    validate_scenario_options,
)
from crowdnav_env.scenarios.sampling import ScenarioGenerationError

__all__ = [
    "ON_GOAL_CHOICES",
    "SCENARIOS",
    "HumanParams",
    "Scenario",
    "ScenarioGenerationError",
    "make_scenario",
    "register_scenario",
    "scenario_option_names",
    "validate_scenario_options",
]
