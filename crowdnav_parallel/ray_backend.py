"""The Ray backend: its connection (``--backend ray [--address ADDR]`` for any command) and
:class:`RayBackend`, the :class:`~crowdnav_parallel.backends.Backend` of Ray tasks.

Nothing here imports ray until a Ray backend is asked for, so the package imports without the
``ray`` extra. :func:`ray_session` connects to a running cluster (``address``: ``"auto"``, a
``host:port`` of its head node, or a ``ray://`` client address) or, with no address, starts a
local one bound to 127.0.0.1 only, with no dashboard unless asked; a missing ray or an
unreachable address is a :class:`RayBackendError` (a ``ValueError``: the command line prints
it as one ``crowdnav: error:`` line) naming the fix.

Tasks run on the cluster's workers, which import the project's packages: install them on every
node.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import socket
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any

from crowdnav_parallel.backends import run_in_slots
from crowdnav_parallel.processes import one_torch_thread

#: Seconds to wait for a TCP connection to an explicit ``host:port`` address before giving up
#: (``ray.init`` itself retries an unreachable head for minutes).
CONNECT_TIMEOUT_S = 5.0

INSTALL_HINT = "pip install 'crowdnav-seqgail[ray]'"


class RayBackendError(ValueError):
    """The Ray backend cannot be used: ray is missing, or the cluster is unreachable."""


def import_ray() -> Any:
    """The ``ray`` module; :class:`RayBackendError` with the install command when missing."""
    try:
        import ray
    except ImportError as e:
        raise RayBackendError(
            f"the Ray backend needs ray, which is not installed ({e}): {INSTALL_HINT}, "
            "or use --backend local"
        ) from None
    return ray


def _host_port(address: str) -> tuple[str, int] | None:
    """The ``(host, port)`` of an explicit address (None for ``auto``/``local``)."""
    bare = address.removeprefix("ray://")
    host, sep, port = bare.rpartition(":")
    if not sep or not port.isdigit():
        return None
    return host.strip("[]") or "127.0.0.1", int(port)


def check_reachable(address: str) -> None:
    """Fail fast when nothing listens at an explicit ``host:port`` address."""
    hp = _host_port(address)
    if hp is None:
        return
    try:
        socket.create_connection(hp, timeout=CONNECT_TIMEOUT_S).close()
    except OSError as e:
        raise RayBackendError(
            f"cannot reach a Ray cluster at {address} ({e}): start one there with "
            "'ray start --head' (its port is the one to pass), check the address, or omit "
            "--address to start a local one"
        ) from None


def _quiet_init_kwargs() -> dict[str, Any]:
    return {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}


def _local_runtime_env() -> dict[str, Any]:
    """Workers of a local cluster import this very checkout of the packages, as the driver does
    (not another install of them)."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = [here, *(p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p)]
    return {"env_vars": {"PYTHONPATH": os.pathsep.join(dict.fromkeys(path))}}


#: Ray's switch between cluster and local-only mode (its ``ray_constants.ENABLE_RAY_CLUSTER``,
#: read when ray is imported): "0" makes a node's address 127.0.0.1, where Ray otherwise
#: takes the machine's interface address (whatever ``_node_ip_address`` says) and binds its
#: services on every interface.
LOCAL_ONLY_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
LOOPBACK = "127.0.0.1"


@contextlib.contextmanager
def ray_session(
    address: str | None = None,
    num_cpus: int | None = None,
    dashboard: bool = False,
    on_start: Callable[[str], None] | None = None,
) -> Iterator[Any]:
    """Ray, connected for the duration of the block; yields the ``ray`` module.

    An already initialised Ray (e.g. a test's session, or the command line's) is used as it
    is and left running (``address`` is only checked to answer).
    Otherwise connect to ``address`` or, when None, start a local instance of ``num_cpus``
    CPUs (None: all of this machine's) bound to 127.0.0.1 only, and shut it down (or
    disconnect) afterwards.

    :param dashboard: start the local instance's dashboard (and its job API), on 127.0.0.1;
        off by default: on another interface they let anyone who reaches it run code.
    :param on_start: called with one line saying what was started or joined (its address,
        the dashboard's URL or "no dashboard").
    :raises RayBackendError: ray is not installed, no cluster answers at ``address``, or a
        local instance would not be loopback-only (ray imported before this call set
        :data:`LOCAL_ONLY_ENV`).
    """
    if address is None and "ray" not in sys.modules:
        os.environ.setdefault(LOCAL_ONLY_ENV, "0")
    ray = import_ray()
    if address is not None:
        check_reachable(address)
    if ray.is_initialized():
        yield ray
        return
    if address is not None:
        try:
            context = ray.init(address=address, **_quiet_init_kwargs())
        except ConnectionError as e:
            raise RayBackendError(
                f"cannot connect to a Ray cluster at {address!r} ({e}): start one with "
                "'ray start --head' (then --address auto on its nodes), or omit --address to "
                "start a local one"
            ) from None
        started = f"the cluster at {address} (this node {context.address_info['node_ip_address']})"
    else:
        ip = ray.util.get_node_ip_address()
        if ip != LOOPBACK:
            raise RayBackendError(
                f"a local Ray instance here would take the address {ip}, not {LOOPBACK} (ray "
                f"was imported before it could be made local-only, or {LOCAL_ONLY_ENV} is "
                f"set): set {LOCAL_ONLY_ENV}=0 before importing ray, or pass --address"
            )
        kwargs = {**_quiet_init_kwargs(), "include_dashboard": dashboard}
        if dashboard:
            kwargs["dashboard_host"] = LOOPBACK
        context = ray.init(
            address="local",  # a new instance, whatever RAY_ADDRESS says
            num_cpus=num_cpus,
            runtime_env=_local_runtime_env(),
            _node_ip_address=LOOPBACK,
            **kwargs,
        )
        url = context.dashboard_url
        started = f"a local instance on {context.address_info['node_ip_address']}, " + (
            f"dashboard at http://{url}" if url else "no dashboard"
        )
    try:
        if on_start is not None:
            on_start(started)
        yield ray
    finally:
        ray.shutdown()


def cluster_cpus(ray: Any) -> int:
    """The CPUs of the connected cluster (at least 1)."""
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def loopback_problem() -> str | None:
    """Why starting Ray here would break the project machines' loopback-only rule, or None.

    On those machines (root, ``unshare -n`` available) Ray runs only inside a network
    namespace that has just the loopback (``scripts/loopback``); elsewhere (not root, or no
    namespaces, e.g. an unprivileged container) there is no such rule.
    """
    import shutil
    import subprocess

    others = [name for _, name in socket.if_nameindex() if name != "lo"]
    if os.geteuid() != 0 or not others or shutil.which("unshare") is None:
        return None
    can_unshare = subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode == 0
    if not can_unshare:
        return None
    return (
        f"refusing to start Ray as root with network interfaces {others} while a loopback-only "
        "namespace is available: run the command through scripts/loopback (make test does)"
    )


_NO_TASK = object()


def _ray_task(fn: Callable[..., Any], env: Mapping[str, str], task: Any, *args: Any) -> Any:
    """A Ray task: ``fn(task, *args)`` with the driver's ``env`` and one torch thread."""
    one_torch_thread()
    os.environ.update(env)
    return fn(task, *args)


class RayBackend:
    """The Ray backend (:class:`~crowdnav_parallel.backends.Backend`): each task a Ray task of
    one CPU, at most ``workers`` at once, in a :func:`ray_session` for the duration of
    :meth:`run` (none is started when there is no task).

    :param workers: tasks at once, and the CPUs of the local instance started when
        ``address`` is None (None: all of the cluster's).
    :param address: the cluster (``"auto"``, ``host:port``); None starts a local one.
    :param retries: retries of a task whose worker process died (a node lost, a process
        killed); a task's own error is not retried.
    :param env: environment variables of this process that the tasks must see.
    """

    name = "ray"
    local_files = False

    def __init__(
        self,
        workers: int | None = None,
        address: str | None = None,
        retries: int = 0,
        env: Mapping[str, str] | None = None,
    ) -> None:
        if workers is not None and (
            isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
        ):
            raise ValueError(f"workers must be None or an int >= 1, got {workers!r}")
        self.workers = workers
        self.address = address
        self.retries = retries
        self.env = dict(env or {})

    def run(
        self,
        fn: Callable[..., Any],
        tasks: Iterable[Any],
        on_result: Callable[[Any, Any], None],
        *,
        args: tuple[Any, ...] = (),
        on_start: Callable[[Any], None] | None = None,
        on_lost: Callable[[Any, Exception], Any] | None = None,
    ) -> None:
        """See :meth:`Backend.run <crowdnav_parallel.backends.Backend.run>`; a task's own
        error is raised as it is (a ``ValueError`` stays one), a worker or node lost after
        the retries goes to ``on_lost``. On any error the running tasks are cancelled."""
        source = iter(tasks)
        first = next(source, _NO_TASK)
        if first is _NO_TASK:
            return
        remaining = itertools.chain([first], source)
        num_cpus = self.workers if self.address is None else None
        with ray_session(self.address, num_cpus=num_cpus) as ray:
            remote = ray.remote(num_cpus=1, max_retries=self.retries, retry_exceptions=False)(
                _ray_task
            ).options(name=fn.__name__)

            def result(ref: Any, task: Any) -> Any:
                try:
                    return ray.get(ref)
                except ray.exceptions.RayTaskError:
                    raise
                except ray.exceptions.RayError as e:
                    if on_lost is None:
                        raise
                    return on_lost(task, e)

            running: dict[Any, Any] = {}
            try:
                run_in_slots(
                    remaining,
                    cluster_cpus(ray) if self.workers is None else self.workers,
                    lambda task: remote.remote(fn, self.env, task, *args),
                    lambda refs: ray.wait(refs, num_returns=1)[0],
                    result,
                    on_result,
                    on_start,
                    running,
                )
            except BaseException:
                for ref in running:
                    ray.cancel(ref, force=True)
                raise
