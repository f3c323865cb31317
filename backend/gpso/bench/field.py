"""Field mode (the default safety model) against the paper's, and its plans' quality on the
diamonds for every seed."""

from __future__ import annotations

import os

import numpy as np

from gpso.bench.plans import timed_plan
from gpso.bench.report import (
    Section,
)
from gpso.core.types import Preset

__all__ = ["bench_field_mode", "bench_field_quality"]


def bench_field_mode() -> Section:
    """Field mode (the default) against the paper's model: the same budgets, both models."""
    s = Section(
        "Field mode (separation and terrain along the segments, hard d_s) vs the paper's model",
        [
            "scenario",
            "budget",
            "paper model (s)",
            "field mode (s)",
            "field / paper",
            "target (s)",
            "met",
            "field-safe",
            "field length (m)",
        ],
    )
    rows: tuple[tuple[str, Preset, float], ...] = (
        ("triangle", "paper", 90.0),
        ("diamond-s1", "paper", 180.0),
        ("diamond-s1", "quick", 10.0),
    )
    for name, preset, target in rows:
        paper_plan = timed_plan(name, preset, 0, mode="paper")
        field_plan = timed_plan(name, preset, 0, mode="field")
        pw, fw = paper_plan.metrics.wall_s, field_plan.metrics.wall_s
        safe = field_plan.certificate is not None and field_plan.certificate.field_safe
        s.rows.append(
            [
                name,
                preset,
                f"{pw:.1f}",
                f"{fw:.1f}",
                f"{fw / pw:.2f}×",
                f"{target:.0f}",
                "yes" if fw <= target else "no",
                str(safe),
                f"{field_plan.metrics.total_length_m:.1f}",
            ]
        )
    s.notes.append(
        f"{os.cpu_count()} cores; seed 0. The time targets are issue #9's, set on the machine of "
        "the earlier (b) runs; the paper-model column is this machine's baseline."
    )
    return s


def bench_field_quality(preset: Preset = "quick", seeds: int = 5) -> Section:
    """Field mode on the diamonds: length against the straight lines and the rigid body, for
    every seed (issue #9 asks it of every plan the default mode returns, not of the best)."""
    s = Section(
        f"Field mode on the diamonds ({preset} budget, seeds 0–{seeds - 1})",
        [
            "scenario",
            "GPSO, best / worst seed (m)",
            "rigid (m)",
            "straight lines (m)",
            "GPSO vs straight, best / worst",
            "target (every seed)",
            "met",
            "field-safe GPSO / rigid",
        ],
    )
    for name in ("diamond-s1", "diamond-s2"):
        plans = [timed_plan(name, preset, seed, mode="field") for seed in range(seeds)]
        lengths = sorted(p.metrics.total_length_m for p in plans)
        r = timed_plan(name, preset, 0, "rigid", mode="field")
        lr = r.metrics.total_length_m
        straight = sum(
            float(np.linalg.norm(np.subtract(u.target, u.start))) for u in plans[0].scenario.uavs
        )
        narrow = name == "diamond-s2"
        target = "≤ +6 % of straight" + (", ≥ 10 % shorter than rigid" if narrow else "")
        worst = lengths[-1]
        met = (
            all(p.feasible for p in plans)
            and worst <= 1.06 * straight
            and (not narrow or worst <= 0.9 * lr)
        )
        over = [(v / straight - 1) * 100 for v in (lengths[0], worst)]
        s.rows.append(
            [
                name,
                f"{lengths[0]:.1f} / {worst:.1f}",
                f"{lr:.1f}",
                f"{straight:.1f}",
                f"{over[0]:+.1f} % / {over[1]:+.1f} %",
                target,
                "yes" if met else "no",
                f"{sum(p.feasible for p in plans)}/{seeds} / {r.feasible}",
            ]
        )
        longer = [
            f"seed {p.seed}: {p.metrics.total_length_m:.1f} m"
            for p in plans
            if p.metrics.total_length_m > 1.06 * straight
        ]
        if longer:
            s.notes.append(f"{name}, longer than +6 %: " + ", ".join(longer) + ".")
    s.notes.append("d_s = 5 m hard; the rigid body's obstacles are inflated by its radius.")
    return s
