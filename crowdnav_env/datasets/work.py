"""The work folder of a generation, ``<root>/.crowdnav-work/<id>/``: lock, configuration, chunks.

Finished chunks of seeds are kept there next to the configuration's hash, so that rerunning an
interrupted generation with the same arguments resumes it. A chunk is an ``.npz`` file of plain
arrays read with ``allow_pickle=False`` (:func:`_save_chunk`, :func:`_load_chunk`): a file planted
in the work folder can hold wrong data, never code, and (its entries stored uncompressed) never
expands beyond its own size. The ``.pkl`` chunks of earlier versions are never read: they are
deleted and their seeds played again.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from crowdnav_env.datasets.layout import WORK_DIRNAME, DatasetLockedError

_CHUNK_PREFIX = "chunk_"
#: The npz entry holding a chunk's structure (JSON; arrays stand as ``{"__array__": i}``).
_LAYOUT = "layout"


def _work_dir(root: Path, dataset_id: str) -> Path:
    """The work folder of ``dataset_id`` under the datasets root ``root``."""
    return root / WORK_DIRNAME / dataset_id.replace("/", "__")


def _chunks(start: int, stop: int, size: int) -> list[tuple[int, int]]:
    return [(s, min(s + size, stop)) for s in range(start, stop, size)]


def _default_chunk_size(episodes: int) -> int:
    """About 20 chunks (1..25 episodes each): fine-grained resume and progress."""
    return max(1, min(25, math.ceil(episodes / 20)))


def _chunk_path(work: Path, start: int, stop: int) -> Path:
    return work / f"{_CHUNK_PREFIX}{start:07d}_{stop:07d}.npz"


def _plain(value: Any, arrays: list[np.ndarray]) -> Any:
    """``value`` as JSON data, its arrays appended to ``arrays`` (and named by index)."""
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise TypeError(f"a chunk holds an array of dtype {value.dtype}")
        arrays.append(value)
        return {"__array__": len(arrays) - 1}
    if isinstance(value, Mapping):
        if not all(isinstance(k, str) for k in value):
            raise TypeError("a chunk holds a dict with non-str keys")
        return {k: _plain(v, arrays) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v, arrays) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise TypeError(f"a chunk holds a {type(value).__name__}")


def _rebuilt(value: Any, arrays: Any) -> Any:
    if isinstance(value, dict):
        if set(value) == {"__array__"}:
            return arrays[f"a{int(value['__array__'])}"]
        return {k: _rebuilt(v, arrays) for k, v in value.items()}
    if isinstance(value, list):
        return [_rebuilt(v, arrays) for v in value]
    return value


def _save_chunk(path: str | os.PathLike, chunk: dict[str, Any]) -> None:
    """Write a played chunk to ``path`` atomically (a temporary file, fsync, ``os.replace``):
    an npz of its arrays and its structure as JSON text (no pickle)."""
    arrays: list[np.ndarray] = []
    layout = json.dumps(_plain(chunk, arrays))
    path = Path(path)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        entries = {_LAYOUT: np.array(layout), **{f"a{i}": a for i, a in enumerate(arrays)}}
        np.savez(f, **entries)  # type: ignore[arg-type]  # the stub takes **kwds for allow_pickle
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _load_chunk(path: Path) -> dict[str, Any]:
    """A chunk written by :func:`_save_chunk` (``np.load(allow_pickle=False)``: no code runs).
    Its entries must be stored uncompressed, as :func:`_save_chunk` writes them, so reading it
    never takes more memory than its file's size (a compressed "zip bomb" is refused unread)."""
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            if info.compress_type != zipfile.ZIP_STORED or info.file_size > info.compress_size:
                raise ValueError(
                    f"its entry {info.filename!r} is compressed (chunks are written "
                    "uncompressed, so that one expands to no more than its file)"
                )
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    chunk = _rebuilt(json.loads(str(arrays.pop(_LAYOUT))), arrays)
    if not isinstance(chunk, dict):
        raise ValueError("not a chunk")
    return chunk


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
    old = work.glob(f"{_CHUNK_PREFIX}*.pkl")  # earlier versions' chunks: never unpickled
    for leftover in [*work.glob("*.tmp"), work / "build", *work.glob("trash*"), *old]:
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
            chunk = _load_chunk(path)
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
