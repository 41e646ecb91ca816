"""DAgger (Ross, Gordon and Bagnell, 2011) over behavioural cloning.

Behavioural cloning learns only the states the expert visited; a learner that drifts off
them meets states it never saw (covariate shift). DAgger plays the learner, asks the expert
what it would have done in every state the learner visited, adds those labels to the data
and retrains, for a few rounds.

It is an *interactive* method, not a pure imitation learner: it needs the expert (here the
RRT* expert, which plans from what the robot observes) at training time, in the training
scenarios. Its label budget is the demonstrations' pairs plus ``rounds`` x the steps of
``episodes_per_round`` learner episodes.

>>> import gymnasium as gym
>>> import crowdnav_env
>>> from seqgail_algo import DAgger
>>> env = gym.make("CrowdNav-CircleCrossing-v0")
>>> dagger = DAgger(env, "crowdnav/circle_crossing/rrtstar-v0", rounds=1,
...                 episodes_per_round=2, bc_kwargs={"n_epochs": 1}, seed=0)
>>> model = dagger.learn()  # a BC model: predict, save and load it as one
>>> dagger.n_labels > 0
True
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from crowdnav_env.splits import SPLITS
from seqgail_algo.bc.bc import BC
from seqgail_algo.common.demonstrations import Demonstration, load_episodes

#: Scenario seeds of DAgger's rounds start here (training split, away from the shipped
#: datasets' seeds 0..199); each training seed gets its own block.
FIRST_ROUND_SEED = 100_000
SEEDS_PER_TRAINING_SEED = 10_000


def _rrtstar_expert(env: gym.Env) -> Any:
    from crowdnav_env.planning import RRTStarExpert

    return RRTStarExpert(env)


class DAgger:
    """DAgger with a BC learner (``seqgail_algo.BC`` and its policies).

    :param env: the CrowdNav env (the demonstrations' world) the learner and the expert act in.
    :param demonstrations: the initial demonstrations (a Minari id, path, dataset or episodes).
    :param rounds: rounds of (play the learner, label its states, retrain), >= 0.
    :param episodes_per_round: learner episodes per round, >= 1, on training-split scenario
        seeds not used by the shipped datasets.
    :param expert: ``expert(env)`` -> the labeller (``reset(env)`` and ``predict(obs)``);
        default the RRT* expert with its pre-trained weights.
    :param bc_kwargs: keyword arguments of every ``BC`` fit (e.g. ``n_epochs``,
        ``policy_kwargs``): any learner architecture BC has.
    :param seed: seeds BC and picks the rounds' scenario seeds.
    """

    def __init__(
        self,
        env: gym.Env,
        demonstrations: Any,
        rounds: int = 4,
        episodes_per_round: int = 150,
        expert: Callable[[gym.Env], Any] | None = None,
        bc_kwargs: dict[str, Any] | None = None,
        seed: int = 0,
    ) -> None:
        if not isinstance(rounds, int) or rounds < 0:
            raise ValueError(f"rounds must be an int >= 0, got {rounds!r}")
        if not isinstance(episodes_per_round, int) or episodes_per_round < 1:
            raise ValueError(f"episodes_per_round must be an int >= 1, got {episodes_per_round!r}")
        if not isinstance(seed, int) or not 0 <= seed < 90:
            raise ValueError(f"seed must be an int in 0..89, got {seed!r}")
        if rounds * episodes_per_round > SEEDS_PER_TRAINING_SEED:
            raise ValueError(
                f"rounds * episodes_per_round must be <= {SEEDS_PER_TRAINING_SEED} (scenario "
                f"seeds per training seed), got {rounds * episodes_per_round}"
            )
        self.env = env
        self.demonstrations = demonstrations
        self.rounds = rounds
        self.episodes_per_round = episodes_per_round
        self.expert = expert or _rrtstar_expert
        self.bc_kwargs = dict(bc_kwargs or {})
        self.seed = seed
        #: Labels the last :meth:`learn` trained on (demonstration pairs + expert labels).
        self.n_labels = 0
        #: Per round: episodes, labelled steps, the learner's success rate while labelled.
        self.history: list[dict[str, float]] = []

    def round_seeds(self, round_index: int) -> list[int]:
        """The scenario seeds of round ``round_index`` (training split)."""
        start = (
            FIRST_ROUND_SEED
            + self.seed * SEEDS_PER_TRAINING_SEED
            + round_index * self.episodes_per_round
        )
        seeds = list(range(start, start + self.episodes_per_round))
        assert seeds[-1] in SPLITS["train"]
        return seeds

    def _fit(self, episodes: list[Demonstration]) -> BC:
        return BC("MlpPolicy", self.env, episodes, seed=self.seed, **self.bc_kwargs).learn()

    def label(
        self, learner: BC, seeds: list[int], progress_bar: bool = False
    ) -> tuple[list[Demonstration], float]:
        """Play ``learner`` (deterministic) on ``seeds``; every visited state gets the
        expert's action as its label. Returns the labelled episodes and the learner's
        success rate on them."""
        expert = self.expert(self.env)
        out, successes = [], 0
        for s in tqdm(seeds, desc="DAgger labels", disable=not progress_bar, leave=False):
            obs, _ = self.env.reset(seed=s, options={"scenario_seed": s})
            expert.reset(self.env)
            observations, labels = [obs], []
            while True:
                label, _ = expert.predict(obs)
                labels.append(int(label))
                action, _ = learner.predict(obs, deterministic=True)
                obs, _, terminated, truncated, info = self.env.step(action)
                observations.append(obs)
                if terminated or truncated:
                    successes += bool(info["is_success"])
                    break
            out.append(
                Demonstration(
                    np.asarray(observations, dtype=np.float32),
                    np.asarray(labels, dtype=np.int64),
                    s,
                    None,
                    None,
                )
            )
        return out, successes / len(seeds)

    def learn(self, progress_bar: bool = False) -> BC:
        """BC on the demonstrations, then ``rounds`` DAgger rounds; the final BC model."""
        data = list(load_episodes(self.demonstrations))
        self.history = []
        learner = self._fit(data)
        for r in range(self.rounds):
            labelled, success = self.label(learner, self.round_seeds(r), progress_bar)
            data += labelled
            self.history.append(
                {
                    "round": r,
                    "episodes": len(labelled),
                    "labels": sum(e.length for e in labelled),
                    "learner_success": success,
                }
            )
            learner = self._fit(data)
        self.n_labels = sum(e.length for e in data)
        return learner
