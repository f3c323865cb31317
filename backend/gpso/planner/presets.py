"""Budget presets of the planner: ``paper`` (section IV) and ``quick`` (the UI's and tests')."""

from __future__ import annotations

from gpso.core.types import Preset
from gpso.scenario import PsoSettings, Scenario, SwarmSettings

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
    # (f)). The outer swarm is wide and short (150 particles, as the paper's, × 67 iterations,
    # the work of 100 × 100): with 100 particles one seed in five of diamond-s2 settled on a
    # route around the wall 12.7 % longer than straight; 150 × 67 keeps every seed of the
    # diamonds within 1.6 % of it, and the triangle's and diamonds' mean costs are no worse,
    # in the same time.
    "quick": PsoSettings(
        outer=SwarmSettings(particles=150, iterations=67, patience=20),
        inner=SwarmSettings(particles=40, iterations=60, patience=8, shared_work=540),
        warm_start=True,
    ),
}


def apply_preset(scenario: Scenario, preset: Preset | None) -> Scenario:
    """The scenario with the preset's PSO settings; ``None`` keeps the scenario's own."""
    if preset is None:
        return scenario
    return scenario.model_copy(update={"pso": PRESETS[preset]})
