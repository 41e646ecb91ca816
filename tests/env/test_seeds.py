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


def test_compiled_pcg64_equals_numpys_pcg64():
    """The compiled generator's seeded state and doubles equal numpy's PCG64 seeded by the
    same SeedSequence (the scenarios' generator)."""
    from crowdnav_env.scenarios import pcg64
    from crowdnav_env.scenarios.seeds import entropy_words

    for entropy in _entropies():
        ref = np.random.PCG64(np.random.SeedSequence(list(entropy)))
        state = np.zeros(4, dtype=np.uint64)
        pcg64.entropy_state(entropy_words(entropy), state)
        want = ref.state["state"]
        assert (int(state[0]) << 64 | int(state[1])) == want["state"], entropy
        assert (int(state[2]) << 64 | int(state[3])) == want["inc"], entropy
        got = np.empty(257)
        pcg64.fill_doubles(state, got)
        np.testing.assert_array_equal(got, np.random.Generator(ref).random(257), str(entropy))


def test_seed_words_split_a_seed_and_key_as_seed_sequence_does():
    from crowdnav_env.scenarios import pcg64
    from crowdnav_env.scenarios.seeds import entropy_words

    out = np.zeros(4, dtype=np.uint64)
    for seed in (0, 1, 2**32 - 1, 2**32, 2**40 + 3, 2**63 - 1):
        for family in ("circle_crossing", "square_crossing", "room"):
            key = _family_key(family)
            n = pcg64.seed_words(seed, key, out)
            np.testing.assert_array_equal(out[:n], entropy_words((seed, key)))


def test_compiled_bounded_integers_equal_numpys_with_doubles_between():
    """``pcg64.integer`` draws what ``Generator.integers`` draws (Lemire's method on buffered
    32-bit halves, rejections included), interleaved with doubles; ``state_of`` and
    ``set_state`` carry a generator's state, half-word included, there and back."""
    from crowdnav_env.scenarios import pcg64

    ranges = np.random.default_rng(5)
    for seed in range(60):
        rng = seeded_generator(seed, _family_key("room"))
        rng.integers(0, 3)  # a buffered half to start from (as the mixed family leaves)
        ref = np.random.Generator(np.random.PCG64())
        ref.bit_generator.state = rng.bit_generator.state
        words, half = pcg64.state_of(rng)
        one = np.empty(1)
        for k in range(40):
            low = int(ranges.integers(-5, 10))
            span = int(ranges.integers(1, 5)) if k % 5 else int(ranges.integers(1, 2**32))
            assert pcg64.integer(words, half, low, low + span) == ref.integers(low, low + span)
            if k % 3 == 0:
                pcg64.fill_doubles(words, one)
                assert one[0] == ref.random()
        pcg64.set_state(rng, words, half)
        assert rng.bit_generator.state == ref.bit_generator.state
    with pytest.raises(TypeError, match="PCG64"):
        pcg64.state_of(np.random.Generator(np.random.MT19937(1)))
