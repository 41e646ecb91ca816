"""How often does the RRT* expert agree with itself? Top-1 accuracy against that ceiling.

On held-out demonstrations (the reference expert, planner seed 0, played on ``--episodes``
validation-split scenarios of each set), this prints, per set, how often each of these
matches the demonstration's label exactly (top-1), among its 3 best moves (top-3, learners
only) and within one heading (the same heading or a neighbour, any step length; "stay" only
matches "stay"):

- the expert with planner seed 1, planning afresh from the same state (the label noise);
- the expert with planner seed 0, planning afresh (what following an older plan adds);
- "repeat the previous action" (from the second step on);
- BC (MLP) and BC-LSTM (SeqGAIL's pre-training), trained on the set's shipped
  demonstrations with the full preset's budget, on the same states (BC-LSTM carries its
  LSTM state along the demonstration);
- BC on the states it visits itself, labelled by a fresh seed-0 plan (covariate shift).

    python benchmarks/expert_consistency.py --sets room open --episodes 50 [--seed 0]
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.metrics import within_one_heading
from crowdnav_env.planning import RRTStarExpert
from crowdnav_env.splits import SPLITS
from seqgail_algo.benchmark.budget import PRESETS
from seqgail_algo.benchmark.methods import TRAINERS, TrainContext, training_world
from seqgail_algo.benchmark.sets import get_set
from seqgail_algo.common.shield import action_scores


def demonstrations(env: gym.Env, seeds: list[int]) -> list[dict[str, Any]]:
    """The reference expert's episodes, with fresh-plan labels of seed 1 and seed 0 at every
    state (replayed from the recorded actions)."""
    out = []
    for s in seeds:
        obs, _ = env.reset(seed=s, options={"scenario_seed": s})
        expert = RRTStarExpert(env)
        observations, labels, other, fresh = [], [], [], []
        while True:
            observations.append(obs)
            other.append(int(RRTStarExpert(env, seed=1).predict(obs)[0]))
            fresh.append(int(RRTStarExpert(env, seed=0).predict(obs)[0]))
            a, _ = expert.predict(obs)
            labels.append(int(a))
            obs, _, term, trunc, _ = env.step(a)
            if term or trunc:
                break
        out.append(
            {
                "obs": np.asarray(observations),
                "labels": np.asarray(labels),
                "other": np.asarray(other),
                "fresh": np.asarray(fresh),
            }
        )
    return out


def own_states(env: gym.Env, policy: Any, seeds: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(the policy's actions, a fresh seed-0 expert plan's actions) on the states it visits."""
    acts, labels = [], []
    for s in seeds:
        obs, _ = env.reset(seed=s, options={"scenario_seed": s})
        while True:
            a, _ = policy.predict(obs, deterministic=True)
            acts.append(int(a))
            labels.append(int(RRTStarExpert(env).predict(obs)[0]))
            obs, _, term, trunc, _ = env.step(a)
            if term or trunc:
                break
    return np.asarray(acts), np.asarray(labels)


def learner_scores(
    model: Any, episodes: list[dict[str, Any]], mask_slice: slice, recurrent: bool
) -> np.ndarray:
    """(N, n) the model's masked scores of every demonstration state."""
    rows = []
    for ep in episodes:
        obs = ep["obs"]
        mask = obs[:, mask_slice] > 0.5
        if recurrent:
            state, start = None, np.ones(1, dtype=bool)
            for o in obs:
                rows.append(model.policy.action_logits(o, state, start)[0])
                _, state = model.predict(o, state, start, deterministic=True)
                start = np.zeros(1, dtype=bool)
            continue
        scores = action_scores(model)
        if scores is None:
            raise TypeError(f"a {type(model).__name__} has no action scores to rank moves by")
        s = scores(obs, None, None)
        if s is None:
            raise TypeError(f"a {type(model).__name__} gave no scores of its moves")
        rows.extend(np.where(mask, s, -np.inf))
    return np.asarray(rows)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sets", nargs="+", default=["room", "open"])
    p.add_argument("--episodes", type=int, default=50, help="validation scenarios per set")
    p.add_argument("--seed", type=int, default=0, help="the learners' training seed")
    args = p.parse_args()
    torch.set_num_threads(1)
    for name in args.sets:
        t0 = time.perf_counter()
        tset = get_set(name)
        env = tset.make_env()
        base = unwrapped_crowdnav(env)
        cfg = base.config
        seeds = list(SPLITS["validation"][: args.episodes])
        eps = demonstrations(env, seeds)
        labels = np.concatenate([e["labels"] for e in eps])

        def near(a: np.ndarray, b: np.ndarray, cfg: Any = cfg) -> float:
            return float(within_one_heading(a, b, cfg.n_headings, cfg.n_actions).mean())

        rows: list[tuple[str, float, float | None, float]] = []
        for key, title in (
            ("other", "expert, planner seed 1, fresh plan"),
            ("fresh", "expert, planner seed 0, fresh plan"),
        ):
            pred = np.concatenate([e[key] for e in eps])
            rows.append((title, float((pred == labels).mean()), None, near(pred, labels)))
        prev = np.concatenate([e["labels"][:-1] for e in eps])
        nxt = np.concatenate([e["labels"][1:] for e in eps])
        rows.append(
            ("repeat the previous action", float((prev == nxt).mean()), None, near(prev, nxt))
        )
        env_id, env_kwargs = training_world(tset.demos, tset.env_id)
        budget = PRESETS["full"]["budget"]
        models = {}
        for kind in ("bc", "bc-lstm"):
            ctx = TrainContext(env_id, env_kwargs, tset.demos, args.seed, budget)
            models[kind] = TRAINERS[kind].fit(ctx)
            scores = learner_scores(models[kind], eps, base.mask_slice, recurrent=kind == "bc-lstm")
            top = np.argsort(-scores, axis=1)
            top1 = top[:, 0]
            top3 = (top[:, :3] == labels[:, None]).any(axis=1).mean()
            rows.append((kind, float((top1 == labels).mean()), float(top3), near(top1, labels)))
        acts, own = own_states(env, models["bc"], seeds)
        rows.append(("bc on its own states", float((acts == own).mean()), None, near(acts, own)))
        print(
            f"\n{tset.title}: {args.episodes} validation scenarios from {seeds[0]}, "
            f"{len(labels)} demonstration states ({time.perf_counter() - t0:.0f} s)"
        )
        print(
            f"{'against the demonstration label':<40} {'top-1':>6} {'top-3':>6} {'±1 heading':>10}"
        )
        for title, t1, t3, nh in rows:
            t3s = "-" if t3 is None else f"{t3:.2f}"
            print(f"{title:<40} {t1:>6.2f} {t3s:>6} {nh:>10.2f}", flush=True)


if __name__ == "__main__":
    main()
