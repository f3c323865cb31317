"""(e): replanning after one obstacle moves by 20 m, seeded with the plan before the move against
a fresh plan."""

from __future__ import annotations

import math

from gpso.bench.plans import watched
from gpso.bench.report import (
    Section,
    seconds,
)
from gpso.planner import apply_preset, plan
from gpso.terrain.validation import load_scenario

__all__ = ["bench_replanning"]


def bench_replanning(names: tuple[str, ...] = ("diamond-s1", "diamond-s2")) -> Section:
    """(e): after obstacle c1 moves 20 m east, a replan seeded with the plan before the move
    (``initial_paths``) against a fresh plan of the moved scenario, quick preset, field mode.

    "First field-safe" is the first best plan so far on the event stream that the kernels
    grade feasible (field mode: every continuous constraint holds; its plan's certificate
    cross-checks it); "within 1 %" compares the leader's cost with the fresh plan's final one."""
    s = Section(
        "(e) Replanning after moving one obstacle by 20 m (quick preset, field mode, 2 cores)",
        [
            "scenario",
            "start",
            "first field-safe (s)",
            "within 1 % of fresh (s)",
            "final (s)",
            "evaluations",
            "leader cost",
            "field-safe",
            "target",
        ],
    )
    misses: list[str] = []
    for name in names:
        sc, base = load_scenario(name)
        sc = apply_preset(sc, "quick").in_safety_mode("field")
        before = plan(sc, "gpso", sc.seed, base_dir=base)
        moved = sc.model_copy(
            update={
                "obstacles": [
                    o.model_copy(update={"x": o.x + 20.0}) if i == 0 else o
                    for i, o in enumerate(sc.obstacles)
                ]
            }
        )
        cold = watched(moved, base)
        seeded = moved.seeded_with({u.id: u.waypoints for u in before.uavs})
        assert seeded is not None
        warm = watched(seeded, base)
        fresh = cold.plan.uavs[0].cost
        for label, run in (("fresh", cold), ("seeded", warm)):
            first, close = run.first_below(math.inf), run.first_below(1.01 * fresh)
            cert = run.plan.certificate
            met = (
                label == "seeded"
                and first is not None
                and first <= 2.0
                and close is not None
                and close <= 5.0
            )
            if label == "seeded" and close is None:
                above = 100 * (run.plan.uavs[0].cost / fresh - 1)
                misses.append(
                    f"{name}: the seeded replan ends {above:.1f} % above the fresh plan. It stays "
                    f"near the route of the plan before the move (leader cost "
                    f"{before.uavs[0].cost:.1f}), and the fresh plan found a cheaper one: a seed "
                    "holds on to a route, it does not look for another."
                )
            s.rows.append(
                [
                    name,
                    label,
                    seconds(first),
                    seconds(close),
                    f"{run.plan.metrics.wall_s:.1f}",
                    f"{run.plan.metrics.evaluations:,}",
                    f"{run.plan.uavs[0].cost:.1f}",
                    str(cert is not None and cert.field_safe),
                    ("≤ 2 s and ≤ 5 s: " + ("met" if met else "not met"))
                    if label == "seeded"
                    else "",
                ]
            )
    s.notes.append(
        "The seeded replan starts from the plan before the move (`initial_paths`: one particle "
        "of each swarm, the leader's and its followers' games); the fresh plan starts from "
        "nothing. Targets (issue #15): first field-safe plan ≤ 2 s, within 1 % of the fresh "
        "quick plan's cost ≤ 5 s after the move; the client draws each best plan so far as it "
        "comes (anytime plans) and *Finish now* keeps it."
    )
    s.notes += misses
    return s
