"""Every ```python block of the README and of docs/ runs as written, in a fresh interpreter.

Each block is one test: it runs as ``python -c BLOCK`` in a subprocess whose current folder
is a temporary one (a block may write files there) with one torch thread. A block that is not
meant to run (a shell session, a signature, an excerpt) uses another fence: ```text,
```bash, ```console. The examples keep their budgets tiny, so the whole set stays a few
minutes on 2 cores.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FENCE = re.compile(r"^```python\n(.*?)^```", flags=re.S | re.M)
TIMEOUT_S = 600


def doc_files() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def python_blocks() -> list[tuple[str, str]]:
    """(``file:line``, code) of every ```python block."""
    blocks = []
    for path in doc_files():
        text = path.read_text()
        for match in FENCE.finditer(text):
            line = text[: match.start()].count("\n") + 1
            blocks.append((f"{path.relative_to(ROOT)}:{line}", match.group(1)))
    return blocks


BLOCKS = python_blocks()


def test_the_docs_have_python_blocks():
    files = {where.split(":")[0] for where, _ in BLOCKS}
    assert "README.md" in files and len(BLOCKS) >= 10, sorted(files)


def _needs(code: str) -> list[str]:
    """The optional packages a block needs (it is skipped without them)."""
    needs = []
    if "seqgail_algo" in code or "stable_baselines3" in code:
        needs.append("torch")
    if "crowdnav_highway" in code or "highway-" in code:
        needs.append("highway_env")
    return needs


@pytest.mark.docs
@pytest.mark.parametrize(("where", "code"), BLOCKS, ids=[where for where, _ in BLOCKS])
def test_python_block_runs(where, code, tmp_path):
    for module in _needs(code):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"{where} needs {module}")
    env = dict(os.environ)
    env.update(
        OMP_NUM_THREADS="1",  # torch's intra-op threads: one, as the test processes use
        MKL_NUM_THREADS="1",
        MPLBACKEND="Agg",
        SDL_VIDEODRIVER="dummy",
        MINARI_DATASETS_PATH=str(tmp_path / "minari"),  # nothing written to ~/.minari
        PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH", "")])),
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert result.returncode == 0, f"{where} failed:\n{result.stderr[-3000:]}"
