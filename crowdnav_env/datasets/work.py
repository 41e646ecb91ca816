"""The work folder of a generation, ``<root>/.crowdnav-work/<id>/``: lock, configuration, chunks.

Finished chunks of seeds are kept there as pickle files next to the configuration's hash, so
that rerunning an interrupted generation with the same arguments resumes it.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pickle
import shutil
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from crowdnav_env.datasets.layout import WORK_DIRNAME, DatasetLockedError

_CHUNK_PREFIX = "chunk_"


def _work_dir(root: Path, dataset_id: str) -> Path:
    """The work folder of ``dataset_id`` under the datasets root ``root``."""
    return root / WORK_DIRNAME / dataset_id.replace("/", "__")


def _chunks(start: int, stop: int, size: int) -> list[tuple[int, int]]:
    return [(s, min(s + size, stop)) for s in range(start, stop, size)]


def _default_chunk_size(episodes: int) -> int:
    """About 20 chunks (1..25 episodes each): fine-grained resume and progress."""
    return max(1, min(25, math.ceil(episodes / 20)))


def _chunk_path(work: Path, start: int, stop: int) -> Path:
    return work / f"{_CHUNK_PREFIX}{start:07d}_{stop:07d}.pkl"


@contextlib.contextmanager
def _work_lock(work: Path) -> Iterator[None]:
    """Refuse two generations of one id at once: an OS lock (``fcntl.flock``) on the file
    ``<work>.lock``, which the OS releases when its holder exits, however it ends. So a
    leftover lock file (empty, or naming a pid now used by another program) never blocks;
    a live holder is a :class:`DatasetLockedError` naming its pid (the file holds it)."""
    import fcntl  # POSIX; imported here so that the package imports everywhere

    lock = work.with_name(work.name + ".lock")
    lock.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(lock, os.O_CREAT | os.O_RDWR, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = os.read(fd, 32).decode(errors="replace").strip()
            os.close(fd)
            raise DatasetLockedError(
                f"another generation{f' (pid {pid})' if pid else ''} is writing "
                f"{work.name!r}: it holds the lock on {lock}; wait for it to finish, or stop it"
            ) from None
        except BaseException:
            os.close(fd)
            raise
        # A holder that finished between our open and flock unlinked the file we locked: the
        # lock counts only on the file at the path.
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        yield
    finally:
        lock.unlink(missing_ok=True)  # while holding it: see the inode check above
        os.close(fd)
        with contextlib.suppress(OSError):
            lock.parent.rmdir()  # only when empty


def _prepare_work(
    work: Path, dataset_id: str, config: Any, config_hash: str, overwrite: bool
) -> None:
    """Resume the work folder of this configuration, or refuse (or, with ``overwrite``, wipe)
    one of another; record the configuration and remove what an interruption left behind."""
    config_file = work / "config.json"
    if config_file.exists():
        try:
            stored = json.loads(config_file.read_text()).get("hash")
        except (OSError, ValueError):
            stored = None
        if stored != config_hash:
            if not overwrite:
                raise ValueError(
                    f"{work} holds an unfinished generation of {dataset_id!r} with a different "
                    "configuration; rerun it with the same arguments to resume, or pass "
                    f"overwrite=True (--overwrite) or delete {work} to start over"
                )
            shutil.rmtree(work)
    work.mkdir(parents=True, exist_ok=True)
    if not config_file.exists():
        tmp = work / "config.json.tmp"
        tmp.write_text(json.dumps({"hash": config_hash, "config": config}, indent=2))
        os.replace(tmp, config_file)
    for leftover in [*work.glob("*.tmp"), work / "build", *work.glob("trash*")]:
        if leftover.is_dir():
            shutil.rmtree(leftover)
        elif leftover.exists():
            leftover.unlink()


def _plan_chunks(
    work: Path, chunks: list[tuple[int, int]], job: Mapping[str, Any]
) -> tuple[list[tuple[int, int]], list[dict[str, Any]]]:
    """The chunks already saved in ``work``, and the tasks (``job`` plus ``start``, ``stop``
    and ``path``) of the others."""
    done = [c for c in chunks if _chunk_path(work, *c).exists()]
    pending = [c for c in chunks if not _chunk_path(work, *c).exists()]
    tasks = [
        {**job, "start": start, "stop": stop, "path": str(_chunk_path(work, start, stop))}
        for start, stop in pending
    ]
    return done, tasks


def _read_chunks(work: Path, chunks: list[tuple[int, int]], config_hash: str) -> list[dict]:
    """The recorded episodes of all ``chunks``, in seed order; a chunk that is unreadable or
    of another configuration is deleted (a rerun replays it) and raises ``ValueError``."""
    records: list[dict] = []
    for start, stop in chunks:
        path = _chunk_path(work, start, stop)
        try:
            with open(path, "rb") as f:
                chunk = pickle.load(f)
            ok = chunk["config_hash"] == config_hash and (chunk["start"], chunk["stop"]) == (
                start,
                stop,
            )
        except Exception as e:  # unreadable chunk: drop it so that a rerun replays it
            path.unlink(missing_ok=True)
            raise ValueError(f"unreadable chunk {path} ({e}); deleted it, rerun to replay") from e
        if not ok:
            path.unlink(missing_ok=True)
            raise ValueError(f"chunk {path} belongs to another configuration; deleted it, rerun")
        records.extend(chunk["episodes"])
    return records
