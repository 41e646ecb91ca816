"""Parallel backends, shared by dataset generation (:mod:`crowdnav_env.datasets`) and the
learners' benchmark, sweeps and rollouts (:mod:`seqgail_algo`).

- :mod:`~crowdnav_parallel.backends`: the backend names (``local``, ``ray``), their check,
  and the one interface, :class:`Backend` (``run(fn, tasks, on_result)``: each task run,
  its result handed back here as it finishes);
- :mod:`~crowdnav_parallel.factory`: :func:`make_backend`;
- :mod:`~crowdnav_parallel.processes`: the local backend (worker processes of this machine);
- :mod:`~crowdnav_parallel.ray_backend`: the Ray backend and its connection (ray imported
  only when a Ray backend runs).

Nothing here knows about environments or learners (it imports neither ``crowdnav_env`` nor
``seqgail_algo``); ray and torch are never imported by this package itself.
"""

from crowdnav_parallel.backends import BACKENDS, WAIT, Backend, check_backend
from crowdnav_parallel.factory import make_backend
from crowdnav_parallel.processes import LocalBackend, mp_context, one_torch_thread
from crowdnav_parallel.ray_backend import RayBackend, RayBackendError, ray_session

__all__ = [
    "BACKENDS",
    "WAIT",
    "Backend",
    "LocalBackend",
    "RayBackend",
    "RayBackendError",
    "check_backend",
    "make_backend",
    "mp_context",
    "one_torch_thread",
    "ray_session",
]
