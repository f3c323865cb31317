"""Counter-based random numbers (SplitMix64), for bit-for-bit determinism and SIMD.

numpy's global generator inside numba is per-thread state, so results would depend on how
threads pick up work. Here a draw is a pure function of a key and a counter: the swarm update
hashes (key of this swarm and iteration, index of the coordinate), so the numbers depend only on
the seed, whichever thread runs the swarm, and a loop over particles vectorises. SplitMix64
(Steele, Lea & Flood 2014; the seeding generator of xoshiro and of Java's SplittableRandom)
passes BigCrush; its finaliser is a few integer operations.
"""

import numpy as np

from gpso.core.jit import kernel

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53
_S32 = np.uint64(32)
_LOW32 = np.uint64(0xFFFFFFFF)
_INV32 = 1.0 / 4294967296.0  # 2**-32


@kernel(inline=True)
def mix64(z):
    """The SplitMix64 finaliser: a bijective avalanche hash of one uint64."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@kernel
def derive_seed(seed, a, b):
    """A stream seed from a parent seed and two stream ids (e.g. iteration, particle)."""
    z = mix64(np.uint64(seed) ^ (np.uint64(a) * _GAMMA))
    return mix64(z ^ (np.uint64(b) * _M1 + _GAMMA))


@kernel(inline=True)
def counter(key, index):
    """The hash input of draw ``index`` of stream ``key``; draw index + 1's is this + ``STEP``,
    so a loop over consecutive draws adds instead of multiplying (a 64-bit multiply less per
    draw in the swarm update)."""
    return key + index * _GAMMA


#: The hash input's step from one draw to the next (``counter``).
STEP = _GAMMA


@kernel(inline=True)
def pair_at(c):
    """Two floats in [0, 1) with 32-bit resolution from one hash: the halves of the draw whose
    hash input is ``c`` (``counter``). PSO's r1, r2 need no more resolution, and one hash
    instead of two halves the cost of the swarm update."""
    z = mix64(c)
    return np.float64(z >> _S32) * _INV32, np.float64(z & _LOW32) * _INV32


@kernel(inline=True)
def uniform(key, index):
    """The ``index``-th float in [0, 1) of the stream ``key`` (both uint64)."""
    return np.float64(mix64(counter(key, index)) >> _S11) * _INV53


def stream_seed(seed, a, b):
    """``derive_seed`` for Python callers: takes and returns ``np.uint64`` (numba would box a
    uint64 result as a Python int, which it then refuses above 2**63 as an argument)."""
    return np.uint64(derive_seed(np.uint64(seed), np.uint64(a), np.uint64(b)))
