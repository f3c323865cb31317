"""sin/cos and atan2 as inlined, branch-free polynomials, so that loops over particles vectorise.

A follower evaluation makes 20 sin/cos pairs (decoding) and 22 atan2 (smoothness). Through libm
each is an opaque call of 15-20 ns that stops LLVM from vectorising the loop around it (numba's
SVML path needs a patched LLVM that the PyPI wheels do not ship). These versions are plain
arithmetic with selects instead of branches, so a loop over a swarm runs them in SIMD lanes
(about 2 ns per sin/cos pair on AVX2). Coefficients: sin/cos are the classic Cephes minimax
polynomials (Moshier, *Methods and Programs for Mathematical Functions*, 1989); atan is a
polynomial of our own fit (below), so that atan2 needs one division; errors of one or two units
in the last place (tests compare them with numpy).
"""

import numpy as np

from gpso.core.jit import kernel

_TWO_OVER_PI = 0.63661977236758134308
# π/2 in two parts (Cody-Waite, fdlibm's pio2_1 and pio2_1t): the first has 33 significant
# bits, so k·_PIO2_HI is exact and x − k·π/2 keeps full precision for the |x| the planner sees.
_PIO2_HI = 1.57079632673412561417e00
_PIO2_LO = 6.07710050650619224932e-11
_PIO2 = 1.5707963267948966
_PIO4 = 0.7853981633974483
_PI = 3.141592653589793
_MOREBITS = 6.123233995736765886130e-17  # π/2 − fl(π/2)
_TAN_PI8 = 0.41421356237309503  # √2 − 1
#: atan t ≈ t + t z P(z) on |t| ≤ tan(π/8), P's coefficients from z⁰: a least-squares fit of
#: atan t − t at 300 Chebyshev nodes in 60-digit arithmetic (``fit_atan_coefficients`` in
#: tests/planner/test_trig.py derives them again); largest error half a unit in the last place.
#: A polynomial instead of Cephes' rational p/q spares atan2 two of its three divisions.
_ATAN = (
    -0.33333333333325804,
    0.19999999998286655,
    -0.14285714140247133,
    0.111111047237961,
    -0.09090743079215428,
    0.07689575238085229,
    -0.0663726391053442,
    0.05674181384664152,
    -0.04310463819895593,
    0.020709902945778798,
)


@kernel(inline=True)
def _sin_poly(r, z):
    return r + r * z * (
        -1.66666666666666307295e-1
        + z
        * (
            8.33333333332211858878e-3
            + z
            * (
                -1.98412698295895385996e-4
                + z
                * (
                    2.75573136213857245213e-6
                    + z * (-2.50507477628578072866e-8 + z * 1.58962301576546568060e-10)
                )
            )
        )
    )


@kernel(inline=True)
def _cos_poly(z):
    return (
        1.0
        - 0.5 * z
        + z
        * z
        * (
            4.16666666666665929218e-2
            + z
            * (
                -1.38888888888730564116e-3
                + z
                * (
                    2.48015872888517045348e-5
                    + z
                    * (
                        -2.75573141792967388112e-7
                        + z * (2.08757008419747316778e-9 + z * -1.13585365213876817300e-11)
                    )
                )
            )
        )
    )


@kernel(inline=True)
def sincos(x):
    """(sin x, cos x) for finite x: reduction to |r| ≤ π/4 by the nearest multiple of π/2."""
    k = np.floor(x * _TWO_OVER_PI + 0.5)
    r = (x - k * _PIO2_HI) - k * _PIO2_LO
    z = r * r
    s = _sin_poly(r, z)
    c = _cos_poly(z)
    q = np.int64(k) & 3
    swap = (q & 1) == 1
    sin_x = c if swap else s
    cos_x = s if swap else c
    sin_x = -sin_x if (q & 2) != 0 else sin_x
    cos_x = -cos_x if ((q + 1) & 2) != 0 else cos_x
    return sin_x, cos_x


@kernel(inline=True)
def _atan_small(t):
    """atan(t) for |t| ≤ tan(π/8): t + t z P(z), z = t², Horner."""
    z = t * t
    a = _ATAN
    p = (
        (
            ((((((a[9] * z + a[8]) * z + a[7]) * z + a[6]) * z + a[5]) * z + a[4]) * z + a[3]) * z
            + a[2]
        )
        * z
        + a[1]
    ) * z + a[0]
    return t + t * z * p


@kernel(inline=True)
def atan2(y, x):
    """The angle of (x, y) in [−π, π]; 0 for the zero vector (signed zeros are not told
    apart: the planner's angles never depend on them)."""
    ax = abs(x)
    ay = abs(y)
    big = max(ax, ay)
    small = min(ax, ay)
    # One division: atan(s/b) directly when s/b ≤ tan(π/8), else π/4 + atan((s − b)/(s + b)).
    upper = small > _TAN_PI8 * big
    num = small - big if upper else small
    den = small + big if upper else big
    t = num / den if den > 0.0 else 0.0
    a = _atan_small(t)
    a = _PIO4 + (a + 0.5 * _MOREBITS) if upper else a
    a = _PIO2 - a if ay > ax else a
    a = _PI - a if x < 0.0 else a
    return -a if y < 0.0 else a
