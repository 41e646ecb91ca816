"""Natively batched vector envs: :class:`CrowdNavVectorEnv` steps every env's robot in one
compiled call (build one with :func:`make_vec`)."""

from crowdnav_env.vector.env import CrowdNavVectorEnv, make_vec

__all__ = ["CrowdNavVectorEnv", "make_vec"]
