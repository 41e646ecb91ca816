"""The local backend's worker processes end with it: SIGTERM to the driver stops them."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

WORKER = """
import os, time

def sleep_and_tell(seconds, folder):
    open(os.path.join(folder, str(os.getpid())), "w").close()
    time.sleep(seconds)
"""

DRIVER = """
import sys
sys.path.insert(0, {here!r})
from sleeper import sleep_and_tell
from crowdnav_parallel.processes import LocalBackend

LocalBackend(2).run(sleep_and_tell, [120, 120], lambda task, result: None, args=({pids!r},))
"""


def _alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "State:\tZ" not in status  # a zombie has ended


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_sigterm_to_the_driver_stops_its_workers(tmp_path: Path) -> None:
    (tmp_path / "sleeper.py").write_text(WORKER)
    pids = tmp_path / "pids"
    pids.mkdir()
    script = textwrap.dedent(DRIVER.format(here=str(tmp_path), pids=str(pids)))
    driver = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 120
        while len(list(pids.iterdir())) < 2:
            assert time.monotonic() < deadline, "the workers did not start"
            assert driver.poll() is None, "the driver ended early"
            time.sleep(0.2)
        workers = [int(p.name) for p in pids.iterdir()]
        assert all(_alive(pid) for pid in workers)
        os.kill(driver.pid, signal.SIGTERM)
        code = driver.wait(timeout=60)
        deadline = time.monotonic() + 30
        while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not any(_alive(pid) for pid in workers), "a worker outlived the driver"
        assert code == 128 + signal.SIGTERM  # SystemExit from the handler, after the cleanup
    finally:
        driver.kill()
        driver.wait()
        for p in pids.iterdir():  # nothing left behind, whatever failed
            if _alive(int(p.name)):
                os.kill(int(p.name), signal.SIGKILL)
