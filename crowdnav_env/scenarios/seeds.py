"""Seeding a scenario's generator: ``np.random.default_rng(np.random.SeedSequence(words))``
bit for bit, in about 12 us instead of 28.

numpy's ``SeedSequence`` mixes its entropy and hashes out the bit generator's state in
Python-level Cython loops (16 us to build, 8 us for ``generate_state``). Here the same mixing
(Melissa O'Neill's ``seed_seq`` variant numpy implements: ``mix_entropy`` and
``generate_state``) runs in one compiled call, and ``PCG64`` takes the result through
numpy's ``ISeedSequence`` interface. The tests check the pools, states and draws against
numpy's own ``SeedSequence`` on 414 entropies.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.random.bit_generator import ISeedSequence

from crowdnav_env.geometry_kernels import jit

_MASK32 = 0xFFFFFFFF


@jit
def _hashmix(value, hash_const):
    """numpy's ``hashmix`` on uint32 values held in uint64 (``hash_const`` (1,) updated)."""
    m = np.uint64(0xFFFFFFFF)
    value = (value ^ hash_const[0]) & m
    hash_const[0] = (hash_const[0] * np.uint64(0x931E8875)) & m
    value = (value * hash_const[0]) & m
    return value ^ (value >> np.uint64(16))


@jit
def _mix(x, y):
    m = np.uint64(0xFFFFFFFF)
    result = (np.uint64(0xCA01F9DD) * x - np.uint64(0x4973F715) * y) & m
    return result ^ (result >> np.uint64(16))


@jit
def generate_words(pool, n_words32):
    """``SeedSequence.generate_state``'s first ``n_words32`` uint32 words from a mixed
    ``pool``."""
    m = np.uint64(0xFFFFFFFF)
    out = np.empty(n_words32, dtype=np.uint32)
    hash_const = np.uint64(0x8B51F9DD)
    for i in range(n_words32):
        value = (pool[i % pool.shape[0]] ^ hash_const) & m
        hash_const = (hash_const * np.uint64(0x58F38DED)) & m
        value = (value * hash_const) & m
        out[i] = np.uint32(value ^ (value >> np.uint64(16)))
    return out


@jit
def mix_entropy(entropy, n_words32):
    """The pool (4,) of uint32 values that ``SeedSequence`` mixes from ``entropy`` (its
    assembled uint32 words, no spawn key; held in uint64) and the first ``n_words32``
    uint32 words its ``generate_state`` gives."""
    pool = np.zeros(4, dtype=np.uint64)
    hash_const = np.array([0x43B0D7E5], dtype=np.uint64)
    n = entropy.shape[0]
    for i in range(4):
        pool[i] = _hashmix(entropy[i] if i < n else np.uint64(0), hash_const)
    for i_src in range(4):
        for i_dst in range(4):
            if i_src != i_dst:
                pool[i_dst] = _mix(pool[i_dst], _hashmix(pool[i_src], hash_const))
    for i_src in range(4, n):
        for i_dst in range(4):
            pool[i_dst] = _mix(pool[i_dst], _hashmix(entropy[i_src], hash_const))
    return pool, generate_words(pool, n_words32)


def entropy_words(entropy: tuple[int, ...]) -> np.ndarray:
    """``SeedSequence``'s assembled entropy of a sequence of ints >= 0: each int's 32-bit
    words, least significant first (one word for 0), as uint64."""
    words = []
    for n in entropy:
        if n < 0:
            raise ValueError(f"entropy must be >= 0, got {n}")
        words.append(n & _MASK32)
        n >>= 32
        while n > 0:
            words.append(n & _MASK32)
            n >>= 32
    return np.array(words, dtype=np.uint64)


class MixedSeed(ISeedSequence):
    """A seed sequence of fixed entropy (no spawning): what a bit generator reads of
    ``np.random.SeedSequence(list(entropy))``, computed in compiled code.

    :param entropy: ints >= 0.
    """

    def __init__(self, *entropy: int) -> None:
        self.entropy = entropy
        # PCG64 asks for 4 uint64 words: made with the pool, in the same call.
        self.pool, self._first = mix_entropy(entropy_words(entropy), 8)

    def generate_state(self, n_words: int, dtype: Any = np.uint32) -> np.ndarray:
        """``n_words`` words of ``dtype`` (uint32 or uint64), as ``SeedSequence`` gives."""
        dt = np.dtype(dtype)
        if dt not in (np.dtype(np.uint32), np.dtype(np.uint64)):
            raise ValueError("only uint32 and uint64 are supported")
        per = 2 if dt == np.dtype(np.uint64) else 1
        n = int(n_words) * per
        words = self._first[:n].copy() if n <= len(self._first) else generate_words(self.pool, n)
        return words.view(np.uint64) if per == 2 else words


def seeded_generator(*entropy: int) -> np.random.Generator:
    """``np.random.default_rng(np.random.SeedSequence(list(entropy)))``, bit for bit
    (a PCG64 generator; little-endian machines, as numpy's own word order)."""
    return np.random.Generator(np.random.PCG64(MixedSeed(*entropy)))  # type: ignore[arg-type]
