"""A trained generator as a receding-horizon path planner on the predicted crowd.

Every ``replan_every`` steps (and at once when the safety layer vetoes the plan's next move)
:class:`PathPlanner` forecasts the people it sees at constant velocity
(:func:`~crowdnav_env.sim.predicted.predicted_world`), samples ``n_candidates`` whole paths
from the generator's own recurrent state on that forecast, the layer inside
(:func:`~seqgail_algo.planner.sampling.sample_candidates`), scores them with the expert's cost
(:func:`score_candidates`) and executes the best one's first moves. It never reads the
crowd's future, and it works with any learner of the
:class:`~seqgail_algo.common.scoring.ActionScorer` protocol (SeqGAIL, BC-LSTM, BC, GAIL).

>>> planner = PathPlanner(model, env, n_candidates=16)  # doctest: +SKIP
>>> action, state = planner.predict(obs, state, episode_start)  # doctest: +SKIP
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from crowdnav_env.cost_weights import DEFAULT_WEIGHTS, check_weights
from crowdnav_env.env import unwrapped_crowdnav
from crowdnav_env.features import CrowdSnapshot, FeatureParams, point_features
from crowdnav_env.geodesic import GoalDistanceField
from crowdnav_env.planning.expert import point_along
from crowdnav_env.planning.rrtstar import Plan, RRTStarConfig, shortcut
from crowdnav_env.planning.rrtstar import plan as rrt_plan
from crowdnav_env.safety import SafetyShield
from crowdnav_env.sim.predicted import predicted_world
from seqgail_algo.common.scoring import ActionScorer, scorer_of
from seqgail_algo.planner.config import PlannerConfig, Refinement
from seqgail_algo.planner.sampling import Candidates, sample_candidates

if TYPE_CHECKING:
    from seqgail_algo.planner.critic import SequenceCritic


@dataclass(frozen=True)
class PlanState:
    """What :meth:`PathPlanner.predict` passes from one step to the next (SB3's ``state``):
    the generator's recurrent state before the next observation, the plan (the chosen
    candidate's moves; with refinement also the refined path, (T, 2), followed instead) and
    how many of its steps were executed."""

    model_state: Any = None
    plan: tuple[int, ...] = ()
    executed: int = 0
    path: np.ndarray | None = None
    #: the critic's recurrent state after the executed steps (None without a critic)
    critic_state: Any = None


@dataclass
class PlannerStats:
    """What a :class:`PathPlanner` did over its life: decisions, plans (and how many of them
    the safety layer forced early) and the planning time, s."""

    decisions: int = 0
    plans: int = 0
    vetoed: int = 0
    planning_time: float = 0.0
    times: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, float | int]:
        """The counts, and the plans' median and the decisions' mean planning time, ms."""
        return {
            "decisions": self.decisions,
            "plans": self.plans,
            "vetoed": self.vetoed,
            "median_plan_ms": 1e3 * float(np.median(self.times)) if self.times else 0.0,
            "ms_per_decision": 1e3 * self.planning_time / max(self.decisions, 1),
        }


def score_candidates(
    candidates: Candidates,
    snapshot: CrowdSnapshot,
    to_go: np.ndarray,
    config: PlannerConfig,
    weights: np.ndarray = DEFAULT_WEIGHTS,
    params: FeatureParams | None = None,
) -> np.ndarray:
    """(K,) each candidate's expert-style cost: w . F(P), plus for a path that has not
    arrived ``to_go_weight`` x the cost of walking its free-path distance ``to_go`` (K,) to the
    goal at its end point's goal and obstacle terms (the goal term integrated: w1 d^2 /
    (2 goal_scale)), plus ``collision_penalty`` for a predicted collision."""
    p = params or FeatureParams()
    w = check_weights(weights)
    cost = candidates.counts @ w
    ends = candidates.ends
    f_end = point_features(snapshot, ends, 0.0, p)
    d = np.where(candidates.success, 0.0, to_go)
    rest = w[0] * d * d / (2 * p.goal_scale) + w[2] * f_end[:, 2] * d
    s = config.scoring
    return cost + s.to_go_weight * rest + s.collision_penalty * candidates.collided


def selection_scores(
    config: PlannerConfig,
    collided: np.ndarray,
    cost: np.ndarray | None = None,
    critic_logits: np.ndarray | None = None,
) -> np.ndarray:
    """(K,) what :class:`PathPlanner` takes the argmin of, by ``scoring.selection``:
    ``'cost'`` the :func:`score_candidates` ``cost`` (K,) as it is; ``'critic'`` -log D =
    softplus(-logit) of the critic's ``critic_logits`` (K,) plus ``collision_penalty`` for a
    predicted ``collided`` (K,); ``'both'`` ``cost`` + ``critic_weight`` x -log D (the
    penalty is already in the cost).

    :raises ValueError: the mode's inputs are missing.
    """
    s = config.scoring
    need = {"cost": ("cost",), "critic": ("critic_logits",), "both": ("cost", "critic_logits")}
    given = {"cost": cost, "critic_logits": critic_logits}
    missing = [k for k in need[s.selection] if given[k] is None]
    if missing:
        raise ValueError(f"selection={s.selection!r} needs {missing}")
    if s.selection == "cost":
        assert cost is not None
        return cost
    assert critic_logits is not None
    neg_log_d = np.logaddexp(0.0, -np.asarray(critic_logits, dtype=np.float64))
    if s.selection == "critic":
        return neg_log_d + s.collision_penalty * np.asarray(collided)
    assert cost is not None
    return cost + s.critic_weight * neg_log_d


class PathPlanner:
    """A generator (any :class:`~seqgail_algo.common.scoring.ActionScorer`) planning whole
    paths on the predicted crowd, with SB3's ``predict``; see the module doc.

    :param model: the trained generator (SeqGAIL, BC-LSTM, BC, GAIL).
    :param env: the (wrapped) CrowdNav env it acts in: one env, not a vector env (the
        planner reads the map and the people the robot sees from it, as the expert does).
    :param config: the settings (:class:`~seqgail_algo.planner.config.PlannerConfig`);
        ``**settings`` override its fields by name.
    :param weights: the cost weights candidates are scored by (default: the expert's).
    :param critic: the sequence critic (:func:`~seqgail_algo.planner.critic.train_critic`)
        that ``scoring.selection`` ``'critic'`` / ``'both'`` rank by; only with those.
    :param seed: base seed of the sampling (with the scenario seed and the step: a plan is a
        function of the state it starts from).
    """

    def __init__(
        self,
        model: Any,
        env: gym.Env,
        config: PlannerConfig | None = None,
        weights: np.ndarray = DEFAULT_WEIGHTS,
        seed: int = 0,
        params: FeatureParams | None = None,
        critic: SequenceCritic | None = None,
        **settings: Any,
    ) -> None:
        scorer = scorer_of(model)
        if scorer is None:
            raise TypeError(
                f"PathPlanner needs a learner with scored_step (the ActionScorer protocol: "
                f"SeqGAIL, BC, GAIL), got {type(model).__name__}"
            )
        self.model: ActionScorer = scorer
        self.env = env
        base = config or PlannerConfig()
        self.config = base.replace(**settings) if settings else base
        selection = self.config.scoring.selection
        if (selection == "cost") != (critic is None):
            raise ValueError(
                f"selection={selection!r} "
                + (
                    "ignores the critic: pass selection='critic' or 'both', or no critic"
                    if critic is not None
                    else "ranks by a critic: pass critic=train_critic(model, env) (seqgail_algo."
                    "planner.train_critic)"
                )
            )
        self.critic = critic
        self.weights = check_weights(weights)
        self.seed = int(seed)
        self.params = params or FeatureParams()
        r = self.config.replanning
        self.shield = SafetyShield.for_env(env, r.shield_margin, r.shield_lookahead)
        self.stats = PlannerStats()

    def predict(
        self,
        observation: Any,
        state: PlanState | None = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, PlanState]:
        """The next move and the next :class:`PlanState` (pass it back at the next step).

        A plan is deterministic for a given env state and ``seed`` whatever
        ``deterministic`` says: its sampling is what makes it a planner."""
        vec = np.asarray(self.shield.vector_of(observation))
        if vec.ndim != 1:
            raise ValueError(
                f"PathPlanner acts in one env: observation must be one flat observation (or "
                f"a dict of one), got shape {vec.shape}"
            )
        if state is None or (episode_start is not None and np.any(episode_start)):
            state = PlanState()
        safe = self.shield.safe_masks(vec)[0]
        plan, executed, path = state.plan, state.executed, state.path
        critic_state = state.critic_state
        if self.critic is not None and critic_state is None:
            critic_state = self.critic.initial_state()
        due = executed >= min(self.config.replanning.replan_every, len(plan))
        move = None if due else self._move(plan[executed], path, vec, safe)
        vetoed = move is not None and not safe[move[1]]
        if due or vetoed:
            plan, path = self._plan(state.model_state, critic_state)
            executed, move = 0, None
            self.stats.vetoed += vetoed
        _, model_state = self.model.scored_step(
            _batch(observation), state.model_state, np.zeros(1, dtype=bool)
        )
        self.stats.decisions += 1
        action = (move or self._move(plan[executed], path, vec, safe))[0]
        if self.critic is not None:
            critic_state = self.critic.step(_batch(observation), np.array([action]), critic_state)
        next_state = PlanState(model_state, plan, executed + 1, path, critic_state)
        return np.asarray(action), next_state

    def _move(
        self, planned: int, path: np.ndarray | None, vec: np.ndarray, safe: np.ndarray
    ) -> tuple[int, int]:
        """(the move to make, the move the plan asks for before the layer): the candidate's
        own move, or with a refined ``path`` the allowed move nearest the point one step
        ahead on it (the expert's rule), made the nearest safe one."""
        if path is None:
            return planned, planned
        u = unwrapped_crowdnav(self.env)
        target = point_along(path, u.robot_position, u.config.robot_speed * u.config.dt)
        d = np.linalg.norm(u.candidate_points() - target, axis=1)
        allowed = self.shield.allowed(vec)[0]
        wanted = int(np.argmin(np.where(allowed, d, np.inf))) if allowed.any() else planned
        return int(np.argmin(np.where(safe, d, np.inf))) if safe.any() else planned, wanted

    def _plan(
        self, model_state: Any, critic_state: Any = None
    ) -> tuple[tuple[int, ...], np.ndarray | None]:
        """The best candidate's moves from the robot's state now (and its refined path)."""
        t0 = time.perf_counter()
        u = unwrapped_crowdnav(self.env)
        s = self.config.sampling
        snapshot = CrowdSnapshot.from_env(self.env)
        world = predicted_world(snapshot, u.scenario, u.config, u.horizon, u.step_count)
        seq = np.random.SeedSequence([self.seed, int(u.scenario.seed), int(u.step_count)])
        cands = sample_candidates(
            world,
            self.model,
            model_state,
            (u.robot_position, u.last_displacement, u.step_count),
            s.n_candidates,
            s.plan_horizon,
            np.random.default_rng(seq),
            self.shield,
            s.temperature,
            s.greedy_candidate,
            self.params,
            record_observations=self.critic is not None,
        )
        best = int(np.argmin(self._scores(cands, snapshot, critic_state)))
        moves = cands.actions[best, : max(int(cands.n_steps[best]), 1)]
        if moves[0] < 0:  # no move at all (the episode's last step): stay
            moves = np.array([len(world.lattice) - 1])
        path = self._refined(cands, best, snapshot, seq)
        elapsed = time.perf_counter() - t0
        self.stats.plans += 1
        self.stats.planning_time += elapsed
        self.stats.times.append(elapsed)
        return tuple(int(a) for a in moves), path

    def _refined(
        self, cands: Candidates, best: int, snapshot: CrowdSnapshot, seq: np.random.SeedSequence
    ) -> np.ndarray | None:
        """The path to follow instead of the chosen candidate's moves (None: its moves): the
        candidate-seeded RRT*'s (``rrt_samples``) and/or the shortcut one (``refine``)."""
        r = self.config.refinement
        path = None
        if r.rrt_samples:
            found = seeded_rrtstar(cands, snapshot, r, self.weights, seq, self.params)
            path = found.path if found.reached_goal else None
        if r.refine:
            if path is None:  # the chosen candidate's own positions
                path = cands.positions[best, : int(cands.n_steps[best]) + 1]
            path = shortcut(snapshot, path, weights=self.weights, params=self.params)[0]
        return path

    def _scores(self, cands: Candidates, snapshot: CrowdSnapshot, critic_state: Any) -> np.ndarray:
        """(K,) the candidates' :func:`selection_scores` (lower is better)."""
        cost = None
        if self.config.scoring.selection != "critic":
            field_: GoalDistanceField = unwrapped_crowdnav(self.env).world.goal_distance
            cost = score_candidates(
                cands, snapshot, field_(cands.ends), self.config, self.weights, self.params
            )
        logits = None
        if self.critic is not None:
            logits = self.critic.candidate_logits(cands, critic_state)
        return selection_scores(self.config, cands.collided, cost, logits)


def candidate_resampler(
    cands: Candidates, refinement: Refinement, bounds: np.ndarray
) -> Callable[[np.random.Generator, np.ndarray], None]:
    """The ``resample`` hook of :func:`crowdnav_env.planning.rrtstar.plan` that replaces a
    share ``rrt_bias`` of the samples by points of the candidates that did not collide (all
    of them when every one did), each moved by Gaussian noise of std ``rrt_jitter`` and kept
    in ``bounds`` (x0, y0, x1, y1)."""
    keep = ~np.asarray(cands.collided, dtype=bool)
    rows = np.flatnonzero(keep) if keep.any() else np.arange(len(keep))
    points = np.concatenate([cands.positions[k, 1 : int(cands.n_steps[k]) + 1] for k in rows])
    x0, y0, x1, y1 = (float(v) for v in bounds)

    def near_candidates(rng: np.random.Generator, samples: np.ndarray) -> None:
        chosen = rng.random(len(samples)) < refinement.rrt_bias
        if chosen.any() and len(points):
            at = points[rng.integers(len(points), size=int(chosen.sum()))]
            noisy = at + refinement.rrt_jitter * rng.standard_normal(at.shape)
            samples[chosen] = np.clip(noisy, [x0, y0], [x1, y1])

    return near_candidates


def seeded_rrtstar(
    cands: Candidates,
    snapshot: CrowdSnapshot,
    refinement: Refinement,
    weights: np.ndarray,
    seq: np.random.SeedSequence,
    params: FeatureParams | None = None,
) -> Plan:
    """An RRT* (:func:`crowdnav_env.planning.rrtstar.plan`, the expert's planner and cost)
    of ``rrt_samples`` samples, some drawn near the candidates (:func:`candidate_resampler`),
    from a child of ``seq``'s stream; deterministic for ``seq``."""
    hook = candidate_resampler(cands, refinement, snapshot.bounds)
    config = RRTStarConfig(n_samples=refinement.rrt_samples)
    # A child of the plan's seed: never the stream an RRT* expert seeded alike would draw from
    # (the benchmark's reference expert uses SeedSequence([seed, scenario, step]) itself).
    seed = int(np.random.SeedSequence(seq.entropy, spawn_key=(1,)).generate_state(1)[0])
    start = cands.positions[0, 0]  # every candidate starts at the robot
    return rrt_plan(snapshot, start, config, weights, seed, params, hook)


def _batch(observation: Any) -> Any:
    """One observation as a batch of one (a dict's entries each)."""
    if isinstance(observation, dict):
        return {k: np.asarray(v)[None] for k, v in observation.items()}
    return np.asarray(observation)[None]
