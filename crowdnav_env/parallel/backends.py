"""The parallel backends a command can run on: ``--backend local`` (worker processes of this
machine, :mod:`~crowdnav_env.parallel.processes`) or ``--backend ray`` (tasks on a Ray
cluster, :mod:`~crowdnav_env.parallel.ray_backend`)."""

from __future__ import annotations

#: The backends of the commands that take ``--backend``.
BACKENDS = ("local", "ray")


def check_backend(backend: str, address: str | None = None) -> None:
    """``ValueError`` for an unknown backend, or an ``address`` without the Ray backend."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {list(BACKENDS)}")
    if address is not None and backend != "ray":
        raise ValueError(f"an address ({address!r}) needs backend='ray' (--backend ray)")
    if address is not None and (not isinstance(address, str) or not address.strip()):
        raise ValueError(f"address must be 'auto', HOST:PORT or ray://HOST:PORT, got {address!r}")
