"""(f): time and quality against the formation's size and depth."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gpso.bench.plans import Run, watched
from gpso.bench.report import (
    Section,
    seconds,
)
from gpso.planner import apply_preset, plan
from gpso.planner.equilibrium import GAP_METHOD
from gpso.scenario import Scenario, SwarmSettings
from gpso.scenario.formations import grid_formation, v_formation
from gpso.terrain.validation import load_scenario

__all__ = [
    "GRID_SIZES",
    "SIZES",
    "TARGET_DEEP_S",
    "TARGET_DOUBLING",
    "TARGET_FIRST_S",
    "TARGET_GAP",
    "TARGET_SIZE_S",
    "bench_formation_size",
]


#: Formation sizes of (f), and its targets (issues #15 and #36): seconds at 16, 32 and 64 UAVs,
#: the growth of the time per doubling of the UAV count, the three-layer formation of 7,
#: every row's largest relative ε-Nash gap on the quick preset, and the first progress at 64.
#: The V flies every size; the grid (the client's grid preset) 16, 32 and 64.
SIZES = (3, 5, 9, 17, 32, 64)
GRID_SIZES = (16, 32, 64)
TARGET_SIZE_S = {16: 30.0, 32: 60.0, 64: 150.0}
TARGET_DOUBLING = 2.0
TARGET_DEEP_S = 60.0
TARGET_GAP = 0.03
TARGET_FIRST_S = 1.0
#: The size field: v-16's flight and obstacles, positions doubled and moved 150 m north-east,
#: in a 1000 m window, so that a V of 64 at 8 m (222 m deep, 256 m wide) starts inside it and
#: its wings' targets stay clear of the cylinders (at v-16's own scale the left wing's target
#: of rank 20 falls inside c3).
SIZE_SCALE, SIZE_SHIFT_M, SIZE_WINDOW_M = 2.0, 150.0, 1000.0


def _size_template() -> tuple[Scenario, Path]:
    """The size field (``SIZE_SCALE``, ``SIZE_SHIFT_M``, ``SIZE_WINDOW_M``) with v-16's leader."""
    sc, base = load_scenario("v-16")

    def moved(x: float) -> float:
        return x * SIZE_SCALE + SIZE_SHIFT_M

    obstacles = [o.model_copy(update={"x": moved(o.x), "y": moved(o.y)}) for o in sc.obstacles]
    lead = sc.root()
    leader = lead.model_copy(
        update={
            "start": (moved(lead.start[0]), moved(lead.start[1]), lead.start[2]),
            "target": (moved(lead.target[0]), moved(lead.target[1]), lead.target[2]),
        }
    )
    window = sc.window.model_copy(update={"x_max_m": SIZE_WINDOW_M, "y_max_m": SIZE_WINDOW_M})
    return sc.model_copy(update={"uavs": [leader], "obstacles": obstacles, "window": window}), base


def _size_row(label: str, layers: int, run: Run, growth: str, limit_s: float | None) -> list[str]:
    """One row; its target: the time limit (if any), the first progress at 64 UAVs, the gap and
    field-safe, met or not."""
    p = run.plan
    gaps = p.equilibrium.layer_gaps
    cert = p.certificate
    safe = cert is not None and cert.field_safe
    wants = [f"gap ≤ {TARGET_GAP:.0%}", "field-safe"]
    met = max(gaps.values(), default=0.0) <= TARGET_GAP and safe
    if len(p.uavs) == 64:
        wants.insert(0, f"first progress ≤ {TARGET_FIRST_S:g} s")
        met = met and bool(run.marks) and run.marks[0][0] <= TARGET_FIRST_S
    if limit_s is not None:
        wants.insert(0, f"≤ {limit_s:.0f} s")
        met = met and p.metrics.wall_s <= limit_s
    target = f"{', '.join(wants)}: {'met' if met else 'not met'}"
    return [
        label,
        str(len(p.uavs)),
        str(layers),
        seconds(run.marks[0][0] if run.marks else None),
        f"{p.metrics.wall_s:.1f}",
        f"{run.peak.mib:.0f}" + ("" if run.peak.own else " (process)"),
        f"{p.metrics.evaluations:,}",
        f"{p.root.cost:.1f}",
        ", ".join(f"{k}: {v:.2%}" for k, v in gaps.items()) or "—",
        str(safe),
        growth,
        target,
    ]


def bench_formation_size() -> Section:
    """(f): time and quality against the formation's size (V formations of 3 … 64 UAVs and
    grids of 16 … 64 on one flight, the bundled v-16, grid-32 and grid-16-christmas over real
    terrain) and depth (the
    three-layer tree-7 beside a flat V of 7), quick preset, field mode, seed 0."""
    s = Section(
        "(f) Time and quality vs formation size and depth (quick preset, field mode, 2 cores)",
        [
            "formation",
            "UAVs",
            "layers",
            "first progress (s)",
            "wall (s)",
            "peak RSS (MiB)",
            "evaluations",
            "leader cost",
            "largest gap per layer",
            "field-safe",
            "time per doubling",
            "target",
        ],
    )
    template, base = _size_template()
    # The kernels compiled (or loaded from the cache) before anything is timed.
    tiny = SwarmSettings(particles=4, iterations=2)
    warm_up = apply_preset(v_formation(template, 3, 8.0), "quick")
    pso = warm_up.pso.model_copy(update={"outer": tiny, "inner": tiny, "equilibrium_rounds": 0})
    plan(warm_up.model_copy(update={"pso": pso}), "gpso", 0, base_dir=base)
    walls: dict[str, list[float]] = {}
    for label, build, sizes in (
        ("V, 8 m", v_formation, SIZES),
        ("grid, 8 m", grid_formation, GRID_SIZES),
    ):
        times = walls.setdefault(label, [])
        for n in sizes:
            run = watched(apply_preset(build(template, n, 8.0), "quick"), base)
            wall = run.plan.metrics.wall_s
            growth = ""
            if times:
                m, before = sizes[len(times) - 1], times[-1]
                growth = f"{(wall / before) ** (1 / math.log2(n / m)):.2f}×"
            times.append(wall)
            s.rows.append(_size_row(label, 1, run, growth, TARGET_SIZE_S.get(n)))
    bundled = (
        ("v-16", 1, TARGET_SIZE_S[16]),
        ("grid-32", 1, TARGET_SIZE_S[32]),
        ("grid-16-christmas", 1, None),  # over real terrain: the gap's target, not the time's
        ("tree-7", 3, TARGET_DEEP_S),
    )
    for name, layers, limit in bundled:
        sc, base = load_scenario(name)
        run = watched(apply_preset(sc, "quick"), base)
        s.rows.append(_size_row(name, layers, run, "", limit))
        if name == "tree-7":
            flat = watched(apply_preset(v_formation(sc, 7, 10.0), "quick"), base)
            s.rows.append(_size_row("V of 7 (flat, same flight)", 1, flat, "", None))
    # Growth per doubling: 2 to the slope of log t against log n, least squares over the sizes.
    slope = float(np.polyfit(np.log2(SIZES), np.log2(walls["V, 8 m"]), 1)[0])
    s.notes.append(
        f"Time per doubling of the UAV count, fitted over the V's {SIZES[0]}–{SIZES[-1]} UAVs "
        f"(2^slope of log t against log n): {2**slope:.2f}× against the target ≤ "
        f"{TARGET_DOUBLING}×: {'met' if 2**slope <= TARGET_DOUBLING else 'not met'}; the column "
        "gives it between successive sizes, (t_n / t_m)^(1 / log2(n / m)). First progress: "
        "the first progress event (the midway look at the first outer iteration: the best "
        "plan of half its leader candidates) after the start, kernels already compiled; a "
        f"target of ≤ {TARGET_FIRST_S:g} s at 64 UAVs. Peak RSS: the process's peak resident "
        "memory while the row was planned (VmHWM, reset before each row; gpso.bench.memory), the "
        "compiled kernels and the DEMs loaded before included. The V and grid formations "
        "fly v-16's flight and "
        f"cylinders with their positions × {SIZE_SCALE:g} and moved {SIZE_SHIFT_M:g} m "
        f"north-east in a {SIZE_WINDOW_M:g} m window (gpso.scenario.formations: the client's V "
        "and grid presets, along the track). The quick preset "
        "shares the inner game's work: ⌈540 / F²⌉ iterations for F players (`shared_work`: "
        "60 for 2 or 3 followers, 9 for 8, 4 for 15 or more; the paper preset runs all 100); "
        "below a "
        "sub-leader the hierarchy plays one game in which each sub-leader anticipates that its "
        "followers keep their places relative to it (docs/interpretation.md, deep hierarchies). "
        f"Gap per layer: the largest relative ε-Nash gap of a layer's UAVs ({GAP_METHOD})."
    )
    return s
