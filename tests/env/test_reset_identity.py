"""Resets give bit-identical scenarios, crowd tapes and observations to the recorded ones.

The digests in ``tests/data/reset_digests.json`` were computed by the reset code before it
was made cheaper (issue 15); any change to a random draw, a scenario array, a tape frame or
an observation byte shows here (the shipped datasets depend on them).
"""

from __future__ import annotations

import json

import pytest
from reset_digests import CASES, PATH, digests

EXPECTED = json.loads(PATH.read_text())


@pytest.mark.parametrize(("name", "env_id", "options"), CASES, ids=[c[0] for c in CASES])
def test_reset_outputs_match_recorded_digests(name, env_id, options):
    got = digests(env_id, options)
    want = EXPECTED[name]
    bad = {s: (got[s], want[s]) for s in want if got[s] != want[s]}
    assert not bad, f"{len(bad)} of {len(want)} seeds differ (got, want): {bad}"
