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
from seqgail_algo.common.config import Configured
from seqgail_algo.common.demonstrations import Demonstration, load_episodes
from seqgail_algo.dagger.config import SEEDS_PER_TRAINING_SEED, DAggerConfig

#: Scenario seeds of DAgger's rounds start here (training split, away from the shipped
#: datasets' seeds 0..199); each training seed gets its own block.
FIRST_ROUND_SEED = 100_000


def _rrtstar_expert(env: gym.Env) -> Any:
    from crowdnav_env.planning import RRTStarExpert

    return RRTStarExpert(env)


class DAgger(Configured):
    """DAgger with a BC learner (``seqgail_algo.BC`` and its policies).

    :param env: the CrowdNav env (the demonstrations' world) the learner and the expert act in.
    :param demonstrations: the initial demonstrations (a Minari id, path, dataset or episodes).
    :param config: the rounds (:class:`~seqgail_algo.dagger.config.DAggerConfig`: ``rounds``,
        ``episodes_per_round``); None: the defaults.
    :param expert: ``expert(env)`` -> the labeller (``reset(env)`` and ``predict(obs)``);
        default the RRT* expert with its pre-trained weights.
    :param bc_kwargs: keyword arguments of every ``BC`` fit (e.g. ``n_epochs``,
        ``policy_kwargs``): any learner architecture BC has.
    :param seed: seeds BC and picks the rounds' scenario seeds.
    :param settings: settings replacing ``config``'s, by name (``rounds=2``).
    """

    config_class = DAggerConfig
    config: DAggerConfig

    def __init__(
        self,
        env: gym.Env,
        demonstrations: Any,
        config: DAggerConfig | None = None,
        expert: Callable[[gym.Env], Any] | None = None,
        bc_kwargs: dict[str, Any] | None = None,
        seed: int = 0,
        **settings: Any,
    ) -> None:
        if config is not None and not isinstance(config, DAggerConfig):
            raise ValueError(f"config must be a DAggerConfig, got {type(config).__name__}")
        self.config = (config or DAggerConfig()).replace(**settings)
        if not isinstance(seed, int) or not 0 <= seed < 90:
            raise ValueError(f"seed must be an int in 0..89, got {seed!r}")
        self.env = env
        self.demonstrations = demonstrations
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
