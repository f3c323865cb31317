"""Counter-based random numbers (SplitMix64) with explicit state, for bit-for-bit determinism.

numpy's global generator inside numba is per-thread state, so results would depend on how
threads pick up work. Here every swarm owns a one-word state array, seeded by hashing
(seed, stream ids); the numbers a swarm draws depend only on its own seed, whichever thread runs
it. SplitMix64 (Steele, Lea & Flood 2014; the seeding generator of xoshiro and of Java's
SplittableRandom) passes BigCrush and costs a few integer operations per draw.
"""

import numpy as np
from numba import njit

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@njit(cache=True, nogil=True)
def mix64(z):
    """The SplitMix64 finaliser: a bijective avalanche hash of one uint64."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, nogil=True)
def derive_seed(seed, a, b):
    """A stream seed from a parent seed and two stream ids (e.g. iteration, particle)."""
    z = mix64(np.uint64(seed) ^ (np.uint64(a) * _GAMMA))
    return mix64(z ^ (np.uint64(b) * _M1 + _GAMMA))


@njit(cache=True, nogil=True)
def next_uniform(state):
    """A float in [0, 1) from the one-element uint64 ``state``, which it advances."""
    state[0] += _GAMMA
    return np.float64(mix64(state[0]) >> _S11) * _INV53


def stream_seed(seed, a, b):
    """``derive_seed`` for Python callers: takes and returns ``np.uint64`` (numba would box a
    uint64 result as a Python int, which it then refuses above 2**63 as an argument)."""
    return np.uint64(derive_seed(np.uint64(seed), np.uint64(a), np.uint64(b)))
