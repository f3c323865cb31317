"""Timing a kernel: the fastest of repeated runs, the transcendental calls of one evaluation as
the machine's compute floor, and that floor as a gauge of the machine's speed at a moment."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from gpso.core.jit import kernel
from gpso.planner.kernels.trig import atan2, sincos

__all__ = ["floor_us", "per_eval_us", "speed_gauge"]


@kernel
def _transcendentals(x, libm, out):  # type: ignore[no-untyped-def]
    """The transcendental calls of one follower evaluation (K = 10): 20 sin/cos pairs and
    21 atan2, for every column of x (24, N), particles innermost as in the real kernels."""
    N = x.shape[1]
    for i in range(N):
        out[i] = 0.0
    for k in range(10):
        a = x[k]
        b = x[k + 1]
        for i in range(N):
            if libm:
                out[i] += np.sin(a[i]) + np.cos(a[i]) + np.sin(b[i]) + np.cos(b[i])
            else:
                s1, c1 = sincos(a[i])
                s2, c2 = sincos(b[i])
                out[i] += s1 + c1 + s2 + c2
    for k in range(21):
        a = x[k]
        b = x[k + 1]
        for i in range(N):
            out[i] += np.arctan2(a[i], b[i]) if libm else atan2(a[i], b[i])


def per_eval_us(fn: Callable[[], object], evaluations: int, repeats: int = 15) -> float:
    """µs per evaluation of the fastest of ``repeats`` runs of ``fn`` (after one warm-up):
    interference only ever adds time, so the fastest run is the code's own speed (as
    ``timeit`` advises)."""
    fn()
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best / evaluations * 1e6


def floor_us(libm: bool, particles: int = 150) -> float:
    """µs per evaluation of the transcendental calls alone of one follower evaluation."""
    cols = np.random.default_rng(0).uniform(-1.0, 1.0, (24, particles))
    acc = np.empty(particles)
    return per_eval_us(
        lambda: [_transcendentals(cols, libm, acc) for _ in range(200)], 200 * particles
    )


def speed_gauge() -> str:
    """The libm floor of (a), pure arithmetic, as a gauge of the machine's own speed at this
    moment: its host can slow it by half with no steal reported. Read on one core, then on
    every core at once (the slowest core's reading): a host that loads this machine's other
    core slows the plans, which use them all, and shows only in the second reading."""
    one = floor_us(True)
    with ThreadPoolExecutor(os.cpu_count() or 1) as pool:
        every = max(pool.map(lambda _: floor_us(True), range(os.cpu_count() or 1)))
    return f"{one:.2f} µs (one core), {every:.2f} (every core)"
