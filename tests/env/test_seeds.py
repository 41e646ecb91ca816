"""The compiled SeedSequence mixing equals numpy's own, pool, words and draws."""

from __future__ import annotations

import numpy as np
import pytest

from crowdnav_env.scenarios.base import _family_key
from crowdnav_env.scenarios.seeds import MixedSeed, seeded_generator


def _entropies() -> list[tuple[int, ...]]:
    rng = np.random.default_rng(3)
    edge = [(0,), (0, 0), (1, 2), (2**32 - 1, 5), (2**32, 7), (2**64 - 1,), (9, 2**70 + 5, 1)]
    random = [tuple(int(x) for x in rng.integers(0, 2**63, size=k)) for k in (1, 2, 3, 5, 9)]
    random += [tuple(int(x) for x in rng.integers(0, 2**63, size=2)) for _ in range(200)]
    seeds = range(0, 10**6, 9973)
    families = [(s, _family_key(f)) for f in ("room", "corridor") for s in seeds]
    return edge + random + families


def test_mixed_seed_equals_numpy_seed_sequence():
    for entropy in _entropies():
        ss, ms = np.random.SeedSequence(list(entropy)), MixedSeed(*entropy)
        np.testing.assert_array_equal(ms.pool, ss.pool, err_msg=str(entropy))
        for n, dtype in ((4, np.uint64), (3, np.uint32), (9, np.uint32), (7, np.uint64)):
            got, want = ms.generate_state(n, dtype), ss.generate_state(n, dtype)
            assert got.dtype == want.dtype
            np.testing.assert_array_equal(got, want, err_msg=f"{entropy} {n} {dtype}")
        a, b = seeded_generator(*entropy), np.random.default_rng(ss)
        np.testing.assert_array_equal(a.random(4), b.random(4))
        assert a.integers(0, 10**9, 3).tolist() == b.integers(0, 10**9, 3).tolist()
        a.bit_generator.advance(-3)  # the scenario samplers rewind their draws
        b.bit_generator.advance(-3)
        assert a.bit_generator.state == b.bit_generator.state


def test_mixed_seed_rejects_what_numpy_rejects():
    with pytest.raises(ValueError, match=">= 0"):
        MixedSeed(-1)
    with pytest.raises(ValueError, match="uint32 and uint64"):
        MixedSeed(1).generate_state(2, np.float64)
