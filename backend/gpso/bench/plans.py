"""The plans the sections time: a bundled scenario in a preset and safety model, a plan watched
for the moments its best changed, and every configuration compiled before anything is timed."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from gpso.bench.memory import Peak, peak_since_reset, reset_peak
from gpso.core.types import Algorithm, Preset
from gpso.planner import OuterProgress, apply_preset, plan
from gpso.scenario import Plan, PsoSettings, SafetyMode, Scenario, SwarmSettings
from gpso.terrain.validation import load_scenario

__all__ = ["Run", "compile_planner", "timed_plan", "watched"]


def timed_plan(
    name: str,
    preset: Preset | None,
    seed: int,
    algorithm: Algorithm = "gpso",
    mode: SafetyMode = "paper",
) -> Plan:
    """A bundled scenario planned in ``mode``: the reproduction rows use the paper's model."""
    sc, base = load_scenario(name)
    sc = apply_preset(sc, preset).in_safety_mode(mode)
    return plan(sc, algorithm, seed, base_dir=base)


def compile_planner() -> None:
    """Plan a tiny diamond in every configuration the timed sections use (both safety models,
    with and without warm starts, GPSO and the rigid body), so that no timed row pays for
    numba's compilation: in a fresh clone the first plan of each configuration compiled for
    25-100 s inside its own wall time (the compile section measures that on its own)."""
    sc, base = load_scenario("diamond-s1")
    tiny = SwarmSettings(particles=4, iterations=2)
    for mode in ("paper", "field"):
        for warm in (False, True):
            pso = PsoSettings(outer=tiny, inner=tiny, warm_start=warm, equilibrium_rounds=1)
            for algorithm in ("gpso", "rigid"):
                plan(
                    sc.in_safety_mode(mode).model_copy(update={"pso": pso}),
                    algorithm,
                    0,
                    base_dir=base,
                )


@dataclass(frozen=True)
class Run:
    """A plan with the moments its best plan so far changed (seconds, leader cost) and the
    process's peak resident memory while it was planned."""

    plan: Plan
    marks: list[tuple[float, float]]
    peak: Peak

    def first_below(self, limit: float) -> float | None:
        """Seconds to the first best plan so far costing less than ``limit`` (∞: the first
        feasible one; infeasible costs are reported as ∞)."""
        return next((t for t, c in self.marks if c < limit), None)


def watched(sc: Scenario, base: Path) -> Run:
    """GPSO's plan of ``sc`` with its progress marks and its peak memory (``gpso.bench.memory``)."""
    marks: list[tuple[float, float]] = []
    reset = reset_peak()
    started = time.perf_counter()

    def progress(p: OuterProgress) -> None:
        marks.append((time.perf_counter() - started, p.leader_cost))

    result = plan(sc, "gpso", sc.seed, progress, base_dir=base)
    return Run(result, marks, peak_since_reset(reset))
