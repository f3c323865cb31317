"""The bench's peak memory: a row's own peak, not the largest of the rows before it."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from gpso.bench.memory import peak_since_reset, reset_peak

MIB = 1024 * 1024


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the peak is reset on Linux only")
def test_each_stretch_reports_its_own_peak() -> None:
    big = np.ones(256 * MIB // 8)  # 256 MiB, every page touched
    assert reset_peak()
    big += 1.0
    with_big = peak_since_reset(True)
    del big
    assert reset_peak()
    small = np.ones(16 * MIB // 8)
    after = peak_since_reset(True)
    assert with_big.own and after.own
    assert with_big.mib >= 256.0
    assert after.mib < with_big.mib - 200.0  # the 256 MiB are not this stretch's
    assert small.sum() == small.size
