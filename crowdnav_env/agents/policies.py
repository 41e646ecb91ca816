"""Reference policies that need no training, with a Stable-Baselines3-style ``predict``."""

from __future__ import annotations

from typing import Any

import numpy as np

from crowdnav_env.config import CrowdNavConfig
from crowdnav_env.sim.world import PERSON_FEATURES, action_lattice, mask_slice_of


class GoalSeekingPolicy:
    """Straight to the goal through the masked lattice, optionally dodging people.

    It reads only the flat observation (as a robot could): among the allowed candidates it
    takes the one closest to the goal; with ``avoid_people`` it first drops candidates whose
    end point would be within ``margin`` of an observed person predicted one step ahead at
    constant velocity (falling back to all allowed candidates, then to "stay").

    :param config: the env's config (lattice and observation layout).
    :param avoid_people: dodge people predicted at constant velocity.
    :param margin: required gap to a predicted person, m.
    """

    def __init__(
        self, config: CrowdNavConfig, avoid_people: bool = True, margin: float = 0.1
    ) -> None:
        if config.observation != "flat":
            raise ValueError("GoalSeekingPolicy reads the flat observation (observation='flat')")
        self.config = config
        self.avoid_people = avoid_people
        self.margin = float(margin)
        #: Candidate offsets in the goal-aligned frame, in action order (last = stay).
        self.lattice = action_lattice(config)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, None]:
        """Actions for one observation (D,) or a batch (B, D); SB3's signature."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs = np.atleast_2d(obs)
        c = self.config
        n = c.n_actions
        mask = mask_slice_of(c)
        masks = obs[:, mask] > 0.5 if action_masks is None else np.atleast_2d(action_masks)
        goal = np.stack([obs[:, 0], np.zeros(len(obs))], axis=1)  # goal on the +x axis
        cost = np.linalg.norm(goal[:, None, :] - self.lattice[None], axis=-1)  # (B, n)
        allowed = masks.copy()
        if self.avoid_people and c.k_nearest:
            k = c.k_nearest
            people = obs[:, 4 : 4 + k * PERSON_FEATURES].reshape(len(obs), k, PERSON_FEATURES)
            ahead = people[..., 0:2] + people[..., 2:4] * c.dt  # (B, K, 2)
            # Centre distance minus gap = sum of radii.
            radii = np.hypot(people[..., 0], people[..., 1]) - people[..., 4]
            d = np.linalg.norm(self.lattice[None, :, None, :] - ahead[:, None], axis=-1)
            unsafe = ((d - radii[:, None]) < self.margin) & (people[:, None, :, 5] > 0.5)
            safe = allowed & ~unsafe.any(-1)
            allowed = np.where(safe.any(1, keepdims=True), safe, allowed)
        cost = np.where(allowed, cost, np.inf)
        actions = np.argmin(cost, axis=1)
        actions = np.where(allowed.any(1), actions, n - 1)
        return (actions[0] if single else actions), None
