"""The inlined polynomial sin/cos/atan2 against numpy (libm)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from gpso.core.jit import kernel
from gpso.planner.kernels.trig import _ATAN, atan2, sincos


@kernel
def _sincos_many(x, s, c):  # type: ignore[no-untyped-def]
    for i in range(x.shape[0]):
        s[i], c[i] = sincos(x[i])


@kernel
def _atan2_many(y, x, out):  # type: ignore[no-untyped-def]
    for i in range(x.shape[0]):
        out[i] = atan2(y[i], x[i])


def test_sincos_matches_libm_over_many_turns() -> None:
    x = np.random.default_rng(0).uniform(-50.0, 50.0, 200_000)
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_many(x, s, c)
    assert np.abs(s - np.sin(x)).max() < 4e-16
    assert np.abs(c - np.cos(x)).max() < 4e-16


def test_sincos_at_the_quadrant_boundaries() -> None:
    x = np.array([0.0, math.pi / 4, math.pi / 2, math.pi, -math.pi / 2, 3 * math.pi / 4])
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_many(x, s, c)
    np.testing.assert_allclose(s, np.sin(x), atol=4e-16)
    np.testing.assert_allclose(c, np.cos(x), atol=4e-16)


@given(
    st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=False),
    st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=False),
)
def test_atan2_matches_libm(y: float, x: float) -> None:
    out = np.empty(1)
    _atan2_many(np.array([y]), np.array([x]), out)
    # Signed zeros are not told apart (documented): compare with +0.
    expected = math.atan2(y + 0.0, x + 0.0)
    assert abs(out[0] - expected) <= 4.5e-16 * max(1.0, abs(expected))


def test_atan2_axes_and_diagonals() -> None:
    ys = np.array([0.0, 1.0, 0.0, -1.0, 1.0, -1.0, 0.0])
    xs = np.array([1.0, 0.0, -1.0, 0.0, 1.0, -1.0, 0.0])
    out = np.empty_like(xs)
    _atan2_many(ys, xs, out)
    pi = math.pi
    np.testing.assert_allclose(
        out, [0.0, pi / 2, pi, -pi / 2, pi / 4, -3 * pi / 4, 0.0], atol=1e-16
    )


def fit_atan_coefficients(terms: int = 10, nodes: int = 300) -> list[float]:
    """The least-squares fit behind kernels/trig.py's ``_ATAN``: atan t − t ≈ t³ P(t²) at
    Chebyshev nodes of [0, tan(π/8)], solved by normal equations in 60-digit decimals (atan by
    its Taylor series, which converges fast there)."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 60
        top = Decimal(2).sqrt() - 1

        def atan(t: Decimal) -> Decimal:
            total, term, n = Decimal(0), t, 0
            while abs(term) > Decimal(10) ** -58:
                total += term / (2 * n + 1) * (1 if n % 2 == 0 else -1)
                term *= t * t
                n += 1
            return total

        rows: list[list[Decimal]] = []
        rhs: list[Decimal] = []
        for k in range(nodes):
            t = top * (Decimal(math.cos(math.pi * (k + 0.5) / nodes)) + 1) / 2
            rows.append([t**3 * (t * t) ** j for j in range(terms)])
            rhs.append(atan(t) - t)
        a: list[list[Decimal]] = [
            [sum((r[i] * r[j] for r in rows), Decimal(0)) for j in range(terms)]
            for i in range(terms)
        ]
        b: list[Decimal] = [
            sum((r[i] * y for r, y in zip(rows, rhs, strict=True)), Decimal(0))
            for i in range(terms)
        ]
        for i in range(terms):  # Gaussian elimination with partial pivoting
            p = max(range(i, terms), key=lambda r: abs(a[r][i]))
            a[i], a[p], b[i], b[p] = a[p], a[i], b[p], b[i]
            for r in range(i + 1, terms):
                f = a[r][i] / a[i][i]
                a[r] = [x - f * y for x, y in zip(a[r], a[i], strict=True)]
                b[r] -= f * b[i]
        x = [Decimal(0)] * terms
        for i in reversed(range(terms)):
            tail = sum((a[i][j] * x[j] for j in range(i + 1, terms)), Decimal(0))
            x[i] = (b[i] - tail) / a[i][i]
        return [float(v) for v in x]


def test_the_atan_polynomial_is_the_documented_fit() -> None:
    assert tuple(fit_atan_coefficients()) == _ATAN


def test_atan2_near_the_reduction_boundary_and_in_every_octant() -> None:
    """Ratios around tan(π/8), where the one-division reduction switches, in all octants."""
    r = np.tan(np.pi / 8) * (1 + np.linspace(-1e-6, 1e-6, 2001))
    ys = np.concatenate([r, -r, r, -r, np.ones_like(r), -np.ones_like(r)])
    xs = np.concatenate(
        [np.ones_like(r), np.ones_like(r), -np.ones_like(r), -np.ones_like(r), r, -r]
    )
    out = np.empty_like(xs)
    _atan2_many(ys, xs, out)
    assert np.abs(out - np.arctan2(ys, xs)).max() <= 4.5e-16
