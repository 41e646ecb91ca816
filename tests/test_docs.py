"""The docs match the code: README option table, the env docstring's doctest, the example."""

from __future__ import annotations

import doctest
import subprocess
import sys
from pathlib import Path

import crowdnav_env.env
from crowdnav_env.config import options_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_readme_option_table_is_the_config_table():
    readme = (ROOT / "README.md").read_text()
    assert options_markdown() in readme, (
        "README's option table is stale: regenerate it with `python -m crowdnav_env.config`"
    )


def test_env_docstring_doctest_passes():
    result = doctest.testmod(crowdnav_env.env, verbose=False)
    assert result.attempted > 0
    assert result.failed == 0


def test_quickstart_example_runs():
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "quickstart.py")],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    assert "episode metrics" in out.stdout and "batch: obs (10000, 83)" in out.stdout
