"""Budget presets of the planner: ``paper`` (section IV) and ``quick`` (the UI's and tests')."""

from __future__ import annotations

from gpso.scenario import PsoSettings, Scenario, SwarmSettings
from gpso.types import Preset

__all__ = ["PRESETS", "apply_preset"]

PRESETS: dict[Preset, PsoSettings] = {
    # 150 particles x 100 iterations in both loops, c0 = 0.98, c1 = c2 = 1.5 (section IV.A).
    # The refinement runs until no follower improves (at most 100 rounds): at this budget the
    # gap is held to 1 %, and the Gauss-Seidel rounds of coupled followers need 20-40 rounds
    # of ~0.1 s on the diamonds (docs/interpretation.md, "Equilibrium refinement").
    "paper": PsoSettings(
        outer=SwarmSettings(), inner=SwarmSettings(), warm_start=False, equilibrium_rounds=100
    ),
    # Equal quality for a fraction of the work (docs/benchmarks.md, (c)): each leader particle's
    # inner game restarts from its previous equilibrium and stops once the followers stop
    # improving for 8 iterations; the outer loop stops after 20 iterations without leader
    # profit. About 4 % of the paper budget's evaluations on the triangle. The inner game's
    # work (F players × iterations × the F others each evaluation checks) is shared:
    # ⌈540 / F²⌉ iterations, 60 for the triangle's two followers and the diamond's three, as
    # before, 9 for 8 followers, 4 for 15 or more. The warm starts carry each leader particle's
    # followers on from one outer iteration to the next, and the refinement rounds settle their
    # equilibrium at the plan, so a large formation loses nothing by it (docs/benchmarks.md,
    # (f)).
    "quick": PsoSettings(
        outer=SwarmSettings(particles=100, iterations=100, patience=20),
        inner=SwarmSettings(particles=40, iterations=60, patience=8, shared_work=540),
        warm_start=True,
    ),
}


def apply_preset(scenario: Scenario, preset: Preset | None) -> Scenario:
    """The scenario with the preset's PSO settings; ``None`` keeps the scenario's own."""
    if preset is None:
        return scenario
    return scenario.model_copy(update={"pso": PRESETS[preset]})
