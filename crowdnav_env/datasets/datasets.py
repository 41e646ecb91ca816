"""Demonstration datasets: generate them with an expert, load them back (Minari, hdf5).

Generation (:func:`generate_demonstrations`, ``crowdnav demos generate``) plays a
:mod:`demonstrator <crowdnav_env.agents.demonstrators>` over scenario seeds of the *training*
split, in parallel processes, and writes a Minari dataset with
``minari.create_dataset_from_buffers``. Loading (:func:`load_demonstrations`) finds an id under
the repository's ``demos/`` folder first, then under Minari's datasets path
(``MINARI_DATASETS_PATH``, default ``~/.minari/datasets``), or opens a dataset folder by path.

Layout of one episode of T steps (Minari's convention: one more observation and info than
actions, ``infos[t]`` goes with ``observations[t]``):

===============================  ================  =============================================
key                              shape, dtype      meaning
===============================  ================  =============================================
observations                     (T+1, D) float32  the env's flat observations (reset first)
actions                          (T,) int64        the lattice actions taken
rewards / terminations /         (T,)              as returned by ``env.step``
truncations
infos/scenario_seed              (T+1,) int64      the scenario seed (constant)
infos/robot_position             (T+1, 2) float64  robot position, world coordinates
infos/is_success                 (T+1,) bool       the step that led to obs t reached the goal
infos/collision                  (T+1,) int8       ... collided: 0 none, 1 human, 2 obstacle
infos/min_human_distance         (T+1,) float64    ... smallest gap to a person (inf at reset)
infos/planning_time              (T+1,) float64    s the expert planned at obs t (0 at t = T)
infos/plan_length                (T+1,) int32      points of the plan made at obs t (0 at T)
infos/plan_path                  (T+1, L, 2) f64   that plan, world coordinates, NaN-padded to
                                                   the episode's longest plan L
===============================  ================  =============================================

Plans (the expert's continuous path) vary in length, and Minari infos need one shape per
step, so each plan is padded with NaN to the longest plan of its episode, with its length
alongside; :func:`episode_plans` gives back the list of unpadded (n_t, 2) arrays. Episode
metadata (``dataset.storage.get_episode_metadata``) holds ``seed`` and
``options = {"scenario_seed": s}`` (reset with ``env.reset(options=...)`` to replay it),
``scenario`` (the family) and ``metrics`` (the env's ``episode_metrics`` as JSON, non-finite
numbers as strings such as ``"nan"``). Episodes were played after
``env.reset(seed=s, options={"scenario_seed": s})``. Dataset
metadata holds Minari's keys (``algorithm_name``, ``env_spec``, ``code_permalink``,
``requirements``) and ``crowdnav``: the demonstrator's name, factory, arguments and metadata
(weights, planner settings), the full env config, seeds, code version and git commit, the
command and arguments (:func:`dataset_info` returns it).

Interruptions: every finished chunk of seeds is saved under ``<root>/.crowdnav-work/<id>/``
(a hidden folder Minari ignores) with a hash of the configuration; rerunning the same
generation reuses them (a different configuration is refused), the dataset is built in that
folder and only then moved to ``<root>/<id>`` with ``os.replace``, so a half-written dataset
never sits under its final id. A ``<id>.lock`` file next to the work folder stops two
generations of one id from running at once.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import hashlib
import json
import math
import multiprocessing as mp
import os
import pickle
import shutil
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.agents.demonstrators import (
    DEMONSTRATORS,
    default_demonstrator,
    get_demonstrator_factory,
    make_demonstrator,
)
from crowdnav_env.sim.world import COLLISION_NAMES
from crowdnav_env.splits import SPLITS

#: Shipped datasets: ``<repository>/demos/<namespace>/<name>-vN/data/``.
DEMOS_DIR = Path(__file__).resolve().parents[2] / "demos"
#: Hidden folder (under the datasets root) holding unfinished generations.
WORK_DIRNAME = ".crowdnav-work"
#: Version of this module's dataset layout (stored in the metadata).
FORMAT_VERSION = 1
#: ``infos/collision`` codes.
COLLISION_CODES: dict[str | None, int] = {name: code for code, name in COLLISION_NAMES.items()}

_CHUNK_PREFIX = "chunk_"


class DatasetExistsError(FileExistsError, ValueError):
    """A dataset with this id already exists (pass ``overwrite=True`` to replace it)."""


class GenerationInterrupted(RuntimeError):
    """Raised by an ``on_chunk`` callback to stop a generation (tests use it)."""


# ----------------------------------------------------------------------------- helpers
def default_dataset_id(scenario: str, policy: str, version: int = 0) -> str:
    """``crowdnav/<scenario>/<policy>-v<version>``."""
    return f"crowdnav/{scenario}/{policy}-v{version}"


def minari_root() -> Path:
    """Minari's datasets folder (``MINARI_DATASETS_PATH`` or ``~/.minari/datasets``)."""
    from minari.storage.datasets_root_dir import get_dataset_path

    return Path(get_dataset_path()).resolve()


def search_roots() -> list[Path]:
    """Where ids are looked up, in order: the repository's ``demos/``, then Minari's path."""
    return [DEMOS_DIR, minari_root()]


@contextlib.contextmanager
def _minari_path(root: Path) -> Iterator[None]:
    """Point Minari at ``root`` (``MINARI_DATASETS_PATH``) for the duration."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _validate_id(dataset_id: str) -> None:
    from minari.dataset.minari_dataset import DATASET_ID_RE

    m = DATASET_ID_RE.fullmatch(dataset_id) if isinstance(dataset_id, str) else None
    if m is None or m.group("version") is None:
        raise ValueError(
            f"malformed dataset id {dataset_id!r}: ids are 'namespace/name-vN', "
            "e.g. 'crowdnav/room/rrtstar-v0'"
        )


def git_commit() -> str | None:
    """The repository's checked-out commit (read from ``.git``, no git process), or None."""
    try:
        git = DEMOS_DIR.parent / ".git"
        if git.is_file():  # a worktree: "gitdir: <path>"
            git = Path(git.read_text().split(":", 1)[1].strip())
        head = (git / "HEAD").read_text().strip()
        if not head.startswith("ref:"):
            return head or None
        ref = head.split(":", 1)[1].strip()
        common = git
        if (git / "commondir").is_file():
            common = (git / (git / "commondir").read_text().strip()).resolve()
        for base in (git, common):
            if (base / ref).is_file():
                return (base / ref).read_text().strip()
            packed = base / "packed-refs"
            if packed.is_file():
                for line in packed.read_text().splitlines():
                    if line.endswith(" " + ref):
                        return line.split()[0]
    except (OSError, IndexError):
        pass
    return None


def _jsonable(x: Any) -> Any:
    """JSON-safe copy: numpy -> lists/scalars, tuples -> lists, non-finite floats -> str."""
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        f = float(x)
        return f if math.isfinite(f) else str(f)
    if x is None or isinstance(x, str):
        return x
    return repr(x)


def _factory_name(factory: Any) -> str:
    if isinstance(factory, str):
        return factory
    return f"{getattr(factory, '__module__', '?')}:{getattr(factory, '__qualname__', factory)}"


def _env_id_for(scenario: str) -> str:
    from crowdnav_env import ENV_IDS

    for env_id, kwargs in ENV_IDS.items():
        if kwargs.get("scenario") == scenario:
            return env_id
    return "CrowdNav-v0"


def _chunks(start: int, stop: int, size: int) -> list[tuple[int, int]]:
    return [(s, min(s + size, stop)) for s in range(start, stop, size)]


def _default_chunk_size(episodes: int) -> int:
    """About 20 chunks (1..25 episodes each): fine-grained resume and progress."""
    return max(1, min(25, math.ceil(episodes / 20)))


# ------------------------------------------------------------------------ the worker
_WORKER_CACHE: dict[str, tuple[gym.Env, Any]] = {}


def _worker_setup(env_id: str, env_kwargs: dict, factory: Any, policy_kwargs: dict):
    key = json.dumps([env_id, env_kwargs, _factory_name(factory), policy_kwargs], sort_keys=True)
    if key not in _WORKER_CACHE:
        import crowdnav_env  # noqa: F401  (registers the ids in a fresh process)
        from crowdnav_env.agents.demonstrators import _import_factory

        make = _import_factory(factory) if isinstance(factory, str) else factory
        _WORKER_CACHE.clear()
        _WORKER_CACHE[key] = (gym.make(env_id, **env_kwargs), make(**policy_kwargs))
    return _WORKER_CACHE[key]


def _stack(items: list) -> Any:
    if isinstance(items[0], Mapping):
        return {k: _stack([it[k] for it in items]) for k in items[0]}
    return np.stack(items)


def record_episode(env: gym.Env, demonstrator: Any, scenario_seed: int) -> dict[str, Any]:
    """Play one episode of ``demonstrator`` on scenario ``scenario_seed``; the arrays of it.

    The env is reset with ``env.reset(seed=s, options={"scenario_seed": s})``.
    """
    s = int(scenario_seed)
    obs, _ = env.reset(seed=s, options={"scenario_seed": s})
    demonstrator.reset(env)
    u = env.unwrapped
    observations, actions, rewards, terms, truncs = [obs], [], [], [], []
    success, collision, gaps = [False], [0], [math.inf]
    positions = [u.robot_position]
    plans: list[np.ndarray] = []
    planning: list[float] = []
    while True:
        a = int(demonstrator.act(env, obs))
        path = np.asarray(demonstrator.last_path, dtype=np.float64).reshape(-1, 2)
        plans.append(path)
        planning.append(float(demonstrator.last_planning_time))
        obs, reward, terminated, truncated, info = env.step(a)
        observations.append(obs)
        actions.append(a)
        rewards.append(float(reward))
        terms.append(bool(terminated))
        truncs.append(bool(truncated))
        success.append(bool(info["is_success"]))
        collision.append(COLLISION_CODES[info["collision"]])
        gaps.append(float(info["min_human_distance"]))
        positions.append(u.robot_position)
        if terminated or truncated:
            break
    n = len(actions) + 1
    plans.append(np.zeros((0, 2)))
    planning.append(0.0)
    longest = max(1, max(len(p) for p in plans))
    plan_path = np.full((n, longest, 2), np.nan)
    for t, p in enumerate(plans):
        plan_path[t, : len(p)] = p
    return {
        "seed": s,
        "scenario": u.scenario.family,
        "observations": _stack(observations),
        "actions": np.asarray(actions, dtype=np.int64),
        "rewards": np.asarray(rewards, dtype=np.float64),
        "terminations": np.asarray(terms, dtype=bool),
        "truncations": np.asarray(truncs, dtype=bool),
        "infos": {
            "scenario_seed": np.full(n, s, dtype=np.int64),
            "robot_position": np.asarray(positions, dtype=np.float64),
            "is_success": np.asarray(success, dtype=bool),
            "collision": np.asarray(collision, dtype=np.int8),
            "min_human_distance": np.asarray(gaps, dtype=np.float64),
            "planning_time": np.asarray(planning, dtype=np.float64),
            "plan_length": np.asarray([len(p) for p in plans], dtype=np.int32),
            "plan_path": plan_path,
        },
        "metrics": info["episode_metrics"],
    }


def _run_chunk(task: dict[str, Any]) -> dict[str, Any]:
    """Play the seeds ``[start, stop)`` and save them (atomically) to ``task["path"]``."""
    env, demo = _worker_setup(
        task["env_id"], task["env_kwargs"], task["factory"], task["policy_kwargs"]
    )
    started = time.perf_counter()
    episodes = [record_episode(env, demo, s) for s in range(task["start"], task["stop"])]
    path = Path(task["path"])
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        pickle.dump(
            {
                "config_hash": task["config_hash"],
                "start": task["start"],
                "stop": task["stop"],
                "episodes": episodes,
            },
            f,
            protocol=pickle.HIGHEST_PROTOCOL,
        )
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return {
        "start": task["start"],
        "stop": task["stop"],
        "episodes": len(episodes),
        "steps": sum(len(e["actions"]) for e in episodes),
        "seconds": time.perf_counter() - started,
        "pid": os.getpid(),
        "reused": False,
    }


def _run_parallel(tasks: list[dict], n_proc: int, bar: Any, on_chunk: Callable | None) -> None:
    """Run the chunk tasks in ``n_proc`` processes; on any error (or Ctrl-C) stop them all.

    A ``ProcessPoolExecutor``: a worker that dies raises ``BrokenProcessPool`` here instead
    of hanging. Finished chunks are on disk already (each worker writes its own).
    """
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    executor = ProcessPoolExecutor(n_proc, mp_context=_mp_context())
    try:
        pending = {executor.submit(_run_chunk, t) for t in tasks}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                r = future.result()
                bar.update(r["episodes"])
                if on_chunk is not None:
                    on_chunk(r)
    except BaseException:
        processes = list((getattr(executor, "_processes", None) or {}).values())
        executor.shutdown(wait=False, cancel_futures=True)
        for p in processes:  # the workers of this executor only
            p.terminate()
        for p in processes:
            p.join(timeout=5)
        raise
    executor.shutdown(wait=True)


def _mp_context() -> mp.context.BaseContext:
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        # Workers fork from a server that has the env (and numba's cache) imported once.
        ctx.set_forkserver_preload(["crowdnav_env.datasets.datasets"])
        return ctx
    return mp.get_context("spawn")


# ----------------------------------------------------------------------- generation
def generate_demonstrations(
    scenario: str = "room",
    episodes: int = 100,
    workers: int = 1,
    out: str | os.PathLike | None = None,
    dataset_id: str | None = None,
    policy: str | None = None,
    n_humans: int = 5,
    env_options: Mapping[str, Any] | None = None,
    seed_start: int = 0,
    progress: bool = True,
    *,
    policy_kwargs: Mapping[str, Any] | None = None,
    overwrite: bool = False,
    chunk_size: int | None = None,
    command: str | None = None,
    on_chunk: Callable[[dict[str, Any]], None] | None = None,
) -> Path:
    """Play an expert over training seeds and write a Minari dataset; its folder.

    Episode ``i`` plays scenario seed ``seed_start + i`` (all in ``SPLITS["train"]``, else
    ``ValueError``), reset with ``env.reset(options={"scenario_seed": s})``. Seeds are cut
    into chunks played by ``workers`` processes; finished chunks are kept under
    ``<root>/.crowdnav-work/`` so that rerunning an interrupted generation resumes it. The
    result does not depend on ``workers`` (except the measured ``planning_time``).

    :param scenario: scenario family (``crowdnav_env.SCENARIOS``).
    :param episodes: number of episodes (one per seed).
    :param workers: processes (1: in this process).
    :param out: datasets root folder (like ``MINARI_DATASETS_PATH``); the dataset goes to
        ``<out>/<dataset_id>/``. Default: Minari's datasets path. Use ``demos`` to ship it.
    :param dataset_id: Minari id ``namespace/name-vN``; default
        ``crowdnav/<scenario>/<policy>-v0``.
    :param policy: demonstrator name (``crowdnav_env.agents.demonstrators.DEMONSTRATORS``); default
        ``"rrtstar"`` when registered, else required.
    :param n_humans: people per scenario.
    :param env_options: other ``gym.make`` options (``CrowdNavConfig`` fields).
    :param seed_start: first scenario seed.
    :param progress: show a tqdm progress bar over episodes.
    :param policy_kwargs: keyword arguments of the demonstrator's factory.
    :param overwrite: replace an existing dataset with this id, and discard unfinished work
        of a different configuration (else both raise).
    :param chunk_size: episodes per chunk (default: about 20 chunks, at most 25 episodes).
    :param command: the command line to record in the metadata (the CLI passes it).
    :param on_chunk: called in this process after each chunk (finished or reused) with
        ``{"start", "stop", "episodes", "reused", ...}``; an exception raised by it stops the
        generation, keeping the finished chunks.
    :raises DatasetExistsError: the id exists and ``overwrite`` is False.
    """
    import minari
    import tqdm

    from crowdnav_env import SCENARIOS, __version__

    # ---- validate
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; valid: {sorted(SCENARIOS)}")
    for name, value, lo in (("episodes", episodes, 1), ("workers", workers, 1)):
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < lo:
            raise ValueError(f"{name} must be an int >= {lo}, got {value!r}")
    episodes, workers = int(episodes), int(workers)
    train = SPLITS["train"]
    if not isinstance(seed_start, (int, np.integer)) or isinstance(seed_start, bool):
        raise ValueError(f"seed_start must be an int, got {seed_start!r}")
    seed_start = int(seed_start)
    if seed_start < train.start or seed_start + episodes > train.stop:
        raise ValueError(
            f"seeds {seed_start}..{seed_start + episodes - 1} leave the training split "
            f"{train.start}..{train.stop - 1}: demonstrations never use validation or test seeds"
        )
    if policy is None:
        policy = default_demonstrator()
        if policy is None:
            raise ValueError(
                "no default demonstrator ('rrtstar' is not registered): choose one of "
                f"{sorted(DEMONSTRATORS)}"
            )
    factory = get_demonstrator_factory(policy)  # ValueError for an unknown name
    policy_kwargs = dict(policy_kwargs or {})
    env_options = dict(env_options or {})
    clash = sorted({"scenario", "n_humans"} & set(env_options))
    if clash:
        raise ValueError(f"pass {clash} as arguments, not in env_options")
    chunk_size = _default_chunk_size(episodes) if chunk_size is None else int(chunk_size)
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    dataset_id = dataset_id or default_dataset_id(scenario, policy)
    _validate_id(dataset_id)

    root = Path(out).resolve() if out is not None else minari_root()
    final = root / dataset_id
    if final.exists() and not overwrite:
        raise DatasetExistsError(
            f"dataset {dataset_id!r} already exists at {final}; pass overwrite=True "
            "(--overwrite) to replace it, or choose another id / version"
        )

    env_id = _env_id_for(scenario)
    env_kwargs = {"scenario": scenario, "n_humans": int(n_humans), **env_options}
    env = gym.make(env_id, **env_kwargs)  # validates the options
    demo = make_demonstrator(policy, **policy_kwargs)

    config = _jsonable(
        {
            "format_version": FORMAT_VERSION,
            "crowdnav_version": __version__,
            "dataset_id": dataset_id,
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "policy": policy,
            "factory": _factory_name(factory),
            "policy_kwargs": policy_kwargs,
            "demonstrator_metadata": demo.metadata,
            "seed_start": seed_start,
            "episodes": episodes,
            "chunk_size": chunk_size,
        }
    )
    config_hash = hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:16]

    # ---- the work folder (resume or refuse to mix)
    work = root / WORK_DIRNAME / dataset_id.replace("/", "__")
    config_file = work / "config.json"
    with _work_lock(work):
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

        # ---- play the chunks that are not done yet
        chunks = _chunks(seed_start, seed_start + episodes, chunk_size)

        def chunk_path(start: int, stop: int) -> Path:
            return work / f"{_CHUNK_PREFIX}{start:07d}_{stop:07d}.pkl"

        done = [c for c in chunks if chunk_path(*c).exists()]
        pending = [c for c in chunks if not chunk_path(*c).exists()]
        tasks = [
            {
                "env_id": env_id,
                "env_kwargs": env_kwargs,
                "factory": factory,
                "policy_kwargs": policy_kwargs,
                "config_hash": config_hash,
                "start": start,
                "stop": stop,
                "path": str(chunk_path(start, stop)),
            }
            for start, stop in pending
        ]
        started = time.perf_counter()
        bar = tqdm.tqdm(
            total=episodes,
            initial=sum(b - a for a, b in done),
            desc=f"demos {dataset_id}",
            unit="ep",
            disable=not progress,
            dynamic_ncols=True,
        )
        try:
            for start, stop in done:
                if on_chunk is not None:
                    on_chunk(
                        {"start": start, "stop": stop, "episodes": stop - start, "reused": True}
                    )
            n_proc = min(workers, len(tasks))
            if n_proc > 1:
                try:
                    pickle.dumps(factory)
                except Exception as e:
                    raise ValueError(
                        f"demonstrator factory {factory!r} cannot be sent to worker processes "
                        f"({e}): register a module-level class or function, or use workers=1"
                    ) from e
            if n_proc <= 1:
                for r in map(_run_chunk, tasks):
                    bar.update(r["episodes"])
                    if on_chunk is not None:
                        on_chunk(r)
            else:
                _run_parallel(tasks, n_proc, bar, on_chunk)
        finally:
            bar.close()
        play_seconds = time.perf_counter() - started

        # ---- read the chunks back, in seed order
        records: list[dict] = []
        for start, stop in chunks:
            path = chunk_path(start, stop)
            try:
                with open(path, "rb") as f:
                    chunk = pickle.load(f)
                ok = chunk["config_hash"] == config_hash and (chunk["start"], chunk["stop"]) == (
                    start,
                    stop,
                )
            except Exception as e:  # unreadable chunk: drop it so that a rerun replays it
                path.unlink(missing_ok=True)
                raise ValueError(
                    f"unreadable chunk {path} ({e}); deleted it, rerun to replay"
                ) from e
            if not ok:
                path.unlink(missing_ok=True)
                raise ValueError(
                    f"chunk {path} belongs to another configuration; deleted it, rerun"
                )
            records.extend(chunk["episodes"])

        # ---- build the Minari dataset in the work folder, then move it into place
        from minari.data_collector import EpisodeBuffer

        buffers = [
            EpisodeBuffer(
                seed=r["seed"],
                options={"scenario_seed": r["seed"]},
                observations=r["observations"],
                actions=r["actions"],
                rewards=r["rewards"],
                terminations=r["terminations"],
                truncations=r["truncations"],
                infos=r["infos"],
            )
            for r in records
        ]
        commit = git_commit()
        build = work / "build"
        unwrapped = env.unwrapped
        with _minari_path(build), warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*is set to None.*", category=UserWarning)
            warnings.filterwarnings("ignore", message="env_spec is None", category=UserWarning)
            dataset = minari.create_dataset_from_buffers(
                dataset_id,
                buffers,
                env=env,
                algorithm_name=demo.name,
                code_permalink=f"crowdnav_env {__version__}"
                + (f" (git {commit})" if commit else ""),
                description=(
                    f"{len(buffers)} episodes of the {demo.name!r} demonstrator on the "
                    f"{scenario!r} scenario family with {n_humans} people, training scenario seeds "
                    f"{seed_start}..{seed_start + episodes - 1}, generated by "
                    "crowdnav_env.datasets.generate_demonstrations."
                ),
                requirements=[f"crowdnav-seqgail=={__version__}"],
                data_format="hdf5",
                jpeg_encoding=False,
            )
            dataset.storage.update_episode_metadata(
                [
                    {"scenario": r["scenario"], "metrics": json.dumps(_jsonable(r["metrics"]))}
                    for r in records
                ]
            )
            arguments = {
                "scenario": scenario,
                "episodes": episodes,
                "workers": workers,
                "out": str(out) if out is not None else None,
                "dataset_id": dataset_id,
                "policy": policy,
                "n_humans": n_humans,
                "env_options": env_options,
                "seed_start": seed_start,
                "policy_kwargs": policy_kwargs,
                "overwrite": overwrite,
                "chunk_size": chunk_size,
            }
            dataset.storage.update_metadata(
                {
                    "crowdnav": _jsonable(
                        {
                            "format_version": FORMAT_VERSION,
                            "scenario": scenario,
                            "n_humans": n_humans,
                            "env_id": env_id,
                            "env_kwargs": env_kwargs,
                            "env_config": dataclasses.asdict(unwrapped.config),
                            "horizon": unwrapped.horizon,
                            "demonstrator": {
                                "name": demo.name,
                                "registered_as": policy,
                                "factory": _factory_name(factory),
                                "kwargs": policy_kwargs,
                                "metadata": demo.metadata,
                            },
                            "seed_split": "train",
                            "seeds": {"start": seed_start, "stop": seed_start + episodes},
                            "crowdnav_version": __version__,
                            "git_commit": commit,
                            "command": command,
                            "arguments": arguments,
                            "config_hash": config_hash,
                            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(),
                            "play_seconds": play_seconds,
                            "collision_codes": {
                                str(code): name for name, code in COLLISION_CODES.items()
                            },
                            "plan_storage": (
                                "infos/plan_path (T+1, L, 2) NaN-padded to the episode's longest "
                                "plan, infos/plan_length (T+1,); plan t was made at observation t "
                                "(none at t = T); crowdnav_env.datasets.episode_plans unpads"
                            ),
                        }
                    )
                }
            )
        env.close()
        built = build / dataset_id
        compress_hdf5(built / "data" / "main_data.hdf5")
        _open_dataset(built / "data", dataset_id)  # never move a bad dataset

        final.parent.mkdir(parents=True, exist_ok=True)
        trash = None
        if final.exists():  # overwrite=True (checked above)
            trash = work / f"trash-{os.getpid()}"
            os.replace(final, trash)
        os.replace(built, final)
        _write_namespace_files(root, dataset_id)
        shutil.rmtree(work, ignore_errors=True)
        return final


def compress_hdf5(path: Path, level: int = 4) -> None:
    """Rewrite an hdf5 file with gzip + shuffle on every array of more than 64 values (about
    2.4x smaller for CrowdNav demonstrations; h5py and Minari read it transparently). The
    rewrite goes to a temporary file that replaces the original only when complete."""
    import h5py

    tmp = path.with_suffix(".compressing")

    def copy(src: Any, dst: Any) -> None:
        for key, value in src.attrs.items():
            dst.attrs[key] = value
        for name, obj in src.items():
            if isinstance(obj, h5py.Group):
                copy(obj, dst.create_group(name))
                continue
            opts = {"compression": "gzip", "compression_opts": level, "shuffle": True}
            d = dst.create_dataset(name, data=obj[()], **(opts if obj.size > 64 else {}))
            for key, value in obj.attrs.items():
                d.attrs[key] = value

    with h5py.File(path, "r") as src, h5py.File(tmp, "w") as dst:
        copy(src, dst)
    os.replace(tmp, path)


@contextlib.contextmanager
def _work_lock(work: Path) -> Iterator[None]:
    """Refuse two generations of one id at once (a ``<work>.lock`` file holding the pid)."""
    lock = work.with_name(work.name + ".lock")
    lock.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or 0)
                os.kill(pid, 0)
            except (OSError, ValueError, OverflowError):  # stale: its process is gone
                lock.unlink(missing_ok=True)
                continue
            raise RuntimeError(
                f"another generation (pid {pid}) is writing {work.name!r}; wait for it, or "
                f"delete {lock} if that process is not generating"
            ) from None
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
        break
    else:
        raise RuntimeError(f"could not lock {lock}")
    try:
        yield
    finally:
        lock.unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            lock.parent.rmdir()  # only when empty


def _write_namespace_files(root: Path, dataset_id: str) -> None:
    """Minari's (empty) namespace metadata files for every level of ``dataset_id``."""
    from minari.namespace import NAMESPACE_METADATA_FILENAME

    parts = dataset_id.split("/")[:-1]
    for i in range(1, len(parts) + 1):
        meta = root.joinpath(*parts[:i]) / NAMESPACE_METADATA_FILENAME
        if not meta.exists():
            meta.write_text("{}")


# -------------------------------------------------------------------------- loading
def _describe(space: gym.Space) -> str:
    if isinstance(space, gym.spaces.Box):
        return f"Box(shape={space.shape}, dtype={space.dtype})"
    if isinstance(space, gym.spaces.Dict):
        return "Dict(" + ", ".join(f"{k}: {_describe(s)}" for k, s in space.spaces.items()) + ")"
    return repr(space)


def _ids_under(root: Path) -> list[str]:
    """Dataset ids (folders holding ``data/``) under a datasets root, hidden folders skipped."""
    found: list[str] = []
    if not root.is_dir():
        return found

    def walk(d: Path, prefix: str) -> None:
        for child in sorted(d.iterdir()):
            if not child.is_dir() or child.name.startswith("."):
                continue
            name = f"{prefix}{child.name}"
            if (child / "data").is_dir():
                found.append(name)
            else:
                walk(child, name + "/")

    walk(root, "")
    return found


def _open_dataset(data_path: Path, label: str, verify: str = "quick") -> Any:
    """A ``MinariDataset`` of ``data_path``, ``ValueError`` when corrupt or incomplete.

    ``verify``: ``"none"``, ``"quick"`` (the hdf5 file opens, holds every episode, and its
    first and last episodes decode with the declared shapes) or ``"full"`` (every episode).
    """
    import h5py
    from minari import MinariDataset

    if verify not in ("none", "quick", "full"):
        raise ValueError(f"verify must be 'none', 'quick' or 'full', got {verify!r}")
    where = f"demonstration dataset {label!r} at {data_path}"
    try:
        dataset = MinariDataset(data_path)
    except Exception as e:
        raise ValueError(f"{where} is unreadable (corrupt or incomplete metadata): {e}") from e
    if verify == "none":
        return dataset
    try:
        n = dataset.total_episodes
        with h5py.File(data_path / "main_data.hdf5", "r") as f:
            stored = sum(1 for k in f if k.startswith("episode_"))
        if stored != n:
            raise ValueError(f"the hdf5 file holds {stored} episodes, the metadata says {n}")
        indices = range(n) if verify == "full" else sorted({0, n - 1} if n else set())
        obs_space = dataset.observation_space
        for ep in dataset.iterate_episodes(list(indices)):
            steps = len(ep.actions)
            for name, arr in (("rewards", ep.rewards), ("terminations", ep.terminations)):
                if len(arr) != steps:
                    raise ValueError(f"episode {ep.id}: {len(arr)} {name} for {steps} actions")
            if isinstance(obs_space, gym.spaces.Box):
                obs = np.asarray(ep.observations)
                if obs.shape != (steps + 1, *obs_space.shape) or obs.dtype != obs_space.dtype:
                    raise ValueError(
                        f"episode {ep.id}: observations {obs.shape} {obs.dtype}, expected "
                        f"{(steps + 1, *obs_space.shape)} {obs_space.dtype}"
                    )
    except Exception as e:
        raise ValueError(f"{where} is corrupt or unreadable: {type(e).__name__}: {e}") from e
    return dataset


def _resolve_path(path: Path) -> Path:
    """The Minari ``data`` folder of a dataset folder, a data folder, or a file in it."""
    if path.is_file():
        path = path.parent
    if (path / "data").is_dir():
        return path / "data"
    if (path / "metadata.json").exists() or (path / "main_data.hdf5").exists():
        return path
    raise FileNotFoundError(
        f"no Minari dataset at {path}: expected a dataset folder holding data/metadata.json "
        "and data/main_data.hdf5"
    )


def load_demonstrations(
    id_or_path: str | os.PathLike, env: gym.Env | None = None, verify: str = "quick"
) -> Any:
    """The demonstration dataset (a ``minari.MinariDataset``) of an id or a folder.

    An id (``"crowdnav/room/rrtstar-v0"``) is looked up under the repository's ``demos/``
    first, then under Minari's datasets path (``MINARI_DATASETS_PATH``); an existing path
    (a ``Path``, or a string naming an existing file or folder) is opened directly: the
    dataset folder, its ``data/`` folder, or a file in it.

    :param env: when given, its observation and action spaces must equal the dataset's.
    :param verify: ``"quick"`` (default: the hdf5 file opens and its first and last
        episodes decode), ``"full"`` (every episode), or ``"none"``.
    :raises FileNotFoundError: no such dataset (the message lists where it looked and the
        ids found there).
    :raises ValueError: the dataset is corrupt or unreadable, or its spaces differ from env's.
    """
    if isinstance(id_or_path, os.PathLike) or (
        isinstance(id_or_path, str) and os.path.exists(id_or_path)
    ):
        data_path = _resolve_path(Path(id_or_path).resolve())
        label = str(id_or_path)
    elif isinstance(id_or_path, str):
        label = id_or_path
        data_path = None
        roots = search_roots()
        for root in roots:
            if (root / id_or_path / "data").is_dir():
                data_path = root / id_or_path / "data"
                break
        if data_path is None:
            lines = []
            for root in roots:
                ids = _ids_under(root)
                lines.append(f"  {root}: {', '.join(ids) if ids else '(no datasets)'}")
            try:
                _validate_id(id_or_path)
                hint = ""
            except ValueError as e:
                hint = f" ({e}; or, as a path, it does not exist)"
            raise FileNotFoundError(
                f"no demonstration dataset {id_or_path!r}{hint}. Looked in (ids found):\n"
                + "\n".join(lines)
                + "\nGenerate one with `crowdnav demos generate` or pass a dataset folder."
            )
    else:
        raise TypeError(f"id_or_path must be a dataset id or a path, got {id_or_path!r}")

    dataset = _open_dataset(data_path, label, verify=verify)
    if env is not None:
        for what in ("observation", "action"):
            ours, theirs = getattr(dataset, f"{what}_space"), getattr(env, f"{what}_space")
            if ours != theirs:
                raise ValueError(
                    f"demonstration dataset {label!r} does not match the env: its {what} space "
                    f"is {_describe(ours)}, the env's is {_describe(theirs)}"
                    + (
                        " (same shape, different bounds)"
                        if _describe(ours) == _describe(theirs)
                        else ""
                    )
                    + "; make the env with the dataset's options "
                    "(dataset.recover_environment() or dataset_info(dataset)['env_kwargs'])"
                )
    return dataset


def list_demonstrations(extra_roots: list[str | os.PathLike] = ()) -> dict[str, dict[str, Any]]:
    """Datasets found under ``demos/``, Minari's path and ``extra_roots``: id -> summary
    (``path``, ``episodes``, ``steps``, ``algorithm``; ``error`` when unreadable). An id
    found in several roots is listed once, from the first (the one loading picks)."""
    out: dict[str, dict[str, Any]] = {}
    for root in [*search_roots(), *(Path(r).resolve() for r in extra_roots)]:
        for dataset_id in _ids_under(root):
            if dataset_id in out:
                continue
            data = root / dataset_id / "data"
            entry: dict[str, Any] = {"path": str(root / dataset_id), "root": str(root)}
            try:
                meta = json.loads((data / "metadata.json").read_text())
                entry.update(
                    episodes=int(meta["total_episodes"]),
                    steps=int(meta["total_steps"]),
                    algorithm=meta.get("algorithm_name"),
                )
            except Exception as e:
                entry.update(episodes=None, steps=None, algorithm=None, error=str(e))
            out[dataset_id] = entry
    return out


# ------------------------------------------------------------------ reading episodes
def episode_plans(episode: Any) -> list[np.ndarray]:
    """The expert's plans of an episode (``EpisodeData``), unpadded: ``T + 1`` arrays
    (n_t, 2); plan ``t`` was made at observation ``t`` (the last one is empty)."""
    infos = episode.infos
    paths, lengths = infos["plan_path"], infos["plan_length"]
    return [np.asarray(paths[t, : int(n)]) for t, n in enumerate(lengths)]


def episode_seed(episode: Any) -> int:
    """The scenario seed of an episode (``EpisodeData``)."""
    return int(episode.infos["scenario_seed"][0])


def dataset_info(dataset: Any) -> dict[str, Any]:
    """The ``crowdnav`` metadata of a dataset (demonstrator, env config, seeds, version...)."""
    return dict(dataset.storage.metadata.get("crowdnav", {}))
