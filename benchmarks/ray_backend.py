"""The Ray backend against the local process pool: ``demos generate`` throughput and overheads.

One run, the configurations interleaved (repeat r plays local 1, ray 1, local 2, ray 2 in
turn) so that a load that comes and goes on shared cores hits each alike; the medians:

- episodes/s of ``generate_demonstrations`` (RRT* expert, writing the dataset included) with
  the local backend at 1 and 2 worker processes, and the Ray backend at 1 and 2 tasks at once,
  both as a command runs it (starting its own local Ray instance of W CPUs) and on a running
  instance (the driver connected, its 2 workers warm: the steady state on a cluster);
- Ray's start-up overhead per command (``ray.init`` of a local instance plus its shutdown);
- the per-task overhead: the round trip of an empty task, one at a time and 200 in flight;
- the seconds per episode of each scenario family of the benchmark (one local worker), for
  the estimate of a large run on a cluster (``--families``).

On the project's machines Ray runs only in a loopback-only network namespace:

    scripts/loopback python benchmarks/ray_backend.py [--episodes 100] [--repeats 3]
        [--scenario room] [--families 20]
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import crowdnav_env  # noqa: F401  (registers the ids)
from crowdnav_env.datasets import generate_demonstrations
from crowdnav_parallel.ray_backend import loopback_problem, ray_session

#: The benchmark's test sets' training worlds: (scenario, people).
FAMILIES = {
    "open crossing": ("circle_crossing", 5),
    "cluttered room": ("room", 5),
    "dense crowd": ("circle_crossing", 20),
    "corridor": ("corridor", 10),
}


def _refuse_outside_loopback() -> None:
    problem = loopback_problem()
    if problem:
        sys.exit(problem)


def _generate(out: Path, tag: str, episodes: int, scenario: str, **kwargs: Any) -> float:
    """Seconds of one generation into a fresh id under ``out``."""
    started = time.perf_counter()
    generate_demonstrations(
        scenario=scenario,
        episodes=episodes,
        out=out,
        dataset_id=f"bench/{tag}/run-v0",
        progress=False,
        overwrite=True,
        **kwargs,
    )
    return time.perf_counter() - started


def _timed(fn: Callable[[], object]) -> float:
    started = time.perf_counter()
    fn()
    return time.perf_counter() - started


def throughput(episodes: int, repeats: int, scenario: str, out: Path) -> dict[str, list[float]]:
    """Seconds per generation of each configuration, ``repeats`` interleaved runs each."""
    runs: dict[str, list[float]] = {}
    configs: list[tuple[str, Callable[[], float]]] = []
    for w in (1, 2):
        local = functools.partial(_generate, out, f"l{w}", episodes, scenario, workers=w)
        on_ray = functools.partial(
            _generate, out, f"r{w}", episodes, scenario, workers=w, backend="ray"
        )
        configs += [(f"local, {w} worker(s)", local), (f"ray, {w} task(s), own instance", on_ray)]
    _generate(out, "warm", 2, scenario)  # numba's cache, the expert's weights
    for r in range(repeats):
        for name, fn in configs:
            runs.setdefault(name, []).append(fn())
            print(f"  repeat {r}: {name}: {runs[name][-1]:.2f} s", flush=True)
        with ray_session(num_cpus=2):  # a running instance: the driver connected already
            _generate(out, "cwarm", 4, scenario, workers=2, chunk_size=1, backend="ray")
            for w in (1, 2):
                name = f"ray, {w} task(s), running instance"
                runs.setdefault(name, []).append(
                    _generate(out, f"c{w}", episodes, scenario, workers=w, backend="ray")
                )
                print(f"  repeat {r}: {name}: {runs[name][-1]:.2f} s", flush=True)
    return runs


def overheads(repeats: int) -> dict[str, float]:
    """Ray's start-up per command and per-task round trips, seconds (medians)."""
    import ray

    starts, stops = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        t1 = time.perf_counter()
        ray.shutdown()
        starts.append(t1 - t0)
        stops.append(time.perf_counter() - t1)
    with ray_session(num_cpus=2):
        noop = ray.remote(num_cpus=1)(_noop)
        ray.get([noop.remote() for _ in range(4)])  # workers started
        one = [_timed(lambda: ray.get(noop.remote())) for _ in range(200)]
        batch = [_timed(lambda: ray.get([noop.remote() for _ in range(200)])) for _ in range(5)]
    return {
        "init": statistics.median(starts),
        "shutdown": statistics.median(stops),
        "task_round_trip": statistics.median(one),
        "task_in_flight": statistics.median(batch) / 200,
    }


def _noop() -> None:
    return None


def family_rates(episodes: int, out: Path) -> dict[str, float]:
    """Seconds per RRT* episode of each family on one local worker (writing included)."""
    rates = {}
    for name, (scenario, humans) in FAMILIES.items():
        s = _generate(out, f"f-{scenario}-{humans}", episodes, scenario, n_humans=humans)
        rates[name] = s / episodes
        print(f"  {name}: {rates[name]:.3f} s/episode", flush=True)
    return rates


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--scenario", default="room")
    p.add_argument("--families", type=int, default=20, help="episodes per family (0: skip)")
    args = p.parse_args()
    _refuse_outside_loopback()
    print(
        f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"load average {os.getloadavg()[0]:.2f}, {time.strftime('%Y-%m-%d %H:%M')}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        print(f"demos generate, {args.scenario}, {args.episodes} episodes, RRT*:")
        runs = throughput(args.episodes, args.repeats, args.scenario, out)
        med = {k: statistics.median(v) for k, v in runs.items()}
        print("\n| configuration | median s | episodes/s | runs (s) |\n|---|---:|---:|---|")
        for k, v in runs.items():
            rate = args.episodes / med[k]
            print(f"| {k} | {med[k]:.2f} | {rate:.2f} | {', '.join(f'{x:.2f}' for x in v)} |")
        rate = {k: args.episodes / v for k, v in med.items()}
        local1, local2 = rate["local, 1 worker(s)"], rate["local, 2 worker(s)"]
        for kind in ("own instance", "running instance"):
            r1, r2 = rate[f"ray, 1 task(s), {kind}"], rate[f"ray, 2 task(s), {kind}"]
            print(
                f"ray ({kind}) / local: {r1 / local1:.2f}x at 1 worker, {r2 / local2:.2f}x at 2; "
                f"ray 2 / 1 workers: {r2 / r1:.2f}x"
            )
        print(f"local 2 / 1 workers: {local2 / local1:.2f}x")
        o = overheads(args.repeats)
        print(
            f"\nray start-up per command: init {o['init']:.2f} s + shutdown {o['shutdown']:.2f} s"
            f"; per task: {o['task_round_trip'] * 1e3:.2f} ms round trip one at a time, "
            f"{o['task_in_flight'] * 1e3:.2f} ms each with 200 in flight"
        )
        if args.families:
            print(f"\nseconds per episode, one local worker, {args.families} episodes each:")
            family_rates(args.families, out)
        print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
