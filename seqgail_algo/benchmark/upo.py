"""The UPO scans as an offline benchmark (issue 31): folds, scenes, path metrics.

Each method generates a whole path from the snapshot of a UPO scene (the robot at the origin,
nobody moves) and the path is scored against the scene's label polyline
(:func:`~crowdnav_env.scenarios.upo_labels.label_polyline`):

- ``mu``: the thesis's distance metric (:func:`~crowdnav_env.metrics.distance_metric`), m;
- ``f1_error``: |F1(path) - F1(label)|, the goal feature's count only (the thesis's Eq. 4.2
  f1 variant), both counted in the scene's snapshot by
  :func:`~crowdnav_env.features.path_feature_counts` (arrival times: arc length / speed);
- ``weighted_error``: |w . F(path) - w . F(label)| with the default weights;
- ``success``: the path ends within the robot's radius of the goal (the env's rule), and the
  robot's disc swept along its segments touches no static segment (laser points, the arena's
  sides: clearance >= the robot's radius) and no person's disc (centre distance >= the two
  radii) -- the env's rule, applied to the path whatever made it;
- ``seconds``: wall time to generate the path (for env-run methods: the whole episode).

Sets (:func:`folds`): ``upo-human``, leave one human set out (3 folds: train on two sets'
label datasets, test on the third); ``upo-rrt``, 5 folds of 5 consecutive scans of
``scans.csv`` (no scan on both sides). Images the data rule excludes are never used.
"""

from __future__ import annotations

import csv
import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from crowdnav_env.cost_weights import DEFAULT_WEIGHTS
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.features import CrowdSnapshot, path_feature_counts
from crowdnav_env.geometry import point_segment_distance
from crowdnav_env.metrics import distance_metric
from crowdnav_env.scenarios import upo as upo_scenes
from crowdnav_env.scenarios import upo_labels

HUMAN_SETS = ("human_set1", "human_set2", "human_set3")
RRT_SET = "rrt_test_500"
#: The shipped label datasets of each UPO set (episode i: the set's i-th kept image).
LABEL_DATASETS = {
    "human_set1": "crowdnav/upo-human-set1/label-v0",
    "human_set2": "crowdnav/upo-human-set2/label-v0",
    "human_set3": "crowdnav/upo-human-set3/label-v0",
    RRT_SET: "crowdnav/upo-rrt/label-v0",
}
#: The benchmark's two sets.
UPO_BENCHMARKS = ("upo-human", "upo-rrt")
#: ``upo-rrt``'s folds: this many folds of consecutive scans.
RRT_FOLDS = 5

Image = tuple[str, str]  # (set, file)


@dataclass(frozen=True)
class UpoFold:
    """One fold: the images trained on and tested on, and the authors' FCN for it.

    :param benchmark: ``upo-human`` or ``upo-rrt``.
    :param index: the fold (``upo-human``: the held-out set's number, 1-3; ``upo-rrt``: 0-4).
    :param network: the authors' network (:func:`seqgail_algo.fcn.upo.load_upo_fcn`) that did
        not train on this fold's test images (``upo-rrt``: ``rrt_paths``, which may have).
    """

    benchmark: str
    index: int
    train: tuple[Image, ...]
    test: tuple[Image, ...]
    network: str

    @property
    def name(self) -> str:
        return f"{self.benchmark}/fold{self.index}"

    @property
    def pool(self) -> str:
        """The ``upo`` scenario ``set`` option holding the training images (``a+b``)."""
        return "+".join(dict.fromkeys(s for s, _ in self.train))


def human_folds() -> list[UpoFold]:
    """``upo-human``: fold k tests on human set k, trains on the other two; the authors'
    network ``human_setk`` (its ``test_metrics.txt`` is on set k: set k was held out)."""
    out = []
    for k, held in enumerate(HUMAN_SETS, start=1):
        train = tuple(i for s in HUMAN_SETS if s != held for i in upo_scenes.pool_images(s))
        out.append(UpoFold("upo-human", k, train, upo_scenes.pool_images(held), held))
    return out


def rrt_folds(n_folds: int = RRT_FOLDS) -> list[UpoFold]:
    """``upo-rrt``: the 25 scans in ``n_folds`` groups of consecutive scan numbers; fold f
    tests on group f's kept images and trains on the others'."""
    scans = upo_labels.read_scans()
    n_scans = max(scans.values()) + 1
    if not isinstance(n_folds, int) or not 2 <= n_folds <= n_scans:
        raise ValueError(f"n_folds must be an int in [2, {n_scans}], got {n_folds!r}")
    group = {s: s * n_folds // n_scans for s in range(n_scans)}
    images = upo_scenes.pool_images(RRT_SET)
    out = []
    for f in range(n_folds):
        test = tuple(i for i in images if group[scans[i[1]]] == f)
        train = tuple(i for i in images if group[scans[i[1]]] != f)
        out.append(UpoFold("upo-rrt", f, train, test, "rrt_paths"))
    return out


def folds(benchmark: str) -> list[UpoFold]:
    """The folds of ``upo-human`` or ``upo-rrt``."""
    if benchmark == "upo-human":
        return human_folds()
    if benchmark == "upo-rrt":
        return rrt_folds()
    raise ValueError(f"unknown UPO benchmark {benchmark!r}; valid: {list(UPO_BENCHMARKS)}")


def image_digest(image: Image) -> str:
    """sha256 of an input image's bytes (to check folds by content, not by name)."""
    return hashlib.sha256(upo_labels.image_path(*image).read_bytes()).hexdigest()


def check_disjoint(fold: UpoFold) -> None:
    """``ValueError`` if an image (by name or by content) or a scan is on both sides."""
    both = set(fold.train) & set(fold.test)
    if both:
        raise ValueError(f"{fold.name}: {len(both)} images on both sides, e.g. {min(both)}")
    train = {image_digest(i) for i in fold.train}
    same = [i for i in fold.test if image_digest(i) in train]
    if same:
        raise ValueError(f"{fold.name}: test images {same[:3]} are byte-identical to train ones")
    if fold.benchmark == "upo-rrt":
        scans = upo_labels.read_scans()
        shared = {scans[f] for _, f in fold.train} & {scans[f] for _, f in fold.test}
        if shared:
            raise ValueError(f"{fold.name}: scans {sorted(shared)} on both sides")


# ------------------------------------------------------------------------------ scenes
def make_upo_env(pool: str, **kwargs: Any) -> gym.Env:
    """The CrowdNav env playing the images of ``pool`` (a set or sets joined by ``+``),
    as the label datasets were recorded (``n_humans=0``, which the family ignores)."""
    return gym.make(
        "CrowdNav-v0", scenario="upo", n_humans=0, scenario_options={"set": pool}, **kwargs
    )


def pool_index(pool: str, image: Image) -> int:
    """The scenario seed of ``image`` in an env of ``pool`` (``ValueError`` if absent)."""
    images = upo_scenes.pool_images(pool)
    if image not in images:
        raise ValueError(f"image {image} is not a kept image of {pool!r}")
    return images.index(image)


def reset_to(env: gym.Env, pool: str, image: Image) -> Any:
    """Reset ``env`` (of ``pool``) to ``image``; returns the first observation."""
    k = pool_index(pool, image)
    obs, _ = env.reset(seed=k, options={"scenario_seed": k})
    scenario = unwrapped_crowdnav(env).scenario
    if (scenario.options["set"], scenario.options["file"]) != image:
        raise RuntimeError(f"env of {pool!r} reset to {scenario.options}, not {image}")
    return obs


@dataclass(frozen=True)
class Scene:
    """What a path is scored in: the snapshot at reset, the people and the label."""

    image: Image
    snapshot: CrowdSnapshot
    people: np.ndarray  # (H, 2)
    people_radius: np.ndarray  # (H,)
    robot_radius: float
    goal: np.ndarray  # (2,)
    label: np.ndarray  # (M, 2)

    @classmethod
    def of(cls, env: gym.Env, image: Image) -> Scene:
        """The scene of ``env`` just reset to ``image``."""
        u = unwrapped_crowdnav(env)
        sc = u.scenario
        return cls(
            image,
            CrowdSnapshot.from_env(env),
            np.asarray(sc.human_starts, dtype=np.float64).reshape(-1, 2),
            np.asarray(sc.human_radii, dtype=np.float64).reshape(-1),
            float(u.config.robot_radius),
            np.asarray(sc.robot_goal, dtype=np.float64),
            upo_labels.label_polyline(*image),
        )


# ----------------------------------------------------------------------------- metrics
def path_success(path: np.ndarray, scene: Scene) -> bool:
    """The path reaches the goal (last point within the robot's radius) and the robot's
    disc along its segments touches neither a static segment nor a person (module doc)."""
    p = np.asarray(path, dtype=np.float64)
    if np.linalg.norm(p[-1] - scene.goal) >= scene.robot_radius:
        return False
    if len(p) < 2:
        return True
    smap = scene.snapshot.static_map
    if smap is not None and smap.segment_clearance(p[:-1], p[1:]).min() < scene.robot_radius:
        return False
    if len(scene.people):
        d = point_segment_distance(scene.people, p[:-1], p[1:]).min(axis=1)  # (H,)
        if np.any(d < scene.people_radius + scene.robot_radius):
            return False
    return True


def score_path(path: np.ndarray, scene: Scene, seconds: float = 0.0) -> dict[str, Any]:
    """The metrics of one generated path (module docstring) against the scene's label."""
    p = np.asarray(path, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) == 0 or not np.all(np.isfinite(p)):
        raise ValueError(f"a path must be a finite (N >= 1, 2) array, got shape {p.shape}")
    f_gen = path_feature_counts(scene.snapshot, p)
    f_lab = path_feature_counts(scene.snapshot, scene.label)
    return {
        "set": scene.image[0],
        "file": scene.image[1],
        "mu": distance_metric(p, scene.label),
        "f1_error": float(abs(f_gen[0] - f_lab[0])),
        "weighted_error": float(abs((f_gen - f_lab) @ DEFAULT_WEIGHTS)),
        "success": path_success(p, scene),
        "length": float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()),
        "seconds": float(seconds),
    }


#: The per-image metrics the report averages: (key, header, decimals).
METRICS: tuple[tuple[str, str, int], ...] = (
    ("mu", "mu (m)", 3),
    ("f1_error", "f1 error", 3),
    ("weighted_error", "weighted error", 3),
    ("success", "success", 2),
    ("seconds", "s / path", 3),
)


def mean_se(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error (nan SE for fewer than 2 values)."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return float("nan"), float("nan")
    se = float(v.std(ddof=1) / np.sqrt(v.size)) if v.size > 1 else float("nan")
    return float(v.mean()), se


def write_rows(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """The per-image results as csv."""
    keys = list(rows[0]) if rows else []
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
