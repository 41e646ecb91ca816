"""Installing like a library: the wheel carries the shipped datasets and trained models, the
env needs no learner dependency, and without the ``algos`` extra the learners name its install
command.

The wheel is built offline from a copy of the sources (``pip wheel --no-deps
--no-build-isolation``, the installed setuptools), so the checkout gets no ``build/`` folder.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from crowdnav_env.datasets import layout

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("crowdnav_env", "crowdnav_highway", "crowdnav_parallel", "seqgail_algo")


def _shipped_files() -> list[str]:
    """The shipped datasets' and trained models' files, as wheel paths
    (``crowdnav_env/demos/...``, ``seqgail_algo/models/...``)."""
    folders = (ROOT / "crowdnav_env" / "demos", ROOT / "seqgail_algo" / "models")
    return sorted(
        p.relative_to(ROOT).as_posix()
        for folder in folders
        for p in folder.rglob("*")
        if p.is_file() and not p.name.startswith(".") and p.suffix != ".pyc"
    )


def test_shipped_models_are_package_data():
    files = _shipped_files()
    assert "seqgail_algo/models/manifest.json" in files
    for set_name in ("open", "room", "dense", "corridor"):
        for learner in ("seqgail", "bc-lstm"):
            for suffix in (".zip", ".json"):
                assert f"seqgail_algo/models/crowdnav/{set_name}/{learner}{suffix}" in files


def test_shipped_datasets_are_package_data():
    assert layout.DEMOS_DIR == ROOT / "crowdnav_env" / "demos"
    assert (ROOT / "demos").resolve() == layout.DEMOS_DIR  # the root's link
    files = _shipped_files()
    for dataset_id in ("circle_crossing", "room", "dense_crossing", "corridor"):
        for name in ("main_data.hdf5", "metadata.json"):
            assert f"crowdnav_env/demos/crowdnav/{dataset_id}/rrtstar-v0/data/{name}" in files


def test_wheel_holds_the_shipped_datasets(tmp_path):
    pytest.importorskip("setuptools")
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".*")
    for package in PACKAGES:
        shutil.copytree(ROOT / package, src / package, ignore=ignore)
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
    subprocess.run([*cmd, "-w", str(tmp_path / "wheels"), str(src)], check=True, timeout=300)
    (wheel,) = (tmp_path / "wheels").glob("crowdnav_seqgail-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        metadata = next(n for n in names if n.endswith(".dist-info/METADATA"))
        requires = [
            line.split(":", 1)[1].strip()
            for line in z.read(metadata).decode().splitlines()
            if line.startswith("Requires-Dist:")
        ]
    missing = [f for f in _shipped_files() if f not in names]
    assert not missing, f"the wheel lacks {missing}"
    assert "crowdnav_env/__init__.py" in names and "seqgail_algo/cli/__init__.py" in names
    # torch and SB3 only with the algos extra (and so with all)
    for dep in ("torch", "stable-baselines3", "sb3-contrib"):
        (line,) = [r for r in requires if r.startswith(dep)]
        assert line.endswith('extra == "algos"'), line
    assert any(r.startswith("crowdnav-seqgail[") and "algos" in r for r in requires)


#: Runs with torch, SB3 and sb3-contrib hidden (``sys.modules[name] = None``: imports fail).
_WITHOUT_ALGOS = """
import sys
for name in ("torch", "stable_baselines3", "sb3_contrib"):
    sys.modules[name] = None
"""


def _run_without_algos(code: str, tmp_path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", _WITHOUT_ALGOS + code],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


def test_learner_commands_name_the_algos_extra(tmp_path):
    code = (
        "from seqgail_algo.cli import main\n"
        "argv = ['train', 'seqgail', '--demos', 'crowdnav/room/rrtstar-v0', '--timesteps', '8',"
        " '--out', 'm']\n"
        "assert main(argv) == 2\n"
        "assert main(['benchmark', '--preset', 'quick', '--out', 'r']) == 2\n"
        "from seqgail_algo.common.algos import AlgosNotInstalled\n"
        "try:\n"
        "    from seqgail_algo import SeqGAIL\n"
        "except AlgosNotInstalled as e:\n"
        "    print('api:', e)\n"
    )
    out = _run_without_algos(code, tmp_path)
    assert out.returncode == 0, out.stderr
    hint = "pip install 'crowdnav-seqgail[algos]'"
    lines = [line for line in out.stderr.splitlines() if line.startswith("crowdnav: error:")]
    assert len(lines) == 2 and all(hint in line for line in lines), out.stderr
    assert "api:" in out.stdout and hint in out.stdout
    assert not (tmp_path / "m").exists() and not (tmp_path / "r").exists()


def test_env_and_datasets_need_no_learner_dependency(tmp_path):
    code = (
        "import gymnasium as gym\n"
        "import crowdnav_env\n"
        "from crowdnav_env.datasets import load_demonstrations\n"
        "env = gym.make('CrowdNav-v0')\n"
        "env.reset(seed=0)\n"
        "env.step(env.action_space.n - 1)\n"
        "print(load_demonstrations('crowdnav/room/rrtstar-v0').total_episodes)\n"
    )
    out = _run_without_algos(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["200"]


def test_a_missing_render_extra_is_one_line(tmp_path):
    """``crowdnav render`` without pygame says which extra to install, with no traceback."""
    code = (
        "import sys\n"
        "sys.modules['pygame'] = None\n"
        "from seqgail_algo.cli.main import main\n"
        "assert main(['render', 'goal-seeking', '--out', 'x.gif']) == 2\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert out.stderr.startswith("crowdnav: error:") and "[render]" in out.stderr, out.stderr
    assert "Traceback" not in out.stderr
