"""(d): the authors' single-UAV SPSO problem, their SPSO_MAIN.m under GNU Octave beside ours."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gpso.bench.octave import octave_available, run_authors_spso
from gpso.bench.report import (
    Section,
)
from gpso.planner import plan
from gpso.scenario import SwarmSettings
from gpso.terrain import load_height_grid
from gpso.terrain.validation import load_scenario

__all__ = ["bench_authors_spso"]


def bench_authors_spso(reference: Path) -> Section:
    """(d): the authors' single-UAV problem with their cost (``cost_model: authors``), their
    SPSO_MAIN under GNU Octave beside the project's ``spso``: same function, same budget, this
    machine, one run."""
    s = Section(
        "(d) The authors' SPSO problem and cost (500 × 200, Christmas Island, pixel units): "
        "their code and ours",
        ["program", "wall (s)", "evaluations", "ms / evaluation", "best cost", "feasible"],
    )
    sc, base = load_scenario("spso-christmas")
    # A tiny run first compiles the kernels, which is not part of the time.
    tiny = sc.model_copy(
        update={
            "pso": sc.pso.model_copy(update={"outer": SwarmSettings(particles=4, iterations=2)})
        }
    )
    plan(tiny, "spso", 0, base_dir=base)
    p = plan(sc, "spso", 0, base_dir=base)
    m = p.metrics
    ours_ms = m.wall_s / m.evaluations * 1e3
    s.rows.append(
        [
            "gpso spso (numba, seed 0)",
            f"{m.wall_s:.2f}",
            f"{m.evaluations:,}",
            f"{ours_ms:.5f}",
            f"{p.root.cost:.2f}",
            str(p.feasible),
        ]
    )
    if not octave_available() or not (reference / "SPSO_MAIN.m").is_file():
        why = "GNU Octave is not installed" if not octave_available() else f"no {reference}"
        s.rows.append(["authors' SPSO_MAIN.m (Octave)", f"not run: {why}", "", "", "", ""])
        return s
    theirs = run_authors_spso(reference, load_height_grid(sc, base).heights)
    their_ms = theirs.wall_s / theirs.evaluations * 1e3
    s.rows.append(
        [
            "authors' SPSO_MAIN.m (GNU Octave, its own random stream)",
            f"{theirs.wall_s:.2f}",
            f"{theirs.evaluations:,}",
            f"{their_ms:.5f}",
            f"{theirs.best_cost:.2f}",
            str(np.isfinite(theirs.best_cost)),
        ]
    )
    s.notes.append(
        f"Speed-up, measured in this run: {their_ms / ours_ms:,.0f}× per evaluation, "
        f"{theirs.wall_s / m.wall_s:,.0f}× in wall time; best costs {p.root.cost:.2f} (ours) "
        f"vs {theirs.best_cost:.2f} (theirs) on the same function "
        "(tests/planner/test_authors_cost.py checks it against their MyCost.m to 1e-9). Both on "
        "one core (one swarm is not split; Octave is single-threaded). Their time runs from the "
        "swarm's start to the end of its loop, ours is the whole plan; their paths are "
        "parametrised with sin and cos of the azimuth swapped, ours from the east, over the "
        "same bounds."
    )
    return s
