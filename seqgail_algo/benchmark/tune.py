"""Hyperparameter sweeps on Ray Tune: ``crowdnav tune seqgail --demos ID ...``.

The BC-LSTM pre-training is trained once (the budget's SeqGAIL pre-training settings, the
training seed); every trial continues it with its sampled SeqGAIL settings for the budget's
``seqgail_timesteps``, in ``iterations`` equal parts (each of whole adversarial rounds, the
last round kept: no ``val_selection`` inside a trial). After each part the trial plays the first
``episodes`` scenarios of the **validation** split (never the test seeds) and reports their
mean distance metric to the RRT* expert's paths there (m, lower is better); ASHA stops the
trials that trail at each rung. The best trial's keys are written to ``best.json`` as a budget
that ``crowdnav train --budget-file`` and ``crowdnav benchmark --budget-file`` take.

A search space is a JSON object mapping SeqGAIL settings (budget keys ``seqgail.NAME``, the
names of :class:`~seqgail_algo.seqgail.config.SeqGAILConfig`) to one distribution each:
``{"loguniform": [lo, hi]}``, ``{"uniform": [lo, hi]}``, ``{"randint": [lo, hi]}`` (hi
excluded) or ``{"choice": [v, ...]}``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from crowdnav_env.splits import SPLITS
from crowdnav_parallel.ray_backend import (
    check_reachable,
    cluster_cpus,
    import_ray,
    one_torch_thread,
    ray_session,
)
from seqgail_algo.benchmark.budget import LEARNER_CONFIGS, Budget

#: What a sweep can tune, per method.
TUNABLE: dict[str, tuple[str, ...]] = {
    "seqgail": (
        "seqgail.pg_learning_rate",
        "seqgail.d_learning_rate",
        "seqgail.lambda_",
        "seqgail.n_rollouts",
        "seqgail.batch_size",
    ),
}
DISTRIBUTIONS = ("loguniform", "uniform", "randint", "choice")
#: The metric reported and minimised: the mean distance metric on the validation scenarios.
METRIC = "val_distance_metric"


def read_search_space(path: str | Path, method: str) -> dict[str, dict[str, list]]:
    """The search space in the JSON file ``path``, validated (``ValueError``)."""
    if method not in TUNABLE:
        raise ValueError(f"crowdnav tune supports {sorted(TUNABLE)}, got {method!r}")
    try:
        space = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"cannot read the search space {path}: {e}") from None
    if not isinstance(space, dict) or not space:
        raise ValueError(f"the search space {path} must be a non-empty JSON object")
    for key, dist in space.items():
        if key not in TUNABLE[method]:
            raise ValueError(f"{method} cannot tune {key!r}; tunable: {list(TUNABLE[method])}")
        if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
            raise ValueError(
                f'{key}: give one distribution, e.g. {{"loguniform": [1e-5, 1e-3]}}; '
                f"valid: {list(DISTRIBUTIONS)}, got {dist!r}"
            )
        ((kind, args),) = dist.items()
        if not isinstance(args, list) or not args:
            raise ValueError(f"{key}: {kind} takes a list, got {args!r}")
        if kind != "choice" and (len(args) != 2 or not args[0] < args[1]):
            raise ValueError(f"{key}: {kind} takes [low, high] with low < high, got {args}")
        if kind == "loguniform" and args[0] <= 0:
            raise ValueError(f"{key}: loguniform needs low > 0, got {args}")
        ends = args if kind != "randint" else [args[0], args[1] - 1]  # randint: high excluded
        for value in ends:
            Budget().replace(**{key: value})  # the budget's own check of the value
    return space


def _param_space(space: Mapping[str, Mapping[str, list]]) -> dict[str, Any]:
    from ray import tune

    make = {
        "loguniform": lambda a: tune.loguniform(*a),
        "uniform": lambda a: tune.uniform(*a),
        "randint": lambda a: tune.randint(*a),
        "choice": lambda a: tune.choice(a),
    }
    return {k: make[kind](args) for k, d in space.items() for kind, args in d.items()}


def _as_budget_value(key: str, value: Any) -> Any:
    """A sampled value as the budget holds it (ints stay ints, floats plain floats)."""
    learner, _, name = key.partition(".")
    default = LEARNER_CONFIGS[learner]().get(name) if name else getattr(Budget(), key)
    if isinstance(default, int) and not isinstance(default, bool):
        return int(value)
    return float(value) if isinstance(value, float) or hasattr(value, "item") else value


@dataclass(frozen=True)
class SweepSetup:
    """What every trial shares (sent once to the cluster)."""

    demos: str
    env_id: str
    env_kwargs: dict[str, Any]
    budget: Budget
    seed: int
    pretrained: str
    iterations: int
    val_seeds: tuple[int, ...]
    expert_runs: Any


def _trial(config: dict[str, Any], setup: SweepSetup) -> None:
    """One Ray Tune trial: SeqGAIL from the shared pre-training with ``config``'s budget keys,
    scored on the validation scenarios after each of ``setup.iterations`` parts."""
    import gymnasium as gym
    from ray import tune

    from crowdnav_env.evaluation import compare, play, summarize_comparison
    from seqgail_algo.seqgail.seqgail import SeqGAIL

    one_torch_thread()
    budget = setup.budget.replace(**{k: _as_budget_value(k, v) for k, v in config.items()})
    env = gym.make(setup.env_id, **setup.env_kwargs)
    model = SeqGAIL.load(setup.pretrained, env=env, demonstrations=setup.demos, device="cpu")
    # The validation scenarios score each part's last round: SeqGAIL's own choice of a round
    # on held-out demonstrations (val_selection) would hand back the part's starting point
    # whenever no round beat it there, and the configurations would all score alike.
    given = budget.learner_settings("seqgail")
    model.configure(
        **{k: v for k, v in given.items() if k in SeqGAIL.CONFIGURABLE}, val_selection=False
    )
    part = max(1, budget.seqgail_timesteps // setup.iterations)
    for i in range(1, setup.iterations + 1):
        started = time.perf_counter()
        model.learn(part, reset_num_timesteps=False)
        runs = play(env, model, list(setup.val_seeds))
        scores = summarize_comparison(compare(runs, setup.expert_runs))
        tune.report(
            {
                METRIC: float(scores["mean_distance_metric"]),
                "val_success_rate": float(scores["success_rate"]),
                "env_steps": int(model.num_timesteps),
                "part_s": time.perf_counter() - started,
                "iteration": i,
            }
        )


def run_sweep(
    method: str,
    demos: str,
    space: Mapping[str, Mapping[str, list]],
    num_samples: int,
    out: Path,
    budget: Budget,
    iterations: int = 4,
    episodes: int = 10,
    seed: int = 0,
    workers: int | None = None,
    address: str | None = None,
    command: str = "",
) -> dict[str, Any]:
    """Run the sweep and write ``out/best.json``; its content.

    :param workers: trials at once, one CPU each (None: one per CPU); the CPUs of the local
        Ray instance started when ``address`` is None.
    """
    check_sweep(num_samples, iterations, episodes, budget)
    import_ray()  # fail before the pre-training: a missing ray, an unreachable cluster
    if address is not None:
        check_reachable(address)
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    one_torch_thread()
    t0 = time.perf_counter()
    setup = _prepare_sweep(demos, out, budget, iterations, episodes, seed)
    prepared_s = time.perf_counter() - t0
    grid, sweep_s = _fit(setup, space, num_samples, out, workers, address)
    trials = _trial_rows(grid)
    best = _best_trial(trials, iterations)
    val_seeds = setup.val_seeds
    result = {
        "method": method,
        "demos": demos,
        "budget": {**best["config"]},
        "metric": f"{METRIC}: mean distance metric (m) to the RRT* expert on validation "
        f"scenario seeds {val_seeds[0]}..{val_seeds[-1]}, after the last part",
        "best_score": best["scores"][-1],
        "base_budget": budget.to_dict(),
        "iterations": iterations,
        "trials": trials,
        "seconds": {"pretraining_and_expert": prepared_s, "sweep": sweep_s},
        "command": command,
    }
    (out / "best.json").write_text(json.dumps(result, indent=1))
    return result


def check_sweep(num_samples: int, iterations: int, episodes: int, budget: Budget) -> None:
    """``ValueError`` for a sweep's bad counts."""
    for name, value in (
        ("num_samples", num_samples),
        ("iterations", iterations),
        ("episodes", episodes),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be an int >= 1, got {value!r}")
    if budget.seqgail_timesteps < iterations:
        raise ValueError(
            f"seqgail_timesteps ({budget.seqgail_timesteps}) must be >= iterations ({iterations})"
        )


def _prepare_sweep(
    demos: str, out: Path, budget: Budget, iterations: int, episodes: int, seed: int
) -> SweepSetup:
    """What every trial shares: the BC-LSTM pre-training (trained here, under
    ``out/pretrained``) and the expert's runs on the first ``episodes`` validation seeds."""
    import gymnasium as gym

    from crowdnav_env.evaluation import play
    from crowdnav_env.planning import RRTStarExpert
    from seqgail_algo.benchmark.methods import TRAINERS, TrainContext, learner_world, train_model

    env_id, env_kwargs = learner_world(demos, None, budget)
    pretrained = out / "pretrained" / "model.zip"
    ctx = TrainContext(env_id, env_kwargs, demos, seed, budget, log_dir=pretrained.parent)
    train_model(TRAINERS["bc-lstm"], ctx, pretrained)
    val = SPLITS["validation"]
    val_seeds = tuple(range(val.start, val.start + episodes))
    env = gym.make(env_id, **env_kwargs)
    expert_runs = play(env, RRTStarExpert(env), list(val_seeds))
    return SweepSetup(
        demos, env_id, env_kwargs, budget, seed, str(pretrained), iterations, val_seeds, expert_runs
    )


def _fit(
    setup: SweepSetup,
    space: Mapping[str, Mapping[str, list]],
    num_samples: int,
    out: Path,
    workers: int | None,
    address: str | None,
) -> tuple[Any, float]:
    """The Ray Tune sweep's result grid (ASHA over ``setup.iterations`` parts, at most
    ``workers`` trials at once, its state under ``out/ray``) and its seconds."""
    with ray_session(address, num_cpus=workers if address is None else None) as ray:
        from ray import tune
        from ray.tune.schedulers import ASHAScheduler

        limit = workers or cluster_cpus(ray)
        trainable = tune.with_resources(tune.with_parameters(_trial, setup=setup), {"cpu": 1})
        iterations = setup.iterations
        tuner = tune.Tuner(
            trainable,
            param_space=_param_space(space),
            tune_config=tune.TuneConfig(
                metric=METRIC,
                mode="min",
                num_samples=num_samples,
                max_concurrent_trials=limit,
                scheduler=ASHAScheduler(max_t=iterations, grace_period=1, reduction_factor=2),
            ),
            run_config=tune.RunConfig(name="sweep", storage_path=str(out / "ray"), verbose=0),
        )
        t1 = time.perf_counter()
        grid = tuner.fit()
        return grid, time.perf_counter() - t1


def _trial_rows(grid: Any) -> list[dict[str, Any]]:
    """Each trial's sampled budget keys, scores after each part, and error."""
    trials: list[dict[str, Any]] = []
    for r in (grid[i] for i in range(len(grid))):
        history = r.metrics_dataframe
        scores = [] if history is None or METRIC not in history else list(history[METRIC])
        trials.append(
            {
                "config": {k: _as_budget_value(k, v) for k, v in (r.config or {}).items()},
                "scores": [float(x) for x in scores],
                "iterations": len(scores),
                "error": None if r.error is None else str(r.error).splitlines()[0],
            }
        )
    return trials


def _best_trial(trials: list[dict[str, Any]], iterations: int) -> dict[str, Any]:
    """The best trial that trained for the whole budget (ASHA stopped the others early), by
    its last score: the configuration as `crowdnav train` would train it."""
    complete = [t for t in trials if t["iterations"] == iterations] or [
        t for t in trials if t["scores"]
    ]
    if not complete:
        raise RuntimeError(f"no trial of the sweep reported a score: {trials}")
    return min(complete, key=lambda t: t["scores"][-1])


def budget_items_from_file(path: str | Path) -> list[str]:
    """``KEY=VALUE`` items of a ``best.json`` (its ``"budget"`` object), for ``--budget``."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"cannot read the budget file {path}: {e}") from None
    budget = data.get("budget") if isinstance(data, dict) else None
    if not isinstance(budget, dict):
        raise ValueError(f'{path} holds no "budget" object (write one with crowdnav tune)')
    return [f"{k}={v}" for k, v in budget.items()]
