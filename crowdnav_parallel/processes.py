"""The local backend: tasks in this process (one worker) or in worker processes of this
machine (forkserver, else spawn), and their start method."""

from __future__ import annotations

import contextlib
import importlib
import multiprocessing as mp
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from crowdnav_parallel.backends import WAIT, run_in_slots


def mp_context(preload: str) -> mp.context.BaseContext:
    """forkserver, whose server imports the module ``preload`` once (its workers fork from it
    with that module, and numba's cache, loaded), else spawn."""
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload([preload])
        return ctx
    return mp.get_context("spawn")


def one_torch_thread() -> None:
    """One intra-op thread in a task process (when torch is loaded there)."""
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


def _start_worker(module: str) -> None:
    """A worker process's start: the task's module (with what it imports) loaded, then one
    torch thread when that loaded torch."""
    importlib.import_module(module)
    one_torch_thread()


class LocalBackend:
    """The local backend (:class:`~crowdnav_parallel.backends.Backend`): ``workers`` worker
    processes (a ``ProcessPoolExecutor``, whose worker that dies raises ``BrokenProcessPool``
    instead of hanging), or this process when ``workers`` is 1.

    :param workers: processes (1: run the tasks in this process, one after the other).
    """

    name = "local"
    local_files = True

    def __init__(self, workers: int = 1) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be an int >= 1, got {workers!r}")
        self.workers: int | None = workers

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
        """See :meth:`Backend.run <crowdnav_parallel.backends.Backend.run>` (``on_lost`` is
        never called: a worker that dies is an error)."""
        if self.workers == 1:
            for task in tasks:
                if task is WAIT:
                    raise RuntimeError("the tasks wait on a task, but none is running")
                if on_start is not None:
                    on_start(task)
                on_result(task, fn(task, *args))
            return
        _run_in_processes(fn, tasks, on_result, args, on_start, int(self.workers or 1))


def _exit_on_signal(signum: int, _frame: Any) -> None:
    raise SystemExit(128 + signum)


@contextlib.contextmanager
def _sigterm_raises() -> Iterator[None]:
    """While the workers run, SIGTERM raises ``SystemExit`` in this process (the main thread
    only: elsewhere nothing changes), so that the pool's cleanup stops them; Python's default
    would end this process at once and leave its workers running their tasks."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _exit_on_signal)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def _run_in_processes(
    fn: Callable[..., Any],
    tasks: Iterable[Any],
    on_result: Callable[[Any, Any], None],
    args: tuple[Any, ...],
    on_start: Callable[[Any], None] | None,
    n_proc: int,
) -> None:
    """The tasks in ``n_proc`` processes; on any error (or Ctrl-C, or SIGTERM) stop them
    all."""
    from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait

    executor = ProcessPoolExecutor(
        n_proc,
        mp_context=mp_context(fn.__module__),
        initializer=_start_worker,
        initargs=(fn.__module__,),
    )
    running: dict[Future, Any] = {}
    try:
        with _sigterm_raises():
            run_in_slots(
                tasks,
                n_proc,
                lambda task: executor.submit(fn, task, *args),
                lambda futures: wait(futures, return_when=FIRST_COMPLETED)[0],
                lambda future, _task: future.result(),
                on_result,
                on_start,
                running,
            )
    except BaseException:
        processes = list((getattr(executor, "_processes", None) or {}).values())
        executor.shutdown(wait=False, cancel_futures=True)
        for p in processes:  # the workers of this executor only
            p.terminate()
        for p in processes:
            p.join(timeout=5)
        raise
    executor.shutdown(wait=True)
