"""The parallel backends a command can run on: ``--backend local`` (worker processes of this
machine, :mod:`~crowdnav_parallel.processes`) or ``--backend ray`` (tasks on a Ray cluster,
:mod:`~crowdnav_parallel.ray_backend`), behind one interface, :class:`Backend`.

A backend runs ``fn(task, *args)`` for each task of an iterable, at most ``workers`` at once,
and hands each result to the caller's ``on_result(task, result)`` in this process as it
finishes. Tasks are taken from the iterable only when a slot is free, so a caller whose tasks
wait on others (the benchmark's jobs) yields :data:`WAIT` when none can start before a running
one finishes. On any error (the caller's ``on_result`` included, or Ctrl-C) the running tasks
are stopped and the error raised.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable
from typing import Any, Protocol

#: The backends of the commands that take ``--backend``.
BACKENDS = ("local", "ray")


class _Wait:
    def __repr__(self) -> str:
        return "WAIT"


#: What a task iterable yields when no task can start before a running one finishes.
WAIT: Any = _Wait()

_END = object()


def check_backend(backend: str, address: str | None = None) -> None:
    """``ValueError`` for an unknown backend, or an ``address`` without the Ray backend."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {list(BACKENDS)}")
    if address is not None and backend != "ray":
        raise ValueError(f"an address ({address!r}) needs backend='ray' (--backend ray)")
    if address is not None and (not isinstance(address, str) or not address.strip()):
        raise ValueError(f"address must be 'auto', HOST:PORT or ray://HOST:PORT, got {address!r}")


class Backend(Protocol):
    """Where picklable tasks run (:func:`~crowdnav_parallel.factory.make_backend` makes one).

    :ivar name: ``"local"`` or ``"ray"``.
    :ivar workers: tasks at once (None: one per CPU of the Ray cluster; 1: the local backend
        runs them in this process).
    :ivar local_files: whether the tasks run on this machine and may write its files (the
        local backend); else they may run on other nodes, and what they produce comes back
        in their results.
    """

    name: str
    workers: int | None
    local_files: bool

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
        """Run ``fn(task, *args)`` (a module-level function) for each task of ``tasks``;
        ``on_result(task, result)`` here as each finishes, ``on_start(task)`` as each starts.

        :param on_lost: the stand-in result of a task whose worker was lost after the
            backend's retries (Ray); None: that error is raised. A local worker that dies is
            a ``BrokenProcessPool`` error.
        """
        ...


def run_in_slots(
    tasks: Iterable[Any],
    slots: int,
    submit: Callable[[Any], Hashable],
    wait: Callable[[list[Any]], Iterable[Any]],
    result: Callable[[Any, Any], Any],
    on_result: Callable[[Any, Any], None],
    on_start: Callable[[Any], None] | None,
    running: dict[Any, Any],
) -> None:
    """The backends' one loop: keep up to ``slots`` tasks running (``submit(task)``: its
    handle, kept in ``running`` with its task), ``wait(handles)`` for some to finish, and hand
    each one's ``result(handle, task)`` to ``on_result``; until ``tasks`` is exhausted and
    nothing runs. The caller stops what is left in ``running`` when this raises."""
    source = iter(tasks)
    exhausted = False
    while True:
        while not exhausted and len(running) < slots:
            task = next(source, _END)
            if task is _END:
                exhausted = True
            elif task is WAIT:
                if not running:
                    raise RuntimeError("the tasks wait on a task, but none is running")
                break
            else:
                if on_start is not None:
                    on_start(task)
                running[submit(task)] = task
        if not running:
            return
        for handle in wait(list(running)):
            task = running.pop(handle)
            on_result(task, result(handle, task))
