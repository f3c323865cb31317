"""(d): the authors' single-UAV SPSO problem, their SPSO_MAIN.m under GNU Octave beside ours,
both over seeds at one budget."""

from __future__ import annotations

import os
import statistics
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from gpso.bench.octave import AuthorsRun, octave_available, run_authors_spso
from gpso.bench.report import Section
from gpso.planner import plan
from gpso.scenario import Plan, SwarmSettings
from gpso.terrain import load_height_grid
from gpso.terrain.validation import load_scenario

__all__ = ["BUDGET", "SEEDS", "bench_authors_spso"]

#: Both sides' budget (particles, iterations) and seeds: small enough to repeat (an Octave run
#: of it takes under a minute here), 10 seeds a side for a median and a spread.
BUDGET = (100, 100)
SEEDS = range(10)


def _spread(costs: list[float]) -> str:
    return f"{min(costs):.2f} – {max(costs):.2f}"


def bench_authors_spso(reference: Path) -> Section:
    """(d): the authors' single-UAV problem with their cost (``cost_model: authors``), their
    SPSO_MAIN under GNU Octave beside the project's ``spso``: same function, same budget, this
    machine, ``SEEDS`` each (theirs spread over the cores, one Octave per core)."""
    particles, iterations = BUDGET
    s = Section(
        f"(d) The authors' SPSO problem and cost (Christmas Island, pixel units, "
        f"{particles} × {iterations}, {len(SEEDS)} seeds a side): their code and ours",
        [
            "program",
            "seeds",
            "median best cost",
            "best – worst",
            "median wall (s)",
            "ms / evaluation",
            "feasible",
        ],
    )
    sc, base = load_scenario("spso-christmas")
    swarm = sc.pso.outer.model_copy(update={"particles": particles, "iterations": iterations})
    sc = sc.model_copy(update={"pso": sc.pso.model_copy(update={"outer": swarm})})
    # A tiny run first compiles the kernels, which is not part of the time.
    tiny = SwarmSettings(particles=4, iterations=2)
    plan(
        sc.model_copy(update={"pso": sc.pso.model_copy(update={"outer": tiny})}),
        "spso",
        0,
        base_dir=base,
    )
    ours: list[Plan] = [plan(sc, "spso", seed, base_dir=base) for seed in SEEDS]
    ours_ms = statistics.median(p.metrics.wall_s / p.metrics.evaluations * 1e3 for p in ours)
    ours_costs = [p.root.cost for p in ours]
    median = statistics.median(ours_costs)
    s.rows.append(
        [
            "gpso spso (numba)",
            str(len(ours)),
            f"{median:.2f}",
            _spread(ours_costs),
            f"{statistics.median(p.metrics.wall_s for p in ours):.3f}",
            f"{ours_ms:.5f}",
            f"{sum(p.feasible for p in ours)}/{len(ours)}",
        ]
    )
    if not octave_available() or not (reference / "SPSO_MAIN.m").is_file():
        why = "GNU Octave is not installed" if not octave_available() else f"no {reference}"
        s.rows.append(["authors' SPSO_MAIN.m (Octave)", f"not run: {why}", "", "", "", "", ""])
        return s
    heights = load_height_grid(sc, base).heights

    def theirs_of(seed: int) -> AuthorsRun:
        return run_authors_spso(reference, heights, seed=seed, budget=BUDGET)

    with ThreadPoolExecutor(os.cpu_count() or 1) as pool:
        theirs = list(pool.map(theirs_of, SEEDS))
    their_ms = statistics.median(r.wall_s / r.evaluations * 1e3 for r in theirs)
    their_costs = [r.best_cost for r in theirs]
    their_median = statistics.median(their_costs)
    s.rows.append(
        [
            "authors' SPSO_MAIN.m (GNU Octave, rand('state', seed))",
            str(len(theirs)),
            f"{their_median:.2f}",
            _spread(their_costs),
            f"{statistics.median(r.wall_s for r in theirs):.2f}",
            f"{their_ms:.5f}",
            f"{sum(bool(np.isfinite(r.best_cost)) for r in theirs)}/{len(theirs)}",
        ]
    )
    met = median <= their_median
    s.notes.append(
        f"Ours no worse than theirs (median best cost): {'met' if met else 'not met'}. "
        f"Speed-up, measured in this run: {their_ms / ours_ms:,.0f}× per evaluation (medians). "
        "The same function (tests/planner/test_authors_cost.py checks it against their MyCost.m "
        "to 1e-9) at the same budget; their script runs unmodified but for its two budget "
        "assignments (gpso.bench.octave), each Octave on its own core (Octave is single-"
        "threaded), ours one seed at a time on one core (one swarm is not split). Their time "
        "runs from the swarm's start to the end of its loop, ours is the whole plan. The same "
        "search space (`cost_model: authors`): their azimuth φ, read from north, is ours "
        "read from east as 90° − φ, over their bounds (the test checks it against their "
        "SphericalToCart.m); with the fan centred on the straight line instead, as the "
        "project's own cost has it, ours ended at a median of 5653 (docs/interpretation.md)."
    )
    return s
