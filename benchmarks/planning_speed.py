"""Planning time per path and per decision: the RRT* expert against a SeqGAIL model, plain,
behind the safety layer (run both ways: one LSTM pass per step, as ``shielded`` builds it,
and the two-call form: ``predict``, then the model's scores from the same state) and as the
receding-horizon planner (:class:`~seqgail_algo.planner.PathPlanner`, K = 16 candidates,
its lattice path executed or refined, or followed through the candidate-seeded RRT* of the
benchmark's ``+plan-rrt`` rows).

All of them play the same validation scenarios in one run, interleaved scenario by scenario,
so the ratios are measured under the same load.

    python benchmarks/planning_speed.py [--model MODEL.zip] [--set room] [--episodes 30] [--slots]

``--slots`` plays in the env with both candidate slots (``cost_to_go`` and
``predicted_gaps``, the benchmark's ``--budget candidate_slots=1``); a ``--model`` must then
have been trained with them.

Without ``--model`` a generator is pre-trained by maximum likelihood on the set's shipped
demonstrations (its LSTM is the size of the benchmark's; its paths are not as good).
"""

from __future__ import annotations

import argparse
import platform
import time
from typing import Any

import numpy as np
import torch as th

import crowdnav_env  # noqa: F401
from crowdnav_env.episodes import Policy, run_episode
from crowdnav_env.planning import RRTStarExpert
from crowdnav_env.safety import SafetyShield, ShieldedPolicy
from crowdnav_env.splits import SPLITS
from seqgail_algo import SeqGAIL, shielded
from seqgail_algo.benchmark.methods import PLAN_RRT_SETTINGS
from seqgail_algo.benchmark.sets import DEFAULT_SETS, TEST_SETS
from seqgail_algo.common.shield import action_scores
from seqgail_algo.planner import PathPlanner


class Timed:
    """A policy whose ``predict`` calls are timed one by one (wall seconds in ``times``)."""

    def __init__(self, policy: Policy) -> None:
        self.policy = policy
        self.times: list[float] = []

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Any, Any]:
        t0 = time.perf_counter()
        out = self.policy.predict(observation, state, episode_start, deterministic)
        self.times.append(time.perf_counter() - t0)
        return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", help="a saved SeqGAIL model (default: pre-train one)")
    p.add_argument(
        "--set", default="room", choices=sorted(DEFAULT_SETS), help="benchmark set (CrowdNav)"
    )
    p.add_argument("--episodes", type=int, default=30, help="validation scenarios")
    p.add_argument("--slots", action="store_true", help="cost_to_go and predicted_gaps on")
    args = p.parse_args()
    th.set_num_threads(1)
    tset = TEST_SETS[args.set]
    env = tset.make_env(**({"cost_to_go": True, "predicted_gaps": True} if args.slots else {}))
    if args.model:
        model = SeqGAIL.load(args.model, env=env, device="cpu")
    else:
        model = SeqGAIL("MlpLstmPolicy", env, tset.demos, seed=0, device="cpu")
        model.learn(0)
    plain: dict[str, Policy] = {
        "expert (RRT*)": RRTStarExpert(env),
        "seqgail": model,
        "seqgail + layer, one pass": shielded(model, env),
        "seqgail + layer, two calls": ShieldedPolicy(
            model, env, SafetyShield.for_env(env), action_scores(model)
        ),
        "seqgail + plan (K=16)": PathPlanner(model, env, n_candidates=16),
        "seqgail + plan, refined": PathPlanner(model, env, n_candidates=16, refine=True),
        "seqgail + plan-rrt": PathPlanner(model, env, n_candidates=16, **PLAN_RRT_SETTINGS),
    }
    policies = {name: Timed(policy) for name, policy in plain.items()}
    wall = {k: 0.0 for k in policies}
    steps = {k: 0 for k in policies}
    seeds = [SPLITS["validation"].start + i for i in range(args.episodes)]
    for seed in seeds:
        for name, policy in policies.items():
            t0 = time.perf_counter()
            rec = run_episode(env, policy, scenario_seed=seed)
            wall[name] += time.perf_counter() - t0
            steps[name] += len(rec.robot_path) - 1
    expert = wall["expert (RRT*)"] / len(seeds)
    print(f"{args.set}{' with the slots' if args.slots else ''}, {len(seeds)} validation scenarios")
    print(
        f"{'planner':<28}{'ms/path':>9}{'us/step':>9}{'steps/path':>12}{'expert / it':>13}"
        f"{'median ms':>11}{'p90 ms':>8}{'max ms':>8}  (per decision)"
    )
    for name, timed in policies.items():
        per_path = wall[name] / len(seeds)
        ms = 1e3 * np.asarray(timed.times)
        print(
            f"{name:<28}{1e3 * per_path:>9.1f}{1e6 * wall[name] / max(steps[name], 1):>9.0f}"
            f"{steps[name] / len(seeds):>12.1f}{expert / per_path:>12.1f}x"
            f"{np.median(ms):>11.2f}{np.percentile(ms, 90):>8.2f}{ms.max():>8.1f}"
        )
    print(
        f"machine: {platform.machine()}, {platform.python_version()}, torch {th.__version__}, "
        f"numpy {np.__version__}"
    )


if __name__ == "__main__":
    main()
