"""(b) the paper-scale budget end to end on every core; (c) the quick preset against it."""

from __future__ import annotations

import os
import statistics

from gpso.bench.plans import timed_plan
from gpso.bench.report import (
    Section,
)
from gpso.scenario import Plan

__all__ = ["TARGET_PAPER_S", "bench_paper_scale", "bench_quick_vs_paper"]


#: Seconds of the paper-scale plans (issue #9's targets).
TARGET_PAPER_S = {"triangle": 90.0, "diamond-s1": 180.0}


def bench_paper_scale(names: list[str]) -> tuple[Section, dict[str, Plan]]:
    """(b): the paper's budget (150 x 100 in both loops) end to end on every core."""
    s = Section(
        "(b) Paper-scale budget end to end (150 × 100 outer, 150 × 100 inner, all cores)",
        [
            "scenario",
            "wall (s)",
            "target (s)",
            "ratio",
            "evaluations",
            "µs / eval (wall)",
            "feasible",
            "leader cost",
        ],
    )
    plans = {}
    for name in names:
        p = timed_plan(name, "paper", 0)
        plans[name] = p
        m = p.metrics
        s.rows.append(
            [
                name,
                f"{m.wall_s:.1f}",
                f"{TARGET_PAPER_S[name]:.0f}",
                f"{m.wall_s / TARGET_PAPER_S[name]:.2f}×",
                f"{m.evaluations:,}",
                f"{m.wall_s / m.evaluations * 1e6:.3f}",
                str(p.feasible),
                f"{p.root.cost:.2f}",
            ]
        )
    s.notes.append(
        f"{os.cpu_count()} cores; seed 0. The leader's particles that their own terms already "
        "put at or above their personal best have no followers' game played (exact: the same "
        'plans; docs/interpretation.md, "Games the leader skips").'
    )
    return s, plans


def bench_quick_vs_paper(seeds: int, reuse: dict[str, Plan]) -> Section:
    """(c): median final leader cost of the quick preset against the paper budget."""
    s = Section(
        "(c) Equal quality for a fraction of the work (triangle)",
        [
            "budget",
            "seeds",
            "median leader cost",
            "median evaluations",
            "work vs paper",
            "cost vs paper",
        ],
    )
    results: dict[str, list[Plan]] = {}
    for preset in ("paper", "quick"):
        runs = []
        for seed in range(seeds):
            cached = reuse.get("triangle") if preset == "paper" and seed == 0 else None
            runs.append(cached or timed_plan("triangle", preset, seed))
        results[preset] = runs
    paper_cost = statistics.median(p.root.cost for p in results["paper"])
    paper_work = statistics.median(p.metrics.evaluations for p in results["paper"])
    for preset, runs in results.items():
        cost = statistics.median(p.root.cost for p in runs)
        work = statistics.median(p.metrics.evaluations for p in runs)
        s.rows.append(
            [
                preset,
                str(len(runs)),
                f"{cost:.2f}",
                f"{work:,.0f}",
                f"{work / paper_work:.3f}",
                f"{(cost / paper_cost - 1) * 100:+.2f} %",
            ]
        )
    s.notes.append(
        "Target: the quick preset within 1 % of the paper-scale median with ≤ 10 % of its "
        "evaluations. Quick = warm-started inner games of 40 × 60 that stop after 8 iterations "
        "without improvement, a 150 × 67 outer loop with patience 20 (gpso.planner.presets)."
    )
    return s
