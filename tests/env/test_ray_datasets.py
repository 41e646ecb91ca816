"""Demonstration generation on a real local Ray cluster (``backend="ray"``), against the local
backend: the same dataset episode for episode, resume, a killed worker retried, errors.

Run inside a loopback-only namespace on the project's machines: ``make test``, or
``scripts/loopback python -m pytest -m ray tests/env/test_ray_datasets.py``.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from test_datasets import (  # isolated_paths: the same autouse fixture
    GEN,
    _assert_same,
    _stop_after_first_new_chunk,
    isolated_paths,  # noqa: F401
)

from crowdnav_env.agents.demonstrators import DEMONSTRATORS, GoalSeekingDemonstrator
from crowdnav_env.datasets import (
    GenerationInterrupted,
    dataset_info,
    generate_demonstrations,
    load_demonstrations,
)
from crowdnav_parallel import ray_backend
from seqgail_algo.cli.main import main

pytestmark = [pytest.mark.ray, pytest.mark.xdist_group("ray")]

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def local_reference(tmp_path_factory) -> Path:
    """The local backend's dataset of GEN (1 process)."""
    root = tmp_path_factory.mktemp("local")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        return generate_demonstrations(**GEN, out=root, dataset_id="local/circle/gs-v0")


def test_ray_dataset_is_the_local_one(ray_cluster, local_reference):
    events: list[dict] = []
    path = generate_demonstrations(
        **GEN, workers=2, backend="ray", dataset_id="ray/circle/gs-v0", on_chunk=events.append
    )
    ds = load_demonstrations(path, verify="full")
    _assert_same(ds, load_demonstrations(local_reference))
    assert sorted((e["start"], e["stop"]) for e in events) == [(s, s + 1) for s in range(6)]
    assert all(e["pid"] != os.getpid() for e in events)  # played in Ray workers
    assert dataset_info(ds)["arguments"]["backend"] == "ray"
    assert not (path.parent.parent / ".crowdnav-work").exists()


def test_interrupted_ray_driver_resumes(ray_cluster, local_reference):
    gen = {**GEN, "dataset_id": "ray/circle/resume-v0"}
    with pytest.raises(GenerationInterrupted):
        generate_demonstrations(
            **gen, workers=1, backend="ray", on_chunk=_stop_after_first_new_chunk
        )
    with pytest.raises(FileNotFoundError):
        load_demonstrations(gen["dataset_id"])
    events: list[dict] = []
    path = generate_demonstrations(**gen, workers=2, backend="ray", on_chunk=events.append)
    reused = [(e["start"], e["stop"]) for e in events if e["reused"]]
    assert reused == [(0, 1)] and sum(not e["reused"] for e in events) == 5
    _assert_same(load_demonstrations(path), load_demonstrations(local_reference))
    # And a generation interrupted on one backend resumes on the other.
    with pytest.raises(GenerationInterrupted):
        generate_demonstrations(
            **{**gen, "dataset_id": "mixed/circle/gs-v0"},
            backend="ray",
            workers=1,
            on_chunk=_stop_after_first_new_chunk,
        )
    events.clear()
    path = generate_demonstrations(
        **{**gen, "dataset_id": "mixed/circle/gs-v0"}, on_chunk=events.append
    )
    assert [e["reused"] for e in events] == [True] + [False] * 5
    _assert_same(load_demonstrations(path), load_demonstrations(local_reference))


class SlowLoggedGoalSeeker(GoalSeekingDemonstrator):
    """Goal-seeking that appends ``"<pid> <seed>"`` to ``log`` as each episode starts and
    pauses ``pause`` s there: a test can see which process plays what, and catch it mid-chunk.
    Its episodes are goal-seeking's."""

    def __init__(self, log: str = "", pause: float = 0.0) -> None:
        super().__init__()
        self.log, self.pause = log, pause

    def reset(self, env) -> None:
        super().reset(env)
        seed = env.unwrapped.scenario.seed
        with open(self.log, "a") as f:
            f.write(f"{os.getpid()} {seed}\n")
        time.sleep(self.pause)


def _log_lines(log: Path) -> list[tuple[int, int]]:
    if not log.exists():
        return []
    return [tuple(map(int, line.split())) for line in log.read_text().splitlines()]  # type: ignore[misc]


def test_killed_worker_is_retried_and_the_dataset_is_the_same(
    ray_cluster, local_reference, tmp_path
):
    ray_cluster.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    DEMONSTRATORS["slow-goal-seeking"] = SlowLoggedGoalSeeker
    log = tmp_path / "episodes.log"
    killed: list[int] = []

    def kill_first_chunk_mid_way() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            lines = _log_lines(log)
            if lines:  # a worker started the first episode of its chunk: 2 more to go
                pid = lines[0][0]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            time.sleep(0.005)

    killer = threading.Thread(target=kill_first_chunk_mid_way)
    events: list[dict] = []
    try:
        killer.start()
        path = generate_demonstrations(
            **{**GEN, "policy": "slow-goal-seeking"},
            policy_kwargs={"log": str(log), "pause": 0.3},
            chunk_size=3,
            workers=1,
            backend="ray",
            dataset_id="ray/circle/killed-v0",
            on_chunk=events.append,
        )
    finally:
        killer.join()
        del DEMONSTRATORS["slow-goal-seeking"]
    assert len(killed) == 1, "the worker was never seen playing"
    lines = _log_lines(log)
    # Killed during its chunk's first episode (of 3); the chunk was played again, from its
    # first seed, by another worker process, then the second chunk.
    assert [seed for _, seed in lines] == [0, 0, 1, 2, 3, 4, 5]
    assert lines[0][0] == killed[0] and killed[0] not in {pid for pid, _ in lines[1:]}
    assert killed[0] not in {e["pid"] for e in events}
    assert sorted((e["start"], e["stop"]) for e in events) == [(0, 3), (3, 6)]
    _assert_same(load_demonstrations(path), load_demonstrations(local_reference))


# ------------------------------------------------------------------ the command line
def _crowdnav(*argv: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    code = "import sys; from seqgail_algo.cli.main import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run(
        [sys.executable, "-c", code, *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=REPO,
    )


def test_cli_starts_a_local_cluster(tmp_path, local_reference):
    """The command as a user runs it: its own local Ray instance, started and stopped."""
    pytest.importorskip("ray", reason="the ray extra is not installed")
    from crowdnav_parallel.ray_backend import loopback_problem

    problem = loopback_problem()
    if problem:
        pytest.fail(problem)
    r = _crowdnav(
        "demos", "generate", "--scenario", "circle_crossing", "--episodes", "6",
        "--policy", "goal-seeking", "--workers", "2", "--backend", "ray",
        "--out", str(tmp_path), "--id", "cli/circle/gs-v0", "--no-progress",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "wrote cli/circle/gs-v0: 6 episodes" in r.stdout
    ds = load_demonstrations(tmp_path / "cli/circle/gs-v0")
    _assert_same(ds, load_demonstrations(local_reference))
    assert dataset_info(ds)["command"].endswith("--backend ray")


def test_unreachable_address_is_one_error_line(tmp_path, capsys):
    pytest.importorskip("ray", reason="the ray extra is not installed")
    started = time.monotonic()
    argv = ["demos", "generate", "--scenario", "circle_crossing", "--episodes", "2"]
    argv += ["--policy", "goal-seeking", "--backend", "ray", "--address", "127.0.0.1:9"]
    argv += ["--out", str(tmp_path), "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("crowdnav: error: cannot reach a Ray cluster")
    assert "ray start --head" in err[0]
    assert time.monotonic() - started < 30


def test_address_needs_the_ray_backend(tmp_path, capsys):
    argv = ["demos", "generate", "--episodes", "2", "--policy", "goal-seeking"]
    argv += ["--address", "auto", "--out", str(tmp_path), "--no-progress"]
    assert main(argv) == 2
    assert "needs backend='ray'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="unknown backend"):
        generate_demonstrations(**GEN, backend="dask")
    with pytest.raises(ValueError, match="workers must be an int"):
        generate_demonstrations(**GEN, workers=None)


def test_missing_ray_is_one_error_line(tmp_path):
    """Without ray installed (hidden from this interpreter), one line with the fix."""
    code = (
        "import sys; sys.modules['ray'] = None\n"
        "from seqgail_algo.cli.main import main\n"
        "sys.exit(main(sys.argv[1:]))"
    )
    argv = ["demos", "generate", "--episodes", "2", "--policy", "goal-seeking"]
    argv += ["--backend", "ray", "--out", str(tmp_path), "--no-progress"]
    r = subprocess.run(
        [sys.executable, "-c", code, *argv],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        cwd=REPO,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("crowdnav: error: the Ray backend needs ray")
    assert "pip install 'crowdnav-seqgail[ray]'" in lines[0]


def test_nothing_imports_ray_unless_asked(tmp_path):
    code = (
        "import sys\n"
        "import crowdnav_env, seqgail_algo\n"
        "from seqgail_algo.cli.main import main\n"
        "from crowdnav_env.datasets import generate_demonstrations\n"
        "generate_demonstrations('circle_crossing', 2, policy='goal-seeking', "
        f"out={str(tmp_path)!r}, progress=False)\n"
        "assert 'ray' not in sys.modules, 'ray was imported'\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        cwd=REPO,
    )
    assert r.returncode == 0, r.stderr


def _outside_interface(argv: list[str]) -> list[str]:
    """``argv`` in a new network namespace whose loopback also holds 10.200.0.1, the default
    route's source (where Ray's defaults take that address and bind every interface), when
    this process may make one (root); else ``argv`` as it is."""
    if shutil.which("unshare") is None or subprocess.run(["unshare", "-n", "true"]).returncode:
        return argv
    setup = (
        "ip link set lo up && ip addr add 10.200.0.1/32 dev lo && "
        'ip route add default dev lo src 10.200.0.1 && exec "$@"'
    )
    return ["unshare", "-n", "sh", "-c", setup, "outside", *argv]


def test_the_clis_local_ray_is_loopback_only_without_a_dashboard(tmp_path):
    """``--backend ray`` without ``--address``: a new local instance (another process, not
    the tests' cluster), its node on 127.0.0.1 and no dashboard."""
    argv = [sys.executable, "-m", "seqgail_algo.cli.main", "demos", "generate"]
    argv += ["--scenario", "circle_crossing", "--episodes", "1", "--policy", "goal-seeking"]
    argv += ["--backend", "ray", "--workers", "1", "--out", str(tmp_path), "--no-progress"]
    env = {k: v for k, v in os.environ.items() if k != ray_backend.LOCAL_ONLY_ENV}
    env["MINARI_DATASETS_PATH"] = str(tmp_path)
    run = subprocess.run(
        _outside_interface(argv), capture_output=True, text=True, env=env, cwd=REPO, timeout=300
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert "crowdnav: Ray: a local instance on 127.0.0.1, no dashboard\n" in run.stderr
