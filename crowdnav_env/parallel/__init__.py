"""Parallel backends, shared by dataset generation (:mod:`crowdnav_env.datasets`) and the
learners' benchmark, sweeps and rollouts (:mod:`seqgail_algo`).

- :mod:`~crowdnav_env.parallel.backends`: the backend names (``local``, ``ray``) and their
  check;
- :mod:`~crowdnav_env.parallel.processes`: the local backend's worker processes;
- :mod:`~crowdnav_env.parallel.ray_backend`: the Ray backend's connection (ray imported only
  when a Ray backend is asked for).

Nothing here knows about environments or learners; ray and torch are never imported by this
package itself.
"""

from crowdnav_env.parallel.backends import BACKENDS, check_backend
from crowdnav_env.parallel.processes import mp_context
from crowdnav_env.parallel.ray_backend import RayBackendError, ray_session

__all__ = ["BACKENDS", "RayBackendError", "check_backend", "mp_context", "ray_session"]
