"""Does inverse RL recover the expert's own weights? Fit them on the expert's demonstrations.

For each set, the RRT* expert (the shipped datasets' settings unless ``--samples``) plays the
first ``--episodes`` training-split scenarios; each of its plans, with the snapshot it planned
from, is a demonstration (:func:`~crowdnav_env.planning.expert_demonstrations`).
:func:`~crowdnav_env.planning.fit_weights` then fits the weights from the uniform start (and
from the expert's weights, ``--from-default``); printed per set: the fitted weights next to
``DEFAULT_WEIGHTS``, their cosine similarity and L1 distance, and the mismatch history
(relative feature-count mismatch per iteration).

    python benchmarks/irl_recovery.py [--sets room open dense corridor] [--episodes 8]
        [--iterations 10] [--samples 1200] [--from-default]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from crowdnav_env.features import DEFAULT_WEIGHTS
from crowdnav_env.planning import RRTStarConfig, expert_demonstrations, fit_weights
from crowdnav_env.splits import SPLITS

SETS = {
    "room": "CrowdNav-v0",
    "open": "CrowdNav-CircleCrossing-v0",
    "dense": "CrowdNav-DenseCrossing-v0",
    "corridor": "CrowdNav-Corridor-v0",
}


def cosine(a: np.ndarray, b: np.ndarray) -> float:
    return float(a @ b / np.linalg.norm(a) / np.linalg.norm(b))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", nargs="+", default=list(SETS), choices=list(SETS))
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--samples", type=int, default=RRTStarConfig().n_samples)
    parser.add_argument("--seed", type=int, default=0, help="base seed of the fit's plans")
    parser.add_argument("--from-default", action="store_true", help="also start at w*")
    args = parser.parse_args()
    config = RRTStarConfig(n_samples=args.samples)
    starts = {"uniform": np.full(3, 1 / 3)}
    if args.from_default:
        starts["default"] = DEFAULT_WEIGHTS
    print(f"DEFAULT_WEIGHTS (goal, people, obstacles) = {DEFAULT_WEIGHTS.tolist()}")
    print(f"{args.episodes} training scenarios per set, planner n_samples={args.samples}")
    print("set       demos  start    fitted weights        cosine  L1     s   mismatch history")
    for name in args.sets:
        seeds = SPLITS["train"][: args.episodes]
        demos = expert_demonstrations(SETS[name], seeds, config=config)
        for label, start in starts.items():
            t0 = time.perf_counter()
            res = fit_weights(demos, start, args.iterations, config=config, seed=args.seed)
            w, history = res.weights, [round(h["mismatch"], 3) for h in res.history]
            print(
                f"{name:<9} {len(demos):>5}  {label:<7}  {np.array2string(w, precision=3):<20}"
                f"  {cosine(w, DEFAULT_WEIGHTS):.3f}  {np.abs(w - DEFAULT_WEIGHTS).sum():.3f}"
                f"  {time.perf_counter() - t0:>3.0f}  {history}",
                flush=True,
            )


if __name__ == "__main__":
    main()
