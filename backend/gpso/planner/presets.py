"""Budget presets of the planner: ``paper`` (section IV) and ``quick`` (the UI's and tests')."""

from __future__ import annotations

from gpso.scenario import PsoSettings, Scenario, SwarmSettings
from gpso.types import Preset

__all__ = ["PRESETS", "apply_preset"]

PRESETS: dict[Preset, PsoSettings] = {
    # 150 particles x 100 iterations in both loops, c0 = 0.98, c1 = c2 = 1.5 (section IV.A).
    "paper": PsoSettings(outer=SwarmSettings(), inner=SwarmSettings(), warm_start=False),
    # Equal quality for a fraction of the work (docs/benchmarks.md, (c)): each leader particle's
    # inner game restarts from its previous equilibrium and stops once the followers stop
    # improving for 8 iterations; the outer loop stops after 20 iterations without leader
    # profit. About 4 % of the paper budget's evaluations on the triangle.
    "quick": PsoSettings(
        outer=SwarmSettings(particles=100, iterations=100, patience=20),
        inner=SwarmSettings(particles=40, iterations=60, patience=8),
        warm_start=True,
    ),
}


def apply_preset(scenario: Scenario, preset: Preset | None) -> Scenario:
    """The scenario with the preset's PSO settings; ``None`` keeps the scenario's own."""
    if preset is None:
        return scenario
    return scenario.model_copy(update={"pso": PRESETS[preset]})
