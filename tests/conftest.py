"""Shared fixtures of the CrowdNav test suite.

Headless rendering back-ends are selected before anything imports pygame or matplotlib.
"""

from __future__ import annotations

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"
os.environ["MPLBACKEND"] = "Agg"
# A local Ray is loopback-only (crowdnav_parallel.ray_backend.LOCAL_ONLY_ENV; read when ray
# is imported, which a test module may do before the Ray fixture starts it).
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")

import gymnasium as gym
import pytest
from hypothesis import settings

import crowdnav_env  # noqa: F401  (registers the ids)

# Property tests: no deadline (xdist workers share 2 cores); CROWDNAV_HYPOTHESIS=thorough
# runs many more examples.
settings.register_profile("default", deadline=None, max_examples=150)
settings.register_profile("thorough", deadline=None, max_examples=4000)
settings.load_profile(os.environ.get("CROWDNAV_HYPOTHESIS", "default"))


@pytest.fixture(scope="session", autouse=True)
def one_torch_thread():
    """One torch thread per test process: with pytest-xdist on 2 shared cores torch's
    default of 2 threads per process makes small models tens of times slower."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture
def make_env():
    """Factory ``make_env(env_id="CrowdNav-v0", **options)``; every env is closed afterwards."""
    envs: list[gym.Env] = []

    def factory(env_id: str = "CrowdNav-v0", **options):
        env = gym.make(env_id, **options)
        envs.append(env)
        return env

    yield factory
    for env in envs:
        env.close()


@pytest.fixture
def small_env(make_env):
    """A reset ``CrowdNav-v0`` with three people (scenario seed 3)."""
    env = make_env("CrowdNav-v0", n_humans=3)
    env.reset(seed=0, options={"scenario_seed": 3})
    return env


@pytest.fixture(scope="session")
def ray_cluster():
    """A real local Ray cluster of 2 CPUs for the session (the tests marked ``ray``, one
    xdist group); skipped only when ray is not installed."""
    pytest.importorskip("ray", reason="the ray extra is not installed")
    from crowdnav_parallel.ray_backend import loopback_problem, ray_session

    problem = loopback_problem()
    if problem:
        pytest.fail(problem)

    with ray_session(num_cpus=2) as ray:
        yield ray
