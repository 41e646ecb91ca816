"""``make_backend``: the :class:`~crowdnav_parallel.backends.Backend` a command asked for."""

from __future__ import annotations

from collections.abc import Mapping

from crowdnav_parallel.backends import Backend, check_backend
from crowdnav_parallel.processes import LocalBackend
from crowdnav_parallel.ray_backend import RayBackend


def make_backend(
    name: str = "local",
    workers: int | None = 1,
    address: str | None = None,
    *,
    retries: int = 0,
    env: Mapping[str, str] | None = None,
) -> Backend:
    """The backend ``name`` (``"local"`` or ``"ray"``; ray is imported only when it runs).

    :param workers: tasks at once: local processes (1: in this process), or Ray tasks (None:
        one per CPU of the cluster; also the CPUs of the local Ray instance started when
        ``address`` is None).
    :param address: the Ray cluster (``"auto"``, ``host:port``; only with ``"ray"``).
    :param retries: Ray only: retries of a task whose worker died (local: a dead worker is an
        error).
    :param env: Ray only: environment variables of this process that the tasks must see
        (local workers inherit this process's).
    :raises ValueError: an unknown backend, an address without Ray, bad ``workers``.
    """
    check_backend(name, address)
    if name == "ray":
        return RayBackend(workers, address, retries=retries, env=env)
    if workers is None:
        raise ValueError("workers must be an int >= 1, got None (None: with backend='ray' only)")
    return LocalBackend(workers)
