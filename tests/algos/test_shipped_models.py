"""The shipped models (seqgail_algo/models): each loads by name, is a slim file, and plays
the figures its manifest records on the first 20 test scenarios: every model its episodes'
navigation figures (success, collision, steps, path length), and a few (:data:`WITH_EXPERT`)
every figure against the RRT* expert's paths (the expert's runs cost 0.3-1 s a scenario, so
two sets only: the module stays under a minute).

The contract of the figures: evaluation is deterministic given the seeds (the models act
deterministically, the planner's draws and the expert's RRT* are seeded per scenario), so on
the machine that trained the models every episode repeats exactly. Another CPU, BLAS or
torch build may round float32 sums differently, and a different rounding can flip one argmax
(of the model, the planner or the expert) and so change a whole episode. The test therefore
allows :data:`DIFFERING` of the 20 episodes to differ and compares every other one exactly
(success, collision and steps equal; lengths and distances to 1e-6 m), so the recorded
success count holds to within one episode.
"""

from __future__ import annotations

import hashlib
import math
import zipfile

import pytest

from crowdnav_env.evaluation import play
from seqgail_algo.benchmark.commands import evaluation, model_env, model_policy
from seqgail_algo.benchmark.models import read_info, resolve_model_path
from seqgail_algo.benchmark.sets import get_set
from seqgail_algo.models import (
    CHECKED_EPISODES,
    EPISODE_KEYS,
    MODELS_DIR,
    episodes_of,
    figures_of,
    read_manifest,
    shipped_model,
    shipped_names,
)

#: The test sets and learners shipped: every pair.
SETS = ("open", "room", "dense", "corridor")
LEARNERS = ("bc-lstm", "seqgail")
#: Episodes of the 20 that may differ from the record on another machine (see the docstring).
DIFFERING = 1
#: The episode figures that need no expert run, replayed for every model acting by itself
#: (about a second each); the rest (distance metric, feature-count error, against the RRT*
#: expert's path, 0.3-1 s of planning per scenario) only where :data:`WITH_EXPERT` says.
NAVIGATION = ("seed", "success", "collision", "timeout", "steps", "path_length")
#: (name, acting) replayed in full, expert included: the room's models acting by themselves,
#: and planning the room's BC-LSTM and the open crossing's SeqGAIL (the room's SeqGAIL kept its
#: pre-training, BC-LSTM's weights; the planner costs 0.3-0.5 s a path, and the module stays
#: under a minute).
WITH_EXPERT = [
    ("crowdnav/room/bc-lstm", "policy"),
    ("crowdnav/room/seqgail", "policy"),
    ("crowdnav/room/bc-lstm", "plan"),
    ("crowdnav/open/seqgail", "plan"),
]


def test_every_set_and_learner_is_shipped():
    assert shipped_names() == sorted(f"crowdnav/{s}/{lrn}" for s in SETS for lrn in LEARNERS)


@pytest.mark.parametrize("name", sorted(read_manifest()))
def test_each_model_loads_by_name_and_is_slim(name):
    from seqgail_algo import SeqGAIL

    m = shipped_model(name)
    assert m.path.is_file() and m.path.is_relative_to(MODELS_DIR)
    data = m.path.read_bytes()
    assert len(data) == m.entry["bytes"] < 1_000_000
    assert hashlib.sha256(data).hexdigest() == m.entry["sha256"]
    with zipfile.ZipFile(m.path) as z:
        entries = set(z.namelist())
    assert "policy.pth" in entries and "discriminator.pth" not in entries  # a slim save
    info = read_info(m.path)  # the json beside it, as crowdnav train writes
    assert (info.kind, info.seed, info.demos) == (m.learner, m.entry["seed"], m.entry["dataset"])
    assert m.entry["dataset"] == get_set(m.set).demos
    assert m.entry["train_command"].startswith(f"crowdnav train {m.learner} --demos ")
    env = get_set(m.set).make_env()
    model = SeqGAIL.load(name, env=env)
    obs, _ = env.reset(seed=get_set(m.set).seeds(1)[0])
    action, state = model.predict(obs, deterministic=True)
    assert env.unwrapped.action_masks()[int(action)] and state is not None
    for _, n, ev in m.evaluations():
        assert ev["command"].startswith(f"crowdnav evaluate {name} --episodes {n}")
    assert m.figures("policy", CHECKED_EPISODES) is not None


def test_a_name_that_is_not_shipped_lists_the_shipped_ones():
    from seqgail_algo import SeqGAIL

    with pytest.raises(ValueError, match=r"no shipped model 'crowdnav/room/nope'.*crowdnav/room/"):
        SeqGAIL.load("crowdnav/room/nope")


def test_a_shipped_model_of_another_class_is_refused_by_name():
    from seqgail_algo import BC

    with pytest.raises(ValueError, match=r"shipped SeqGAIL model.*SeqGAIL\.load"):
        BC.load("crowdnav/room/seqgail")


def test_a_file_of_that_name_wins_over_the_shipped_model(tmp_path, monkeypatch):
    from seqgail_algo import SeqGAIL

    local = tmp_path / "crowdnav" / "room" / "seqgail.zip"
    local.parent.mkdir(parents=True)
    local.write_bytes(shipped_model("crowdnav/room/bc-lstm").path.read_bytes())
    monkeypatch.chdir(tmp_path)
    mine = SeqGAIL.load("crowdnav/room/seqgail")  # SB3 appends .zip: the local file
    theirs = SeqGAIL.load("crowdnav/room/bc-lstm")
    for a, b in zip(mine.policy.parameters(), theirs.policy.parameters(), strict=True):
        assert (a == b).all()


@pytest.fixture(scope="module")
def expert_cache(tmp_path_factory):
    """The expert's runs, shared by the models of a set (run once per set)."""
    return tmp_path_factory.mktemp("expert")


def _close(a: float, b: float, tol: float) -> bool:
    """``a`` and ``b`` within ``tol`` (absolute; both NaN counts: no success, no time)."""
    return (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-9, abs_tol=tol)


def _same_episode(got: dict, want: dict, keys: tuple[str, ...] = EPISODE_KEYS) -> bool:
    exact = ("seed", "success", "collision", "timeout", "steps")
    return all(got[k] == want[k] if k in exact else _close(got[k], want[k], 1e-6) for k in keys)


def _check_episodes(name: str, got: list[dict], want: list[dict], keys: tuple[str, ...]) -> int:
    """Assert that at most :data:`DIFFERING` episodes differ, and that the success count
    holds to within as many; the number that differ."""
    assert [g["seed"] for g in got] == [w["seed"] for w in want]
    differing = [g["seed"] for g, w in zip(got, want, strict=True) if not _same_episode(g, w, keys)]
    assert len(differing) <= DIFFERING, f"{name}: episodes {differing} differ"
    successes = sum(bool(g["success"]) for g in got)
    assert abs(successes - sum(bool(w["success"]) for w in want)) <= DIFFERING
    return len(differing)


@pytest.mark.parametrize("name", sorted(f"crowdnav/{s}/{lrn}" for s in SETS for lrn in LEARNERS))
def test_every_model_replays_its_episodes_on_20_test_scenarios(name):
    """Acting by itself, without the expert: the navigation figures of each episode."""
    m = shipped_model(name)
    record = m.entry["evaluations"]["policy"][str(CHECKED_EPISODES)]
    path = resolve_model_path(name)
    env = model_env(path, get_set(m.set).env_id)
    policy, _ = model_policy(path, env)
    runs = play(env, policy, get_set(m.set).seeds(CHECKED_EPISODES))
    got = [{"seed": rec.scenario_seed, **rec.metrics} for rec, _, _ in runs]
    _check_episodes(name, got, record["episodes"], NAVIGATION)


@pytest.mark.parametrize(("name", "acting"), WITH_EXPERT, ids=[f"{n}-{a}" for n, a in WITH_EXPERT])
def test_the_recorded_figures_replay_against_the_expert(name, acting, expert_cache):
    """Every recorded figure, the distance metric to the expert's path included."""
    m = shipped_model(name)
    record = m.entry["evaluations"][acting][str(CHECKED_EPISODES)]
    seeds = get_set(m.set).seeds(CHECKED_EPISODES)
    plan: dict | None = {} if acting == "plan" else None
    e = evaluation(name, m.set, seeds, expert_cache, progress_bar=False, plan=plan)
    assert [r["seed"] for r in e.rows] == seeds
    if _check_episodes(f"{name} {acting}", episodes_of(e.rows), record["episodes"], EPISODE_KEYS):
        return  # an episode differs (another machine): the figures may too
    figures = figures_of(e.rows)
    for key, value in record["figures"].items():
        assert _close(figures[key], value, 1e-6), key
