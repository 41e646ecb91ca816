"""The docs match the code: option and settings tables, docstring doctests, the examples."""

from __future__ import annotations

import doctest
import subprocess
import sys
from pathlib import Path

import crowdnav_env.env
from crowdnav_env.config import options_markdown
from seqgail_algo.bc import config as bc_config
from seqgail_algo.bc.config import BCConfig
from seqgail_algo.common import config as learner_config
from seqgail_algo.dagger import config as dagger_config
from seqgail_algo.dagger.config import DAggerConfig
from seqgail_algo.fcn import config as fcn_config
from seqgail_algo.fcn.config import FCNConfig
from seqgail_algo.gail import config as gail_config
from seqgail_algo.gail.config import GAILConfig
from seqgail_algo.models import markdown as shipped_models_markdown
from seqgail_algo.planner.config import PlannerConfig
from seqgail_algo.seqgail import config as seqgail_config
from seqgail_algo.seqgail.config import SeqGAILConfig

ROOT = Path(__file__).resolve().parents[1]


def test_environment_page_option_table_is_the_config_table():
    page = (ROOT / "docs" / "environment.md").read_text()
    assert options_markdown() in page, (
        "docs/environment.md's option table is stale: regenerate it with "
        "`python -m crowdnav_env.config`"
    )


def test_seqgail_settings_table_is_the_config_table():
    page = (ROOT / "docs" / "seqgail.md").read_text()
    assert SeqGAILConfig.markdown() in page, (
        "docs/seqgail.md's settings table is stale: regenerate it with "
        "`python -m seqgail_algo.seqgail.config`"
    )


def test_bc_settings_table_is_the_config_table():
    page = (ROOT / "docs" / "learners.md").read_text()
    assert BCConfig.markdown() in page, (
        "docs/learners.md's BC table is stale: regenerate it with "
        "`python -m seqgail_algo.bc.config`"
    )


def test_dagger_settings_table_is_the_config_table():
    page = (ROOT / "docs" / "learners.md").read_text()
    assert DAggerConfig.markdown() in page, (
        "docs/learners.md's DAgger table is stale: regenerate it with "
        "`python -m seqgail_algo.dagger.config`"
    )


def test_gail_settings_table_is_the_config_table():
    page = (ROOT / "docs" / "learners.md").read_text()
    assert GAILConfig.markdown() in page, (
        "docs/learners.md's GAIL table is stale: regenerate it with "
        "`python -m seqgail_algo.gail.config`"
    )


def test_fcn_settings_table_is_the_config_table():
    page = (ROOT / "docs" / "learners.md").read_text()
    assert FCNConfig.markdown() in page, (
        "docs/learners.md's FCN table is stale: regenerate it with "
        "`python -m seqgail_algo.fcn.config`"
    )


def test_planner_settings_table_is_the_config_table():
    page = (ROOT / "docs" / "planner.md").read_text()
    assert PlannerConfig.markdown() in page, (
        "docs/planner.md's settings table is stale: regenerate it with "
        "`python -m seqgail_algo.planner.config`"
    )


def test_scan_fcn_settings_table_is_the_config_table():
    from seqgail_algo.fcn.config import ScanFCNConfig

    page = (ROOT / "docs" / "upo.md").read_text()
    assert ScanFCNConfig.markdown() in page, (
        "docs/upo.md's table of our FCN's settings is stale: regenerate it with "
        "`python -m seqgail_algo.fcn.config`"
    )


def test_shipped_models_table_is_the_manifest_table():
    page = (ROOT / "docs" / "saving.md").read_text()
    assert shipped_models_markdown() in page, (
        "docs/saving.md's shipped models table is stale: regenerate it with "
        "`python -m seqgail_algo.models`"
    )


def test_learner_config_doctests_pass():
    configs = (learner_config, seqgail_config, bc_config, dagger_config, gail_config, fcn_config)
    for module in configs:
        result = doctest.testmod(module, verbose=False)
        assert result.attempted > 0 and result.failed == 0, module.__name__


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


def test_safety_dagger_and_scan_fcn_docstring_doctests_pass():
    import crowdnav_env.safety
    import seqgail_algo.dagger.dagger
    import seqgail_algo.fcn.scan_fcn

    modules = (crowdnav_env.safety, seqgail_algo.dagger.dagger, seqgail_algo.fcn.scan_fcn)
    for module in modules:
        result = doctest.testmod(module, verbose=False)
        assert result.attempted > 0 and result.failed == 0, module.__name__
