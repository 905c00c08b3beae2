"""The measurement noise of the compiled loop: standard normal draws whose generator state the
loop holds itself.

The stream is the one numba's ``np.random.seed(seed)`` then ``np.random.standard_normal()``
gives, which is NumPy's legacy ``np.random.RandomState(seed).standard_normal()``: the 32-bit
Mersenne Twister MT19937 seeded by ``init_genrand(seed)``, 53-bit doubles from two 32-bit words,
and Marsaglia's polar method, which makes normals in pairs and keeps the second for the next
draw. ``tests/test_noise.py`` checks it against NumPy's, bit for bit. Each run's generator starts
from :func:`kernel_seed` of the run's seed.

Why not numba's own generator: its state is the executing thread's, reached through an
out-of-line call at every draw. Here the state is the run's own arrays, and the normals are
drawn :data:`BLOCK` at a time by a tight loop (:func:`_fill`, entered once per :data:`BLOCK`
draws), which the loop's
inlined :func:`standard_normal` hands out in order, so a sample reads one number where it used
to run the polar method's rejection loop, its log and its square root in the middle of its own
chain. A loop of 2·10⁷ draws costs 19 ns per draw instead of 39 on this project's 2-core
machine, a noisy FOFA sample about 35 ns less (docs/performance.md, "Noise"), and a run's noise
no longer depends on which thread runs it, nor on what that thread drew before.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

__all__ = ["STATE_WORDS", "BLOCK", "kernel_seed", "seeded", "standard_normal"]


def kernel_seed(seed: int | None) -> int:
    """The 32-bit seed of the loop's generator, from the user's seed via numpy's SeedSequence
    (so that any non-negative integer works and nearby seeds give unrelated streams); remembered
    per seed (a SeedSequence costs more than a short run's other preparations)."""
    if seed is None:  # a fresh entropy draw: nothing to remember
        return _kernel_seed(None)
    return _kernel_seed_of(int(seed))


def _kernel_seed(seed: int | None) -> int:
    return int(np.random.SeedSequence(seed).generate_state(1, dtype=np.uint32)[0])


_kernel_seed_of = functools.lru_cache(maxsize=4096)(_kernel_seed)


#: MT19937's state: 624 32-bit words.
_N, _M = 624, 397
_INDEX, _HAS_SPARE, _POS = _N, _N + 1, _N + 2
#: Length of a generator state (:func:`seeded`): the 624 words, the index of the next word,
#: whether a normal of the last pair is kept, and the position of the next normal in the block.
STATE_WORDS = _N + 3
#: Normals drawn at a time into the block (:func:`standard_normal` hands them out in order).
BLOCK = 64


@njit(cache=True)
def seeded(seed, draws=True):
    """A generator state for ``seed`` (its low 32 bits, as ``np.random.seed`` takes it):
    (words, block), ``block`` the float64 array of the next :data:`BLOCK` normals and, last,
    the kept normal of the polar method's last pair. ``draws`` False (a noise-free run, which
    never draws): two empty arrays, without the 624 words' initialisation."""
    if not draws:
        return np.empty(0, dtype=np.uint32), np.empty(0)
    state = np.empty(STATE_WORDS, dtype=np.uint32)
    s = np.uint32(seed & 0xFFFFFFFF)
    for pos in range(_N):  # init_genrand
        state[pos] = s
        s = np.uint32(np.uint32(1812433253) * (s ^ (s >> np.uint32(30))) + np.uint32(pos + 1))
    state[_INDEX] = _N  # the first word twists
    state[_HAS_SPARE] = 0
    state[_POS] = BLOCK  # the first normal fills the block
    return state, np.zeros(BLOCK + 1)


@njit(cache=True)
def _twist(state):
    """MT19937's next 624 words, in place (once per 624 words)."""
    upper, lower, matrix = np.uint32(0x80000000), np.uint32(0x7FFFFFFF), np.uint32(0x9908B0DF)
    one, zero = np.uint32(1), np.uint32(0)
    for i in range(_N - _M):
        y = (state[i] & upper) | (state[i + 1] & lower)
        state[i] = state[i + _M] ^ (y >> one) ^ (matrix if y & one else zero)
    for i in range(_N - _M, _N - 1):
        y = (state[i] & upper) | (state[i + 1] & lower)
        state[i] = state[i + _M - _N] ^ (y >> one) ^ (matrix if y & one else zero)
    y = (state[_N - 1] & upper) | (state[0] & lower)
    state[_N - 1] = state[_M - 1] ^ (y >> one) ^ (matrix if y & one else zero)


@njit(cache=True)
def _word(state):
    """The next tempered 32-bit word."""
    i = state[_INDEX]
    if i >= _N:
        _twist(state)
        i = np.uint32(0)
    y = state[i]
    state[_INDEX] = i + np.uint32(1)
    y ^= y >> np.uint32(11)
    y ^= (y << np.uint32(7)) & np.uint32(0x9D2C5680)
    y ^= (y << np.uint32(15)) & np.uint32(0xEFC60000)
    y ^= y >> np.uint32(18)
    return y


@njit(cache=True)
def _double(state):
    """A double uniform on [0, 1), 53 bits from two words."""
    a = _word(state) >> np.uint32(5)
    b = _word(state) >> np.uint32(6)
    return (float(a) * 67108864.0 + float(b)) / 9007199254740992.0


@njit(cache=True)
def _fill(state, block):
    """The next :data:`BLOCK` normals of the stream into ``block`` (the polar method, the kept
    normal of a pair in ``block[BLOCK]``)."""
    for k in range(BLOCK):
        if state[_HAS_SPARE]:
            state[_HAS_SPARE] = 0
            block[k] = block[BLOCK]
            continue
        while True:  # a point in the unit disc
            x1 = 2.0 * _double(state) - 1.0
            x2 = 2.0 * _double(state) - 1.0
            r2 = x1 * x1 + x2 * x2
            if r2 < 1.0 and r2 != 0.0:
                break
        f = math.sqrt(-2.0 * math.log(r2) / r2)
        block[BLOCK] = f * x1
        state[_HAS_SPARE] = 1
        block[k] = f * x2


@njit(forceinline=True)
def standard_normal(state, block):
    """The next standard normal of the generator (``state``, ``block`` from :func:`seeded`)."""
    p = state[_POS]
    if p >= BLOCK:
        _fill(state, block)
        p = np.uint32(0)
    state[_POS] = p + np.uint32(1)
    return block[p]
