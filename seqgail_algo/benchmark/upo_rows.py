"""The UPO benchmark's rows: how each method makes a path from a scene's snapshot.

A row is a :class:`Row`: ``generate(env, scene)`` returns the (N, 2) path, ``env`` just reset
to the scene's image. Geometric rows (``straight``, the authors' ``fcn``) read the scene;
env-run rows (the RRT* expert, the learners, the label follower) act in ``env`` until the
episode ends and their path is the robot's. The learners are trained per fold
(:func:`train_fold`) on the training side's label demonstrations only.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.cost_weights import DEFAULT_WEIGHTS
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.episodes import play_policy
from crowdnav_env.features import FeatureParams
from crowdnav_env.planning.irl import PathDemonstration, fit_weights
from seqgail_algo.benchmark.budget import Budget
from seqgail_algo.benchmark.upo import (
    LABEL_DATASETS,
    Scene,
    UpoFold,
    make_upo_env,
    pool_index,
    reset_to,
)

Generate = Callable[[gym.Env, Scene], np.ndarray]
#: The authors' FCN's row (its network per fold: :attr:`UpoFold.network`).
FCN_ROW = "FCN (authors)"
#: Our FCN's row (trained per fold and training seed: :func:`scan_fcn_row`).
OUR_FCN_ROW = "FCN (ours, trained on the fold)"
#: Env options for the learners (``crowdnav upo-benchmark --candidate-slots``): the flat
#: observation plus, at each candidate point, the free-path distance to the goal and the
#: predicted gap to the people (``cost_to_go`` and ``predicted_gaps``, the expert's cost
#: terms). Not the default: on upo-human's test folds ``+plan`` was no closer with them
#: (docs/upo.md, "The learners' observation").
CANDIDATE_SLOTS: Mapping[str, Any] = {"cost_to_go": True, "predicted_gaps": True}


@dataclass(frozen=True)
class Row:
    """A method of the UPO benchmark: its name, its path generator and the options of the
    env it acts in (:func:`~seqgail_algo.benchmark.upo.make_upo_env`'s ``kwargs``; empty:
    the env the label datasets were recorded in)."""

    name: str
    generate: Generate
    learned: bool = False
    env_options: tuple[tuple[str, Any], ...] = ()


def straight(env: gym.Env, scene: Scene) -> np.ndarray:
    """The straight segment from the robot to the goal."""
    return np.array([[0.0, 0.0], scene.goal])


def fcn_row(network: str) -> Row:
    """The authors' FCN ``network`` with their weights: the cheapest path through its heat
    map (:func:`seqgail_algo.fcn.upo.fcn_path`), fed the encoding it was trained on."""
    from crowdnav_env.scenarios import upo, upo_labels
    from seqgail_algo.fcn import upo as fcn_upo

    net = fcn_upo.load_upo_fcn(network)
    encoding = fcn_upo.TRAINED_ENCODING[network]

    def generate(env: gym.Env, scene: Scene) -> np.ndarray:
        scan = upo.read_image(upo_labels.image_path(*scene.image))
        return fcn_upo.fcn_path(net, scan, encoding)

    return Row(FCN_ROW, generate)


def fcn_rrtstar_row(network: str, fcn_bias: float = 0.5, seed: int = 0) -> Row:
    """FCN-RRT* with the authors' network ``network`` (:class:`seqgail_algo.fcn.upo.
    UpoFCNRRTStar`): the RRT* expert (default weights, seed ``seed`` as the RRT* row's) with
    a share ``fcn_bias`` of its samples from the network's heat map of the scene."""
    from crowdnav_env.scenarios import upo, upo_labels
    from seqgail_algo.fcn import upo as fcn_upo

    net = fcn_upo.load_upo_fcn(network)
    encoding = fcn_upo.TRAINED_ENCODING[network]

    def generate(env: gym.Env, scene: Scene) -> np.ndarray:
        scan = upo.read_image(upo_labels.image_path(*scene.image))
        heat = fcn_upo.predict(net, fcn_upo.encode_scan(scan, encoding)[None])[0]
        expert = fcn_upo.UpoFCNRRTStar(heat, env, fcn_bias=fcn_bias, seed=seed)
        return _episode_path(env, expert, _seed_of(env), on_reset=expert.reset)

    return Row("FCN-RRT* (authors)", generate)


def scan_fcn_row(
    fold: UpoFold, seed: int, out: Path, budget: Budget | None = None
) -> tuple[Row, float]:
    """Our FCN (:mod:`seqgail_algo.fcn.scan_fcn`) trained on the fold's training scans with
    training seed ``seed`` and the budget's ``scan_fcn`` settings, saved under ``out``: the
    cheapest path through its heat map, as the authors' FCN's row. Returns the row and the
    training seconds."""
    from crowdnav_env.scenarios import upo, upo_labels
    from seqgail_algo.fcn.scan_fcn import train_scan_fcn

    settings = {} if budget is None else budget.learner_settings("scan_fcn")
    t0 = time.perf_counter()
    net = train_scan_fcn(fold.train, seed=seed, **settings)
    seconds = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    net.save(out / "fcn-ours.pt")

    def generate(env: gym.Env, scene: Scene) -> np.ndarray:
        return net.path(upo.read_image(upo_labels.image_path(*scene.image)))

    return Row(OUR_FCN_ROW, generate, learned=True), seconds


def _episode_path(env: gym.Env, policy: Any, image_seed: int, on_reset: Any = None) -> np.ndarray:
    """Play ``policy`` from the scene (reset again to its seed) and return the robot's path."""
    play_policy(
        env, policy, seed=image_seed, options={"scenario_seed": image_seed}, on_reset=on_reset
    )
    return np.asarray(unwrapped_crowdnav(env).robot_path, dtype=np.float64)


def _seed_of(env: gym.Env) -> int:
    return int(unwrapped_crowdnav(env).scenario.seed)


def expert_row(
    name: str,
    weights: np.ndarray | None = None,
    seed: int = 0,
    params: FeatureParams | None = None,
) -> Row:
    """The RRT* expert (default weights, or ``weights``; the features' constants ``params``,
    None: the defaults), replanning on the snapshot as in the env, run to the end of the
    episode."""
    from crowdnav_env.planning.expert import RRTStarExpert

    def generate(env: gym.Env, scene: Scene) -> np.ndarray:
        w = DEFAULT_WEIGHTS if weights is None else weights
        expert = RRTStarExpert(env, weights=w, seed=seed, params=params)
        return _episode_path(env, expert, _seed_of(env), on_reset=expert.reset)

    return Row(name, generate)


class _LabelPolicy:
    """The ``upo-label`` demonstrator as a ``predict`` policy."""

    def __init__(self, env: gym.Env) -> None:
        from crowdnav_env.planning.label_follower import UpoLabelFollower

        self.env, self.follower = env, UpoLabelFollower()

    def predict(self, observation: Any, state: Any = None, **_: Any) -> tuple[int, Any]:
        return self.follower.act(self.env, observation), state


def label_row() -> Row:
    """The label followed on the action lattice (the demonstrations' own paths: what a
    learner that imitated them perfectly would score)."""

    def generate(env: gym.Env, scene: Scene) -> np.ndarray:
        policy = _LabelPolicy(env)
        return _episode_path(env, policy, _seed_of(env), on_reset=policy.follower.reset)

    return Row("label, followed on the lattice", generate)


def policy_row(
    name: str,
    model: Any,
    planner: dict[str, Any] | None = None,
    learned: bool = True,
    env_options: Mapping[str, Any] | None = None,
) -> Row:
    """A trained generator acting in the env of ``env_options`` (the options it was trained
    with; None: the plain env); with ``planner`` (its settings, ``{}``: the defaults) through
    :class:`seqgail_algo.planner.PathPlanner`, which scores sampled candidate paths on the
    snapshot (and with ``rrt_samples``, plans a candidate-seeded RRT* from them)."""

    def generate(env: gym.Env, scene: Scene) -> np.ndarray:
        policy = model
        if planner is not None:
            from seqgail_algo.planner import PathPlanner

            policy = PathPlanner(model, env, **planner)
        return _episode_path(env, policy, _seed_of(env))

    return Row(name, generate, learned, tuple(sorted((env_options or {}).items())))


# ------------------------------------------------------------------------------ training
def fold_demonstrations(fold: UpoFold) -> list[Any]:
    """The label demonstrations of the fold's training images, their seeds renumbered to
    the training pool's env (:attr:`UpoFold.pool`)."""
    from crowdnav_env.scenarios import upo as upo_scenes
    from seqgail_algo.common.demonstrations import load_episodes

    train = set(fold.train)
    out = []
    for s in dict.fromkeys(s for s, _ in fold.train):
        names = upo_scenes.set_images(s)
        for e in load_episodes(LABEL_DATASETS[s]):
            if e.seed is None:
                raise ValueError(f"{LABEL_DATASETS[s]} has an episode without a scenario seed")
            image = (s, names[int(e.seed)])
            if image in train:
                out.append(e._replace(seed=pool_index(fold.pool, image)))
    if len(out) != len(fold.train):
        raise RuntimeError(f"{fold.name}: {len(out)} demonstrations for {len(fold.train)} images")
    return out


def train_fold(
    fold: UpoFold,
    seed: int,
    budget: Budget,
    out: Path,
    progress_bar: bool = False,
    with_bc: bool = False,
    env_options: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """BC-LSTM (SeqGAIL's maximum-likelihood pre-training) and SeqGAIL (its adversarial phase
    continued from that BC-LSTM, ``budget.seqgail_timesteps`` steps) on the fold's training
    demonstrations, in an env of the training images only with ``env_options`` (None: the
    plain env; else the demonstrations are observed again in it); saved under ``out``. With
    ``with_bc`` also a flat BC (an MLP, the budget's ``bc`` settings). Returns
    ``{"bc-lstm": model, "seqgail": model, ("bc": model,) "seconds": {...}}``."""
    from seqgail_algo.bc.bc import BC
    from seqgail_algo.benchmark.trainers import PRETRAINING_SETTINGS
    from seqgail_algo.seqgail.seqgail import SeqGAIL

    out.mkdir(parents=True, exist_ok=True)
    env = make_upo_env(fold.pool, **(env_options or {}))
    demos = fold_demonstrations(fold)
    given = budget.learner_settings("seqgail")
    pre = {k: v for k, v in given.items() if k in PRETRAINING_SETTINGS}
    trained: dict[str, Any] = {"seconds": {}}
    if with_bc:
        t0 = time.perf_counter()
        bc_settings = budget.learner_settings("bc")
        flat = BC("MlpPolicy", env, demos, seed=seed, device="cpu", **bc_settings)
        flat.learn(budget.bc_pairs, progress_bar=progress_bar)
        flat.save(out / "bc.zip")
        trained["bc"], trained["seconds"]["bc"] = flat, time.perf_counter() - t0
    t0 = time.perf_counter()
    model = SeqGAIL("MlpLstmPolicy", env, demonstrations=demos, seed=seed, device="cpu", **pre)
    model.learn(0, progress_bar=progress_bar)
    model.save(out / "bc-lstm.zip")
    t1 = time.perf_counter()
    bc = SeqGAIL.load(out / "bc-lstm.zip", device="cpu")
    model.configure(**{k: v for k, v in given.items() if k in SeqGAIL.CONFIGURABLE})
    model.learn(budget.seqgail_timesteps, progress_bar=progress_bar)
    model.save(out / "seqgail.zip")
    t2 = time.perf_counter()
    env.close()
    trained["seconds"].update({"bc-lstm": t1 - t0, "seqgail": t2 - t1})
    return {**trained, "bc-lstm": bc, "seqgail": model}


def irl_weights(
    fold: UpoFold,
    n_demos: int = 40,
    iterations: int = 6,
    seed: int = 0,
    params: FeatureParams | None = None,
) -> tuple[np.ndarray, float]:
    """Cost weights fitted by :func:`~crowdnav_env.planning.irl.fit_weights` on ``n_demos``
    training labels of the fold (a seeded sample), each a :class:`PathDemonstration`: the
    label polyline in its scene's snapshot, timed at the robot's speed; the features'
    constants ``params`` (None: the defaults). Returns the weights and the seconds the fit
    took."""
    rng = np.random.default_rng(seed)
    picked = sorted(rng.choice(len(fold.train), min(n_demos, len(fold.train)), replace=False))
    env = make_upo_env(fold.pool)
    demos = []
    for k in picked:
        image = fold.train[int(k)]
        reset_to(env, fold.pool, image)
        scene = Scene.of(env, image)
        arc = np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(scene.label, axis=0), axis=1))]
        )
        demos.append(
            PathDemonstration(scene.snapshot, scene.label, arc / scene.snapshot.robot_speed)
        )
    env.close()
    t0 = time.perf_counter()
    result = fit_weights(demos, iterations=iterations, seed=seed, params=params)
    return result.weights, time.perf_counter() - t0
