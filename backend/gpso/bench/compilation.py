"""numba's compile time in a fresh process, and that a second process loads the cache."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

from gpso.bench.report import (
    Section,
)

__all__ = ["bench_compile"]


def bench_compile() -> Section:
    """Compile time in a fresh process with an empty cache, then with the cache filled."""
    code = (
        "import time; t = time.perf_counter();"
        "from gpso.terrain.validation import load_scenario; from gpso.planner import plan;"
        "from gpso.scenario import PsoSettings, SwarmSettings;"
        "s = SwarmSettings(particles=4, iterations=2);"
        "sc = load_scenario('triangle')[0];"
        "sc = sc.model_copy(update={'pso': PsoSettings(outer=s, inner=s)});"
        "plan(sc); print(time.perf_counter() - t)"
    )
    s = Section("Numba compile time", ["process", "import + tiny plan (s)"])
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("first (empty cache: compiles)", "second (loads the cache)"):
            out = subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            )
            s.rows.append([label, f"{float(out.stdout.strip().splitlines()[-1]):.2f}"])
    return s
