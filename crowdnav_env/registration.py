"""The registered ids (:data:`ENV_IDS`), registered with Gymnasium when this module is
imported (``import crowdnav_env`` imports it)."""

from __future__ import annotations

from gymnasium.envs.registration import WrapperSpec, register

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
