"""The inlined polynomial sin/cos/atan2 against numpy (libm)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gpso.jit import kernel
from gpso.planner.kernels.trig import atan2, sincos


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


@settings(max_examples=300, deadline=None)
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
