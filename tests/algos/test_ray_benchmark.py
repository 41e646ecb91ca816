"""``crowdnav benchmark --backend ray`` on a real local Ray cluster: the local backend's report
and metrics, resume, and the demonstration generation as a task the learners wait on.

Run inside a loopback-only namespace on the project's machines: ``make test``, or
``scripts/loopback python -m pytest -m ray tests/algos/test_ray_benchmark.py``.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import signal
import threading
import time
from pathlib import Path

import pytest
from test_benchmark import TINY, _rows, _without_wall

from seqgail_algo.cli.main import main

pytestmark = [pytest.mark.ray, pytest.mark.xdist_group("ray")]

#: TINY with BC-LSTM as a job of its own: SeqGAIL's task waits on its result.
RAY_TINY = [*TINY[2:], "--methods", "straight,bc-lstm,seqgail", "--no-figures"]
assert TINY[:2] == ["--methods", "straight,seqgail,seqgail+plan"]

#: Report lines that hold wall-clock times, the command and the backend.
_VARYING = re.compile(r"^(`crowdnav|\| workers \||\| this run \||\| all jobs' time)")


def _stable_report(out: Path) -> list[str]:
    """report.md without wall-clock times: the lines above, and the cells of the table columns
    headed by a time (wall / path, train time, eval time)."""
    kept: list[str] = []
    timed: list[int] = []
    for line in (out / "report.md").read_text().splitlines():
        if _VARYING.match(line):
            continue
        if not line.startswith("|"):
            timed = []
        else:
            cells = line.strip("|").split("|")
            if not timed and any(_TIME_HEADER.search(c) for c in cells):
                timed = [i for i, c in enumerate(cells) if _TIME_HEADER.search(c)]
            line = "|".join("<time>" if i in timed else c for i, c in enumerate(cells))
        kept.append(line)
    return kept


_TIME_HEADER = re.compile(r"wall|time \(s\)|time per job")


def _run(*argv: str) -> tuple[int, str]:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["benchmark", *argv])
    return code, buf.getvalue()


@pytest.fixture(scope="module")
def local_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bench") / "local"
    code, printed = _run(*RAY_TINY, "--workers", "1", "--out", str(out))
    assert code == 0, printed
    return out


def test_ray_report_is_the_local_one_and_resumes(ray_cluster, local_run, tmp_path):
    out = tmp_path / "ray"
    code, printed = _run(*RAY_TINY, "--backend", "ray", "--workers", "2", "--out", str(out))
    assert code == 0, printed
    assert "4 jobs run, 0 already finished, 0 failed" in printed
    assert _without_wall(_rows(out)) == _without_wall(_rows(local_run))
    assert _stable_report(out) == _stable_report(local_run)
    assert "Ray tasks" in (out / "report.md").read_text()
    # Rerun: every job finished, nothing rewritten.
    files = sorted((out / "jobs").rglob("metrics.json")) + sorted((out / "jobs").rglob("*.zip"))
    before = {p: p.stat().st_mtime_ns for p in files}
    code, printed = _run(*RAY_TINY, "--backend", "ray", "--out", str(out))
    assert code == 0 and "0 jobs run, 4 already finished" in printed
    assert {p: p.stat().st_mtime_ns for p in files} == before


def _task_pids(title: bytes) -> list[int]:
    """Processes whose title (``ray::<function>`` while a task runs) starts with ``title``."""
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    if f.read().startswith(title):
                        pids.append(int(entry))
            except OSError:
                continue
    return pids


def test_killed_job_worker_is_retried_and_the_report_is_the_same(ray_cluster, local_run, tmp_path):
    """SIGKILL the worker of the first job (the expert's runs: every other job waits on it)
    while it runs; Ray retries it elsewhere and the results are the local backend's."""
    killed: list[int] = []

    def kill_first_job() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            for pid in _task_pids(b"ray::run_job_safely"):
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                break
            time.sleep(0.005)

    killer = threading.Thread(target=kill_first_job)
    killer.start()
    out = tmp_path / "ray"
    try:
        code, printed = _run(*RAY_TINY, "--backend", "ray", "--out", str(out))
    finally:
        killer.join()
    assert code == 0, printed
    assert len(killed) == 1, "no job task was seen running"
    pids = {json.loads(p.read_text())["summary"]["pid"] for p in out.rglob("metrics.json")}
    assert killed[0] not in pids  # its job finished in another worker
    assert _without_wall(_rows(out)) == _without_wall(_rows(local_run))
    assert _stable_report(out) == _stable_report(local_run)


def test_interrupted_ray_driver_resumes(ray_cluster, local_run, tmp_path):
    """The driver stops after the first job (an error in its ``on_done``); the running tasks
    are cancelled, and a rerun runs only the unfinished jobs, to the local backend's results."""
    from seqgail_algo.benchmark import PRESETS, parse_budget
    from seqgail_algo.benchmark.jobs import plan_jobs
    from seqgail_algo.benchmark.methods import get_methods
    from seqgail_algo.benchmark.runner import run_jobs
    from seqgail_algo.benchmark.sets import TEST_SETS

    items = [TINY[i + 1] for i, flag in enumerate(TINY) if flag == "--budget"]
    budget = parse_budget(items, PRESETS["quick"]["budget"])
    room = TEST_SETS["room"]
    jobs = plan_jobs(get_methods(["straight", "bc-lstm", "seqgail"]), [room], [0])
    out = tmp_path / "ray"

    def stop(job, summary) -> None:
        raise RuntimeError(f"driver stopped after {job.key}")

    with pytest.raises(RuntimeError, match="driver stopped after expert/room"):
        run_jobs(jobs, out, budget, room.seeds(2), progress=False, on_done=stop, backend="ray")
    assert (out / "jobs/room/expert/metrics.json").is_file()
    assert not (out / "jobs/room/seqgail/seed0/metrics.json").exists()
    code, printed = _run(*RAY_TINY, "--backend", "ray", "--out", str(out))
    assert code == 0, printed
    ran, skipped = map(int, re.search(r"(\d+) jobs run, (\d+) already finished", printed).groups())
    assert skipped >= 1 and ran >= 1 and ran + skipped == 4
    assert _without_wall(_rows(out)) == _without_wall(_rows(local_run))
    assert _stable_report(out) == _stable_report(local_run)


def test_ray_generates_the_demonstrations_the_learners_wait_on(ray_cluster, tmp_path, monkeypatch):
    from crowdnav_env.datasets import load_demonstrations
    from seqgail_algo.benchmark.data import CACHE_VARIABLE, cached_id
    from seqgail_algo.benchmark.sets import TEST_SETS

    argv = ["--methods", "bc", "--sets", "corridor", "--episodes", "1", "--no-progress"]
    argv += ["--no-figures", "--budget", "demo_episodes=3", "--budget", "bc.n_epochs=1"]
    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "ray-cache"))
    code, printed = _run(*argv, "--backend", "ray", "--out", str(tmp_path / "ray"))
    assert code == 0, printed
    folder = tmp_path / "ray-cache" / cached_id(TEST_SETS["corridor"], 3)
    assert load_demonstrations(str(folder)).total_episodes == 3
    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "local-cache"))
    code, printed = _run(*argv, "--workers", "1", "--out", str(tmp_path / "local"))
    assert code == 0, printed
    assert _without_wall(_rows(tmp_path / "ray")) == _without_wall(_rows(tmp_path / "local"))


def test_benchmark_address_needs_the_ray_backend(tmp_path, capsys):
    assert main(["benchmark", *TINY, "--address", "auto", "--out", str(tmp_path)]) == 2
    assert "needs backend='ray'" in capsys.readouterr().err
