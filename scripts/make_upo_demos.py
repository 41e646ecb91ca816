"""Record the UPO labels, followed on the action lattice, as Minari datasets; report fidelity.

    python scripts/make_upo_demos.py [--out DIR] [--sets rrt_test_500 human_set1 ...]
    python scripts/make_upo_demos.py --fidelity-only

One dataset per set (:data:`DATASET_IDS`), made by ``generate_demonstrations`` with the
``upo-label`` demonstrator (:class:`~crowdnav_env.planning.label_follower.UpoLabelFollower`)
on the ``upo`` scenario family: episode ``i`` plays scenario seed ``i``, the set's ``i``-th
kept image. Default ``--out``: the shipped ``crowdnav_env/demos``. Then, per set, the lattice
fidelity: the thesis's distance metric mu (``crowdnav_env.metrics.distance_metric``) between
each episode's robot path and its label polyline (m), with the episodes' outcomes.
"""

from __future__ import annotations

import argparse
import collections
import shlex
import sys
from pathlib import Path

import numpy as np

from crowdnav_env.datasets import (
    DEMOS_DIR,
    episode_plans,
    episode_seed,
    generate_demonstrations,
    load_demonstrations,
)
from crowdnav_env.metrics import distance_metric
from crowdnav_env.scenarios import upo, upo_labels

DATASET_IDS = {
    "rrt_test_500": "crowdnav/upo-rrt/label-v0",
    "human_set1": "crowdnav/upo-human-set1/label-v0",
    "human_set2": "crowdnav/upo-human-set2/label-v0",
    "human_set3": "crowdnav/upo-human-set3/label-v0",
}


def generate(set_name: str, out: Path, overwrite: bool, workers: int) -> Path:
    """The dataset of one set's labels (its folder)."""
    return generate_demonstrations(
        scenario="upo",
        episodes=len(upo.set_images(set_name)),
        workers=workers,
        out=out,
        dataset_id=DATASET_IDS[set_name],
        policy="upo-label",
        policy_kwargs={"set_name": set_name},
        n_humans=0,  # ignored by the upo family: the people come from the images
        env_options={"scenario_options": {"set": set_name}},
        overwrite=overwrite,
        command=shlex.join(["python", *sys.argv]),
    )


def fidelity(set_name: str, out: Path | None = None) -> dict[str, float | int]:
    """mu of each episode's robot path to its label polyline, summarised, and the outcomes."""
    ds = load_demonstrations(DATASET_IDS[set_name] if out is None else out / DATASET_IDS[set_name])
    names = upo.set_images(set_name)
    mus: list[float] = []
    ok_mus: list[float] = []
    outcomes: collections.Counter[str] = collections.Counter()
    for ep in ds.iterate_episodes():
        line = upo_labels.label_polyline(set_name, names[episode_seed(ep)])
        assert np.array_equal(episode_plans(ep)[0], line), "the dataset is not of these labels"
        mu = distance_metric(ep.infos["robot_position"], line)
        mus.append(mu)
        success = bool(ep.infos["is_success"][-1])
        code = int(ep.infos["collision"][-1])
        outcomes["success" if success else {0: "timeout", 1: "human", 2: "obstacle"}[code]] += 1
        if success:
            ok_mus.append(mu)
    a, b = np.array(mus), np.array(ok_mus)
    return {
        "episodes": len(a),
        **dict(outcomes),
        "mu_mean": float(a.mean()),
        "mu_median": float(np.median(a)),
        "mu_max": float(a.max()),
        "mu_success_mean": float(b.mean()),
        "mu_success_median": float(np.median(b)),
        "mu_success_max": float(b.max()),
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=DEMOS_DIR, help="datasets root folder")
    p.add_argument("--sets", nargs="+", default=list(upo.SETS), choices=upo.SETS)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--overwrite", action="store_true")
    p.add_argument("--fidelity-only", action="store_true", help="only measure the datasets")
    args = p.parse_args()
    out = args.out.resolve()
    for s in args.sets:
        if not args.fidelity_only:
            print(f"{s}: {generate(s, out, args.overwrite, args.workers)}", flush=True)
        f = fidelity(s, out)
        print(
            f"{s} ({DATASET_IDS[s]}): "
            + ", ".join(
                f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}" for k, v in f.items()
            ),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
