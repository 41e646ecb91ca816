"""The registered ids (:data:`ENV_IDS`), registered with Gymnasium when this module is
imported (``import crowdnav_env`` imports it).

Each id has the single env's entry point and the native vector env's
(:class:`~crowdnav_env.vector.CrowdNavVectorEnv`), so ``gym.make_vec(id, num_envs=N)``
builds the native one (``vectorization_mode="sync"`` or ``"async"`` for Gymnasium's). No
additional wrapper: the env reads its ``TimeLimit``'s length (:mod:`crowdnav_env.time_limit`).
"""

from __future__ import annotations

from gymnasium.envs.registration import register

#: Registered ids and their options. All are 100 steps (25 s) long.
ENV_IDS: dict[str, dict] = {
    "CrowdNav-v0": {"scenario": "room", "n_humans": 5},
    "CrowdNav-CircleCrossing-v0": {"scenario": "circle_crossing", "n_humans": 5},
    "CrowdNav-SquareCrossing-v0": {"scenario": "square_crossing", "n_humans": 5},
    "CrowdNav-Corridor-v0": {"scenario": "corridor", "n_humans": 10},
    "CrowdNav-DenseCrossing-v0": {"scenario": "circle_crossing", "n_humans": 20},
    "CrowdNav-Mixed-v0": {"scenario": "mixed", "n_humans": 5},
}

#: The entry points of every id: the single env and the native vector env.
ENTRY_POINT = "crowdnav_env.env:CrowdNavEnv"
VECTOR_ENTRY_POINT = "crowdnav_env.vector.env:CrowdNavVectorEnv"

for _id, _kwargs in ENV_IDS.items():
    register(
        id=_id,
        entry_point=ENTRY_POINT,
        vector_entry_point=VECTOR_ENTRY_POINT,
        max_episode_steps=100,
        kwargs=_kwargs,
    )
