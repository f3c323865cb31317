"""Plan quality: feasibility over many seeds (triangle, Fig. 7) and GPSO against the rigid body
(diamonds)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from gpso.bench.plans import timed_plan
from gpso.bench.report import (
    Section,
)
from gpso.core.types import Preset
from gpso.planner import apply_preset, plan
from gpso.scenario import Plan
from gpso.terrain import load_height_grid
from gpso.terrain.validation import load_scenario
from gpso.viz.plots import plot_plan

__all__ = ["bench_quality", "trial_statistics"]


#: Which inputs of the quality rows are the paper's (section IV) and which are chosen here.
TRIANGLE_INPUTS = "the paper's (IV.A); d_s, r_n, h_min, β1, β2 chosen here"
DIAMOND_INPUTS = (
    "starts, targets, weights the paper's (IV.B); obstacles, DEM patch, d_s chosen here"
)


def bench_quality(trials: int, preset: Preset, figure: Path) -> Section:
    """Feasibility and final costs over many seeds (triangle; their histograms, Fig. 7, into
    ``figure``) and GPSO against the rigid body (diamonds)."""
    s = Section(
        f"Plan quality ({preset} budget)",
        ["check", "result", "paper", "inputs", "target", "met"],
    )
    sc, base = load_scenario("triangle")
    sc = apply_preset(sc, preset).in_safety_mode("paper").model_copy(update={"trials": trials})
    t0 = time.perf_counter()
    multi = plan(sc, "gpso", 0, base_dir=base)
    feasible = sum(t.feasible for t in multi.trials or [])
    need = int(np.ceil(trials * 34 / 35))
    s.rows.append(
        [
            f"triangle feasible over {trials} seeds",
            f"{feasible}/{trials}",
            "35 trials (Fig. 7)",
            TRIANGLE_INPUTS,
            f"≥ {need}",
            "yes" if feasible >= need else "no",
        ]
    )
    for uav_id, stats in trial_statistics(multi).items():
        s.rows.append(
            [
                f"triangle {uav_id}: final cost over the feasible seeds (Fig. 7), mean ± std "
                "[min, max]",
                stats,
                "histograms only",
                TRIANGLE_INPUTS,
                "reported",
                "—",
            ]
        )
    plot_plan(multi, load_height_grid(sc, base), figure)
    s.notes.append(
        f"Fig. 7 as a picture (the histograms in the right-hand column): `{figure.as_posix()}`."
    )
    m0 = multi.metrics  # the first seed's plan
    s.rows.append(
        [
            "triangle convergence iteration, leader / followers (seed 0): settled within 0.1 % of "
            "the final cost (the paper's measure); last strict improvement",
            f"{m0.leader_settled_iteration} / {m0.follower_settled_iteration}; "
            f"{m0.leader_convergence_iteration} / {m0.follower_convergence_iteration}",
            "50 / 55",
            TRIANGLE_INPUTS,
            "reported",
            "—",
        ]
    )
    for name, paper_g, paper_r in (("diamond-s1", 4391.0, 4397.8), ("diamond-s2", 4389.1, 5228.0)):
        g = timed_plan(name, preset, 0)
        r = timed_plan(name, preset, 0, "rigid")
        lg, lr = g.metrics.total_length_m, r.metrics.total_length_m
        if name == "diamond-s1":
            target, met = "GPSO ≤ rigid", lg <= lr
        else:
            target, met = "GPSO ≥ 10 % shorter", lg <= 0.9 * lr
        s.rows.append(
            [
                f"{name} total length GPSO / rigid (feasible {g.feasible} / {r.feasible})",
                f"{lg:.1f} / {lr:.1f} m ({(1 - lg / lr) * 100:+.1f} %)",
                f"{paper_g} / {paper_r} m",
                DIAMOND_INPUTS,
                target,
                "yes" if met and g.feasible else "no",
            ]
        )
        s.rows.append(
            [
                f"{name} max FFI (GPSO)",
                f"{g.metrics.max_ffi:.3f}",
                "< 0.1" if name == "diamond-s1" else "0.28",
                DIAMOND_INPUTS,
                "reported",
                "—",
            ]
        )
    s.notes.append(
        "Inputs: 'the paper's' where section IV gives them; 'chosen here' lists what it does "
        "not give (docs/interpretation.md), so the numbers beside the paper's are our own "
        "experiment on similar inputs, not a reproduction of the same run."
    )
    s.notes.append(
        "Reproduction: planned in the paper's safety model (waypoint checks, soft d_s); the "
        "default field mode is measured in its own section."
    )
    s.notes.append(f"Wall time of this section: {time.perf_counter() - t0:.0f} s.")
    return s


def trial_statistics(multi: Plan) -> dict[str, str]:
    """Per UAV, 'mean ± std [min, max]' of the final costs of a multi-trial plan's feasible
    seeds (the paper's Fig. 7 shows their histograms)."""
    feasible = [t for t in multi.trials or [] if t.feasible]
    out = {}
    for u in multi.uavs:
        c = np.array([t.costs[u.id] for t in feasible])
        out[u.id] = (
            f"{c.mean():.2f} ± {c.std(ddof=1) if c.size > 1 else 0.0:.2f} "
            f"[{c.min():.2f}, {c.max():.2f}] over {c.size}"
            if c.size
            else "no feasible seed"
        )
    return out
