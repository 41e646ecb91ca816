"""numpy's ``PCG64`` in compiled code: a scenario's generator without a Python object.

A scenario's draws come from ``np.random.default_rng(np.random.SeedSequence([seed, key]))``
(:func:`~crowdnav_env.scenarios.seeds.seeded_generator`). Kernels that generate scenarios in
batch (a vector env's resets) make the same stream here: the state is four uint64 words
(``state`` high and low, ``inc`` high and low), seeded from the seed sequence's first four
uint64 words as numpy's ``pcg64_set_seed`` does (``srandom``: ``inc = 2 * initseq + 1``, one
step, ``state += initstate``, one step), stepped by the 128-bit LCG and read out by
XSL-RR; doubles are ``(next64 >> 11) * 2**-53``, as ``Generator.random`` makes them. The
tests compare states and draws with numpy's own ``PCG64``.
"""

from __future__ import annotations

import numpy as np

from crowdnav_env.geometry_kernels import inline, jit
from crowdnav_env.scenarios.seeds import mix_entropy

#: PCG's default 128-bit multiplier, high and low words.
_MULT_HI = np.uint64(2549297995355413924)
_MULT_LO = np.uint64(4865540595714422341)
_MASK32 = np.uint64(0xFFFFFFFF)
#: Slots of the (4,) uint64 state.
STATE_HI, STATE_LO, INC_HI, INC_LO = 0, 1, 2, 3


@inline
def _mul64(a, b):
    """The 128-bit product of two uint64 as (high, low)."""
    a_lo, a_hi = a & _MASK32, a >> np.uint64(32)
    b_lo, b_hi = b & _MASK32, b >> np.uint64(32)
    lo_lo = a_lo * b_lo
    hi_lo = a_hi * b_lo
    lo_hi = a_lo * b_hi
    hi_hi = a_hi * b_hi
    cross = (lo_lo >> np.uint64(32)) + (hi_lo & _MASK32) + lo_hi
    high = hi_hi + (hi_lo >> np.uint64(32)) + (cross >> np.uint64(32))
    low = (cross << np.uint64(32)) | (lo_lo & _MASK32)
    return high, low


@inline
def _step(state):
    """``state = state * MULT + inc`` (mod 2**128), in place."""
    s_hi, s_lo = state[STATE_HI], state[STATE_LO]
    high, low = _mul64(s_lo, _MULT_LO)
    high += s_lo * _MULT_HI + s_hi * _MULT_LO
    new_lo = low + state[INC_LO]
    carry = np.uint64(1) if new_lo < low else np.uint64(0)
    state[STATE_HI] = high + state[INC_HI] + carry
    state[STATE_LO] = new_lo


@jit
def seed_state(words, state):
    """Seed ``state`` (4,) uint64 from ``words`` (4,) uint64, the seed sequence's
    ``generate_state(4, uint64)``: as numpy's ``PCG64`` seeds itself."""
    init_hi, init_lo = words[0], words[1]
    seq_hi, seq_lo = words[2], words[3]
    state[STATE_HI], state[STATE_LO] = np.uint64(0), np.uint64(0)
    state[INC_HI] = (seq_hi << np.uint64(1)) | (seq_lo >> np.uint64(63))
    state[INC_LO] = (seq_lo << np.uint64(1)) | np.uint64(1)
    _step(state)
    lo = state[STATE_LO] + init_lo
    carry = np.uint64(1) if lo < init_lo else np.uint64(0)
    state[STATE_HI] = state[STATE_HI] + init_hi + carry
    state[STATE_LO] = lo
    _step(state)


@inline
def next64(state):
    """The next uint64 of ``state`` (stepped in place)."""
    _step(state)
    hi, lo = state[STATE_HI], state[STATE_LO]
    x = hi ^ lo
    rot = hi >> np.uint64(58)
    return (x >> rot) | (x << ((np.uint64(64) - rot) & np.uint64(63)))


@inline
def next_double(state):
    """The next double in [0, 1), as ``Generator.random()`` draws it."""
    return np.float64(next64(state) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@inline
def uniform(state, low, high):
    """``Generator.uniform(low, high)``: ``low + (high - low) * random()``."""
    return low + (high - low) * next_double(state)


@jit
def fill_doubles(state, out):
    """``out[:] = Generator.random(len(out))``: the next doubles of ``state``."""
    for i in range(out.shape[0]):
        out[i] = next_double(state)


@jit
def entropy_state(entropy, state):
    """Seed ``state`` as ``PCG64(SeedSequence(entropy))`` is seeded: ``entropy`` (E,) uint64,
    the sequence's assembled 32-bit words (:func:`~crowdnav_env.scenarios.seeds.
    entropy_words`)."""
    _, w32 = mix_entropy(entropy, 8)
    words = np.empty(4, dtype=np.uint64)
    for k in range(4):
        words[k] = np.uint64(w32[2 * k]) | (np.uint64(w32[2 * k + 1]) << np.uint64(32))
    seed_state(words, state)


@jit
def seed_words(seed, key, out):
    """The assembled 32-bit words of the entropy ``(seed, key)`` (ints >= 0, as uint64) into
    ``out`` (4,); returns how many (as ``entropy_words`` splits them: one for 0)."""
    n = 0
    for value in (seed, key):
        v = np.uint64(value)
        out[n] = v & _MASK32
        n += 1
        v >>= np.uint64(32)
        while v > np.uint64(0):
            out[n] = v & _MASK32
            n += 1
            v >>= np.uint64(32)
    return n


#: Slots of the (2,) uint64 buffer of a 32-bit half: whether one is held, and its value.
HAS_UINT32, UINTEGER = 0, 1


@inline
def next_uint32(state, half):
    """The next uint32, as numpy's ``PCG64`` gives it to bounded integers: the low half of a
    new 64-bit draw, whose high half is kept in ``half`` (2,) for the next call."""
    if half[HAS_UINT32]:
        half[HAS_UINT32] = np.uint64(0)
        return half[UINTEGER]
    word = next64(state)
    half[HAS_UINT32] = np.uint64(1)
    half[UINTEGER] = word >> np.uint64(32)
    return word & _MASK32


@jit
def integer(state, half, low, high):
    """``Generator.integers(low, high)`` (int64, ``high - low`` < 2**32): Lemire's bounded
    draw from 32-bit halves, as numpy's ``buffered_bounded_lemire_uint32`` makes it (no draw
    when the range holds one value)."""
    span = np.uint64(high - 1 - low)  # numpy's inclusive range
    if span == np.uint64(0):
        return low
    excl = span + np.uint64(1)
    m = next_uint32(state, half) * excl
    leftover = m & _MASK32
    if leftover < excl:
        threshold = (_MASK32 - span) % excl
        while leftover < threshold:
            m = next_uint32(state, half) * excl
            leftover = m & _MASK32
    return low + np.int64(m >> np.uint64(32))


_WORD = (1 << 64) - 1


def state_of(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A numpy PCG64 generator's state as the kernels hold it: ((4,) words, (2,) half)."""
    st = rng.bit_generator.state
    if st["bit_generator"] != "PCG64":
        raise TypeError(
            f"scenarios made in compiled code draw from a PCG64 generator (make_scenario's), "
            f"got {st['bit_generator']}"
        )
    s, inc = int(st["state"]["state"]), int(st["state"]["inc"])
    words = np.array([s >> 64, s & _WORD, inc >> 64, inc & _WORD], dtype=np.uint64)
    return words, np.array([st["has_uint32"], st["uinteger"]], dtype=np.uint64)


def set_state(rng: np.random.Generator, words: np.ndarray, half: np.ndarray) -> None:
    """Hand ``words`` and ``half`` (stepped by a kernel) back to ``rng``."""
    w = [int(v) for v in words]
    rng.bit_generator.state = {
        "bit_generator": "PCG64",
        "state": {"state": (w[0] << 64) | w[1], "inc": (w[2] << 64) | w[3]},
        "has_uint32": int(half[HAS_UINT32]),
        "uinteger": int(half[UINTEGER]),
    }
