"""Observations as one flat vector, for the learners: CrowdNav's ``observation="dict"``
packed, and any other Box (e.g. highway-env's (V, F) Kinematics) flattened row-major.

A dict observation ``{"vector": (D,), "costmap": (C, S, S)}`` is *packed* as
``[vector, costmap.ravel()]`` (D + C S S slots): the vector first, so that the action mask
and the people keep their flat-layout slots, and the recurrent core's CNN reads the image
from the tail (:data:`seqgail_algo.common.recurrent.ImageSlots`).

Datasets store the flat vector only; :func:`with_costmaps` adds each demonstrated step's
costmap from the scenario's crowd tape in one batched call per demonstration (the env's own
``world.costmap``, so a replayed observation equals what the env gives at that state).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces

from seqgail_algo.common.demonstrations import Demonstration, check_spaces
from seqgail_algo.common.recurrent import ImageSlots


def is_dict_space(space: spaces.Space) -> bool:
    """Whether ``space`` is CrowdNav's dict layout (a flat ``vector`` and a (C, H, W)
    ``costmap`` Box)."""
    if not isinstance(space, spaces.Dict) or set(space.spaces) != {"vector", "costmap"}:
        return False
    vec, img = space.spaces["vector"], space.spaces["costmap"]
    return (
        isinstance(vec, spaces.Box)
        and len(vec.shape) == 1
        and isinstance(img, spaces.Box)
        and len(img.shape) == 3
    )


def packed_layout(space: spaces.Space) -> tuple[int, ImageSlots | None]:
    """(packed size, image slots or None) of a Box (of any shape: flattened) or a CrowdNav
    dict space (``ValueError`` for anything else)."""
    if isinstance(space, spaces.Box) and len(space.shape) >= 1:
        return int(np.prod(space.shape)), None
    if is_dict_space(space):
        assert isinstance(space, spaces.Dict)
        vec, img = space.spaces["vector"], space.spaces["costmap"]
        assert isinstance(vec, spaces.Box) and isinstance(img, spaces.Box)
        d = int(vec.shape[0])
        c, h, w = (int(v) for v in img.shape)
        return d + c * h * w, (d, c, h, w)
    raise ValueError(
        "expected a Box observation space or CrowdNav's dict one "
        f"({{'vector': Box(D,), 'costmap': Box(C, H, W)}}), got {space}"
    )


def vector_space(space: spaces.Space) -> spaces.Box:
    """The flat part of an observation space: a dict's ``vector``, a Box of more than one
    dimension flattened (``gymnasium.spaces.flatten_space``), a flat Box itself."""
    if is_dict_space(space):
        assert isinstance(space, spaces.Dict)
        vec = space.spaces["vector"]
        assert isinstance(vec, spaces.Box)
        return vec
    assert isinstance(space, spaces.Box)
    if len(space.shape) == 1:
        return space
    flat = spaces.flatten_space(space)
    assert isinstance(flat, spaces.Box)
    return flat


def pack(observation: Any, space: spaces.Space | None = None) -> Any:
    """A dict observation (numpy or torch, one or a batch) packed into one array; an
    observation of a Box ``space`` of more than one dimension flattened (its leading batch
    dimensions kept); a flat one (or rows already flattened) unchanged."""
    if not isinstance(observation, dict):
        if isinstance(space, spaces.Box) and len(space.shape) > 1:
            k = len(space.shape)
            if tuple(observation.shape[-k:]) == tuple(space.shape):
                lead = tuple(observation.shape[: observation.ndim - k])
                return observation.reshape(*lead, int(np.prod(space.shape)))
        return observation
    vec, img = observation["vector"], observation["costmap"]
    if isinstance(vec, th.Tensor):
        return th.cat([vec, img.reshape(*vec.shape[:-1], -1)], -1)
    vec, img = np.asarray(vec, dtype=np.float32), np.asarray(img, dtype=np.float32)
    return np.concatenate([vec, img.reshape(*vec.shape[:-1], -1)], -1)


def with_costmaps(episodes: Sequence[Demonstration], config: Any) -> list[Demonstration]:
    """The demonstrations with packed observations: each step's costmap, rendered in its
    scenario (the world of ``config``, a ``CrowdNavConfig`` with ``observation="dict"``),
    appended to the recorded vector.

    :raises ValueError: a demonstration without a scenario seed or robot path.
    """
    from crowdnav_env.env import CrowdNavEnv

    env = CrowdNavEnv(config=config)
    out = []
    for i, e in enumerate(episodes):
        if e.seed is None or e.positions is None:
            raise ValueError(
                f"demonstration {i} has no scenario seed or robot path: dict observations are "
                "rendered from CrowdNav datasets (recorded by `crowdnav demos generate`)"
            )
        env.reset(seed=int(e.seed), options={"scenario_seed": int(e.seed)})
        world = env.world
        assert world is not None
        steps = np.arange(len(e.observations))  # T + 1: the final observation too
        world.tape.ensure(int(steps[-1]))
        maps = world.costmap(np.asarray(e.positions[: len(steps)], dtype=np.float64), steps)
        out.append(e._replace(observations=pack({"vector": e.observations, "costmap": maps})))
    return out


def unpack(packed: th.Tensor, space: spaces.Dict) -> dict[str, th.Tensor]:
    """The dict observation (batch first) of packed rows (N, D + C H W) of ``space``."""
    _, image = packed_layout(space)
    assert image is not None
    d, c, h, w = image
    return {"vector": packed[..., :d], "costmap": packed[..., d:].reshape(-1, c, h, w)}


def vector_part(observation: Any) -> Any:
    """The flat vector of an observation (a dict's ``"vector"``; a flat one as it is)."""
    return observation["vector"] if isinstance(observation, dict) else observation


def with_candidate_slots(episodes: Sequence[Demonstration], config: Any) -> list[Demonstration]:
    """The demonstrations re-observed in the world of ``config`` (a ``CrowdNavConfig`` with
    ``cost_to_go`` or ``predicted_gaps``): each step's flat vector, those slots included,
    from the env's own ``world.observe`` at the recorded robot path. Episodes that do not
    have the recorded layout (e.g. already re-observed) are kept.

    :raises ValueError: a demonstration without a scenario seed or robot path, or one whose
        recorded observations do not replay in this world (another dataset's world).
    """
    from crowdnav_env.env import CrowdNavEnv, mask_slice_of

    base_dim = mask_slice_of(config).stop
    env = CrowdNavEnv(config=config)
    out = []
    for i, e in enumerate(episodes):
        if e.observations.shape[1] != base_dim:
            out.append(e)
            continue
        if e.seed is None or e.positions is None:
            raise ValueError(
                f"demonstration {i} has no scenario seed or robot path: cost_to_go and "
                "predicted_gaps observations are computed from CrowdNav datasets (recorded by "
                "`crowdnav demos generate`)"
            )
        env.reset(seed=int(e.seed), options={"scenario_seed": int(e.seed)})
        world = env.world
        steps = np.arange(len(e.observations))  # T + 1: the final observation too
        pos = np.asarray(e.positions[: len(steps)], dtype=np.float64)
        disp = np.diff(pos, axis=0, prepend=pos[:1])  # zero at the reset, as the env's
        vec = world.observe(pos, disp, steps)[0]
        if not np.allclose(vec[:, :base_dim], e.observations, atol=1e-4):
            raise ValueError(
                f"demonstration {i} (scenario seed {e.seed}) does not replay in this env's "
                "world: its recorded observations differ from the env's at its robot path"
            )
        out.append(e._replace(observations=vec))
    env.close()
    return out


def as_observed(
    episodes: Sequence[Demonstration],
    space: spaces.Space,
    action_space: spaces.Space,
    env: Any,
    learner: str,
) -> list[Demonstration]:
    """The episodes as ``space`` observes them, checked against it and ``action_space``:
    re-observed with the per-candidate slots (:func:`with_candidate_slots`) for a CrowdNav
    env with ``cost_to_go`` or ``predicted_gaps``, and with each step's costmap rendered in
    ``env``'s world (:func:`with_costmaps`) for CrowdNav's dict space.

    :raises ValueError: episodes that do not fit the spaces (``check_spaces``); a dict space
        and no CrowdNav ``env`` (``learner`` names the caller).
    """
    from crowdnav_env.detection import crowdnav_of

    base = crowdnav_of(env) if env is not None else None
    episodes = list(episodes)
    if base is not None and (base.config.cost_to_go or base.config.predicted_gaps):
        episodes = with_candidate_slots(episodes, base.config)
    check_spaces(episodes, vector_space(space), action_space)
    if not is_dict_space(space):
        return episodes
    if base is None:
        raise ValueError(f"{learner} renders dict observations' costmaps in CrowdNav: pass its env")
    return with_costmaps(episodes, base.config)
