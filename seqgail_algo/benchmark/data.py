"""The demonstrations the benchmark's learners train on: the shipped datasets, or larger ones
the benchmark generates itself into a cache (``Budget.demo_episodes``).

A cached dataset is ``<cache>/crowdnav/<family>/rrtstar-n<N>-v0``: the set's shipped world
(its env id and options), training seeds 0..N-1, the same expert. It is made by
:func:`crowdnav_env.datasets.generate_demonstrations` (resumable chunks, lock, atomic move into
place), reused by later runs and never shipped. The cache is ``$CROWDNAV_DEMO_CACHE``, else
``~/.cache/crowdnav-seqgail/demos``.

A set without shipped demonstrations (``highway``) always trains on a cached dataset:
``<env name>/<expert>-n<N>-v0`` of :data:`GENERATED_EPISODES` episodes unless the budget
names another number.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from seqgail_algo.benchmark.budget import Budget
from seqgail_algo.benchmark.sets import TestSet

#: The environment variable naming the cache folder.
CACHE_VARIABLE = "CROWDNAV_DEMO_CACHE"
#: Demonstrations generated for a set that ships none, when the budget names no number.
GENERATED_EPISODES = 200


def demo_episodes(tset: TestSet, budget: Budget) -> int | None:
    """How many demonstrations the set's learners train on: the budget's number (None: the
    shipped 200 of a CrowdNav set; :data:`GENERATED_EPISODES` generated for another set)."""
    if budget.demo_episodes is None and not tset.crowdnav:
        return GENERATED_EPISODES
    return budget.demo_episodes


def demo_cache() -> Path:
    """The folder cached benchmark datasets live in."""
    env = os.environ.get(CACHE_VARIABLE)
    return Path(env) if env else Path.home() / ".cache" / "crowdnav-seqgail" / "demos"


def cached_id(tset: TestSet, episodes: int) -> str:
    """The id of the set's cached dataset of ``episodes`` demonstrations."""
    namespace, name = tset.demos.rsplit("/", 1)
    return f"{namespace}/{name.rsplit('-v', 1)[0]}-n{episodes}-v0"


def training_demos(tset: TestSet, budget: Budget) -> str:
    """What the set's learners train on: the shipped id, or the cached dataset's folder
    (``ValueError`` when it was not generated: :func:`ensure_demos` first)."""
    n = demo_episodes(tset, budget)
    if n is None:
        return tset.demos
    path = demo_cache() / cached_id(tset, n)
    if not (path / "data").is_dir():
        raise ValueError(
            f"no cached dataset of {n} demonstrations for set {tset.name} "
            f"at {path}: run the benchmark (it generates it) or `crowdnav demos generate`"
        )
    return str(path)


def ensure_demos(
    tset: TestSet,
    budget: Budget,
    workers: int | None = 1,
    progress: bool = True,
    backend: str = "local",
    address: str | None = None,
) -> str | None:
    """Generate (or resume, or reuse) the set's cached dataset when the budget asks for one
    (``backend``, ``address``, ``workers``: as :func:`generate_demonstrations` takes them);
    its folder, or None for the shipped demonstrations."""
    n = demo_episodes(tset, budget)
    if n is None:
        return None
    from crowdnav_env.datasets import dataset_info, generate_demonstrations, load_demonstrations

    target = demo_cache() / cached_id(tset, n)
    if (target / "data").is_dir():
        return str(target)
    world: dict[str, Any]
    if not tset.crowdnav:  # nothing shipped: the set's env and expert
        world = {"env_id": tset.env_id, "policy": tset.expert}
    else:  # the shipped dataset's world, more episodes
        info = dataset_info(load_demonstrations(tset.demos, verify="none"))
        options = dict(info["env_kwargs"])
        world = {
            "scenario": options.pop("scenario", "room"),
            "n_humans": int(options.pop("n_humans", 5)),
            "env_options": options,
        }
    generate_demonstrations(
        episodes=n,
        workers=workers,
        out=demo_cache(),
        dataset_id=cached_id(tset, n),
        progress=progress,
        backend=backend,
        address=address,
        **world,
    )
    return str(target)
