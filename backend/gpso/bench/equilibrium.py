"""Each follower's ε-Nash gap over many seeds, kept per seed in a run store so that a run of hours
can be spread over sittings."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from gpso.bench.report import (
    Section,
)
from gpso.bench.runstore import RunStore, plan_fingerprint
from gpso.core.types import Preset
from gpso.planner import PRESETS, apply_preset, plan
from gpso.planner.equilibrium import GAP_METHOD, REFINE_TOLERANCE, refine_rounds_bound
from gpso.scenario import Scenario
from gpso.terrain.validation import load_scenario
from gpso.viz.plots import plot_gap_histograms

__all__ = ["GAP_TARGET", "bench_equilibrium"]


#: Issue #14's bound on each follower's ε-Nash gap, as a fraction of its cost, per budget.
GAP_TARGET = {"paper": 0.01, "quick": 0.03}


def bench_equilibrium(
    preset: Preset,
    triangle_seeds: int,
    diamond_seeds: int,
    figure: Path,
    store_path: Path,
    time_limit_s: float | None = None,
) -> Section:
    """Each follower's ε-Nash gap (equilibrium.method) over many seeds, in the default field
    mode, as a distribution: quantiles in the table, histograms in ``figure``.

    Each seed's gaps are kept in the store at ``store_path`` (``gpso.bench.runstore``, under each
    scenario's plan fingerprint) as soon as it is planned, and seeds already there are not
    planned again; no new seed starts after ``time_limit_s``. A distribution that does not yet
    have all its seeds says so (and is never "met")."""
    target = GAP_TARGET[preset]
    s = Section(
        f"ε-Nash gap per follower ({preset} budget, field mode)",
        ["scenario", "follower", "seeds", "min", "median", "90 %", "max", f"≤ {target:.0%}", "met"],
    )
    started = time.perf_counter()
    counts = {"triangle": triangle_seeds, "diamond-s1": diamond_seeds, "diamond-s2": diamond_seeds}
    scenarios: dict[str, tuple[Scenario, Path]] = {}
    for name in counts:
        sc, base = load_scenario(name)
        scenarios[name] = (apply_preset(sc, preset), base)
    store = RunStore(
        store_path, {name: plan_fingerprint(sc, base) for name, (sc, base) in scenarios.items()}
    )
    gaps: dict[str, dict[str, list[float]]] = {}
    missing = 0
    for name, seeds in counts.items():
        sc, base = scenarios[name]
        for seed in range(seeds):
            if _late(started, time_limit_s):
                break
            if store.get(name, seed) is None:
                gaps_at = plan(sc, "gpso", seed, base_dir=base).equilibrium.relative_gaps
                store.put(name, seed, gaps_at)
        per: dict[str, list[float]] = {}
        stored = [g for seed in range(seeds) if (g := store.get(name, seed)) is not None]
        missing += seeds - len(stored)
        for gap in stored:
            for fid, share in gap.items():
                per.setdefault(fid, []).append(share)
        gaps[name] = per
        for fid, values in per.items():
            v = np.array(values) * 100
            inside = int((v <= target * 100).sum())
            s.rows.append(
                [
                    name,
                    fid,
                    f"{len(v)}/{seeds}",
                    *(f"{q:.2f} %" for q in np.quantile(v, [0, 0.5, 0.9, 1])),
                    f"{inside}/{len(v)}",
                    "no" if inside < len(v) else ("yes" if len(v) == seeds else "so far"),
                ]
            )
        if not per:
            s.rows.append([name, "—", f"0/{seeds}", "", "", "", "", "", "not run yet"])
    if any(gaps.values()):
        plot_gap_histograms({k: v for k, v in gaps.items() if v}, target, figure)
    rounds = PRESETS[preset].equilibrium_rounds
    s.notes.append(
        f"Gap: {GAP_METHOD}; shown as a share of that follower's cost at the plan. Followers' "
        "equilibria refined by best-response rounds after the outer loop, until none improves "
        f"by {REFINE_TOLERANCE:.2%} (on this preset at most {rounds} rounds after the last one "
        f"with a route switch, {refine_rounds_bound(rounds)} in all: `pso.equilibrium_rounds`, "
        "docs/interpretation.md). Histograms: "
        f"`{figure.as_posix()}`. Each seed's gaps are kept "
        f"in `{store.path.as_posix()}` under each scenario's plan fingerprint ("
        + ", ".join(f"{name} {fp}" for name, fp in store.fingerprints.items())
        + "; `gpso.bench.runstore`): the same command plans only the seeds not stored yet."
        + (f" {missing} seeds are still to run: the distribution is partial." if missing else "")
    )
    return s


def _late(started: float, limit_s: float | None) -> bool:
    return limit_s is not None and time.perf_counter() - started > limit_s
