"""The command line's cheap promises: ``--version``, bad arguments rejected before torch
loads, help texts generated from the registries, rates that never read 0.0 per second, and
the kernel-cache check."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import seqgail_algo
from crowdnav_env._version import __version__ as env_version
from seqgail_algo.cli.demos import rate_text
from seqgail_algo.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
ROOM = "crowdnav/room/rrtstar-v0"


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"crowdnav {seqgail_algo.__version__}"
    assert seqgail_algo.__version__ == env_version


#: Bad arguments of the learning commands and the error each gives, before torch loads.
BAD = [
    (["train", "bc", "--demos", ROOM, "--budget", "bc_epoch=1", "--out", "{tmp}"], "valid:"),
    (["train", "bc", "--demos", ROOM, "--preset", "huge", "--out", "{tmp}"], "unknown preset"),
    (["train", "gail", "--out", "{tmp}"], "gail learns from demonstrations"),
    (["evaluate", "{tmp}/none.zip", "--set", "room"], "no model file"),
    (["evaluate", "{tmp}", "--set", "mall"], "unknown test set 'mall'"),
    (["evaluate", "{tmp}", "--set", "room", "--episodes", "0"], "episodes must be an int"),
    (["evaluate", "crowdnav/room/nope"], "no shipped model 'crowdnav/room/nope'"),
    (["evaluate", "{tmp}/none.zip"], "give the test set (--set)"),
    (["train", "bc", "--demos", ROOM, "--slim", "--out", "{tmp}"], "--slim is for SeqGAIL"),
    (["benchmark", "--sets", "mall", "--out", "{tmp}"], "unknown test set 'mall'"),
    (["benchmark", "--episodes", "0", "--out", "{tmp}"], "episodes must be an int"),
    (["benchmark", "--methods", "nope", "--out", "{tmp}"], "unknown method"),
    (["benchmark", "--budget", "bc_epoch=1", "--out", "{tmp}"], "unknown budget key"),
    (
        ["tune", "seqgail", "--demos", ROOM, "--search-space", "{tmp}/no.json", "--out", "{tmp}"],
        "cannot read the search space",
    ),
]


def test_bad_arguments_are_rejected_before_torch_loads(tmp_path):
    """Each in a fresh interpreter: exit code 2, the message, and neither torch nor ray
    imported (one subprocess for all, to keep it cheap)."""
    cases = [([a.replace("{tmp}", str(tmp_path)) for a in argv], m) for argv, m in BAD]
    code = (
        "import contextlib, io, sys\n"
        "from seqgail_algo.cli import main\n"
        f"for argv, message in {cases!r}:\n"
        "    err = io.StringIO()\n"
        "    with contextlib.redirect_stderr(err):\n"
        "        assert main(argv) == 2, argv\n"
        "    assert message in err.getvalue(), (argv, err.getvalue())\n"
        "    loaded = [m for m in ('torch', 'ray') if m in sys.modules]\n"
        "    assert not loaded, (argv, loaded)\n"
    )
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, timeout=300)


def test_models_list_prints_the_shipped_models_without_torch():
    code = (
        "import sys\n"
        "from seqgail_algo.cli import main\n"
        "assert main(['models', 'list']) == 0\n"
        "assert 'torch' not in sys.modules\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, check=True, timeout=300, capture_output=True
    ).stdout.decode()
    for name in ("crowdnav/room/seqgail", "crowdnav/corridor/bc-lstm"):
        assert f"{name}  (SeqGAIL, 0.3" in out, out
    assert "crowdnav train seqgail --demos crowdnav/room/rrtstar-v0 --seed 0" in out
    assert "crowdnav evaluate crowdnav/room/seqgail --episodes 100 --plan" in out


def test_help_texts_come_from_the_registries(capsys):
    from seqgail_algo.benchmark.sets import TEST_SETS
    from seqgail_algo.benchmark.trainers import TRAINERS

    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert all(name in text for name in TEST_SETS) and "highway" in text
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for meaning in {t.steps_help for t in TRAINERS.values()}:
        assert text.count(f": {meaning};") + text.count(f": {meaning}.") == 1, meaning


@pytest.mark.parametrize(
    ("count", "seconds", "text"),
    [(1, 37.0, "37.0 s per episode"), (30, 10.0, "3.0 episodes/s"), (0, 1.0, "no episodes")],
)
def test_rates_never_read_zero_per_second(count, seconds, text):
    assert rate_text(count, seconds, "episode") == text


def test_kernel_cache_check(tmp_path, monkeypatch):
    """A cache folder without the kernels' index files is cold; the repository's, after the
    kernels ran, warm."""
    import gymnasium as gym
    from numba.core.config import CACHE_DIR  # noqa: F401  (numba's config loads)

    from crowdnav_env.kernel_cache import FIRST_STEP_MODULES, _cached_index_paths, kernels_cold

    env = gym.make("CrowdNav-v0")
    env.reset(seed=0)
    env.step(int(env.unwrapped.action_masks().nonzero()[0][0]))
    assert not kernels_cold()
    assert all(_cached_index_paths(m) for m in FIRST_STEP_MODULES)
    monkeypatch.setattr("os.path.exists", lambda p: False)
    assert kernels_cold()
