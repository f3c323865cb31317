"""The Plan model: the contract of ``plan.json`` (``gpso plan --out``, the API's job result).

Infinite costs (infeasible paths) are written as the JSON string ``"Infinity"`` and read back as
``float('inf')``: the optimiser's ∞ stays ∞ end to end.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from gpso.core.types import Algorithm
from gpso.scenario.certificate import Certificate
from gpso.scenario.models import Point3, Scenario

__all__ = [
    "Equilibrium",
    "Fingerprint",
    "History",
    "Metrics",
    "Plan",
    "PlanSummary",
    "TrialResult",
    "UavPlan",
]


class _Out(BaseModel):
    model_config = ConfigDict(extra="forbid", ser_json_inf_nan="strings")


class UavPlan(_Out):
    """One UAV's planned path in the local frame, with its speeds and costs."""

    id: str
    role: Literal["leader", "follower"]
    leader: str | None
    waypoints: list[Point3] = Field(description="[x, y, z_agl] incl. start and target.")
    ground: list[float] = Field(description="Ground elevation AMSL under each waypoint, metres.")
    segment_speeds: list[float] = Field(description="ν_n(k) per segment (Algorithm 4), m/s.")
    length_m: float = Field(description="True 3-D length, with the terrain under the path.")
    cost: float = Field(
        description="J(X_n) of eq. 1 at the plan (∞ if infeasible, in either safety model)."
    )
    cost_terms: tuple[float, float, float, float, float] = Field(
        description="Unweighted J1..J5 (formation, length², threat, altitude, smoothness)."
    )
    feasible: bool = Field(description="Its cost is finite: the optimiser's own verdict.")
    ffi: list[float] = Field(description="FFI ξ_n(k) of eq. 25 at every waypoint.")
    geo: list[Point3] | None = Field(None, description="[lat, lon, alt_amsl] once converted.")


class Metrics(_Out):
    """What the paper reports, and what an operator needs to trust a plan."""

    total_length_m: float
    min_obstacle_clearance_m: float | None = Field(
        description="Smallest horizontal gap between a UAV's body and an obstacle's surface along "
        "any segment; None without obstacles."
    )
    min_separation_m: float | None = Field(
        description="Centre distance of the pair of UAVs closest to its separation limit, along "
        "the timed trajectories (continuous in time, not only at waypoints); None for one UAV."
    )
    min_agl_m: float = Field(
        description="Lowest height above the terrain anywhere along the paths (exact)."
    )
    max_ffi: float
    ffi: dict[str, list[float]]
    nash_gap: float | None = Field(
        description="ε of the ε-Nash equilibrium: the largest cost decrease a follower finds by a "
        "fresh best-response search with the others fixed (equilibrium.method); None without "
        "followers."
    )
    nash_gap_relative: float | None = Field(
        None, description="The largest follower gap as a fraction of that follower's cost."
    )
    evaluations: int = Field(description="Cost-function evaluations used by the optimiser.")
    wall_s: float = Field(description="Planning wall time; the only field that varies by run.")
    leader_convergence_iteration: int | None = Field(
        None, description="Last outer iteration that improved the leader's best cost."
    )
    follower_convergence_iteration: int | None = Field(
        None, description="Last inner iteration that improved a follower's best cost."
    )
    leader_settled_iteration: int | None = Field(
        None,
        description="The paper's convergence measure (Fig. 6): the first outer iteration from "
        "which the leader's best cost stays within SETTLED_TOLERANCE (0.1 %) of its final value.",
    )
    follower_settled_iteration: int | None = Field(
        None,
        description="The same for the followers' best costs in the inner game of the final leader "
        "path (the latest of the followers).",
    )
    stopped_early_at: int | None = Field(
        None,
        description="Set when the operator finished the job early and kept its best plan so "
        "far: the outer iterations completed (of the budget's). The plan is certified like any "
        "other; the followers' equilibrium is not refined and its gap not measured.",
    )


class History(_Out):
    """Best costs per iteration, the data of the paper's Fig. 6."""

    leader: list[float] = Field(description="Leader's best cost after each outer iteration.")
    followers: dict[str, list[float]] = Field(
        description="Each follower's cost at the equilibrium of the leader's best strategy, after "
        "each outer iteration."
    )
    inner: dict[str, list[float]] = Field(
        description="Each follower's best cost per inner iteration, for the final leader path."
    )


class Equilibrium(_Out):
    """How close the plan is to a Stackelberg–Nash equilibrium."""

    follower_gaps: dict[str, float] = Field(
        description="Per follower: its cost at the plan minus its best response's cost (≥ 0)."
    )
    relative_gaps: dict[str, float] = Field(
        default_factory=dict,
        description="Per follower: its gap as a fraction of its cost at the plan (0 for ∞).",
    )
    layer_gaps: dict[int, float] = Field(
        default_factory=dict,
        description="Per layer of the hierarchy (1: the top leader's followers, 2: theirs, ...): "
        "the largest relative gap among its UAVs.",
    )
    method: str = Field("", description="How the best responses were searched (budget, seeds).")
    leader_profit: list[float] = Field(
        description="Leader's cost decrease in each outer iteration (0 = no profit)."
    )


class TrialResult(_Out):
    """One seed of a multi-trial run (the paper's Fig. 7 histograms)."""

    seed: int
    feasible: bool
    costs: dict[str, float]
    total_length_m: float


class PlanSummary(_Out):
    """One row of a comparison table (GPSO vs rigid vs independent)."""

    algorithm: Algorithm
    feasible: bool
    field_safe: bool | None
    total_length_m: float
    length_m: dict[str, float]
    min_obstacle_clearance_m: float | None
    min_separation_m: float | None
    max_ffi: float
    nash_gap: float | None
    evaluations: int
    wall_s: float


class Fingerprint(_Out):
    """What a plan was planned for (``gpso.terrain.fingerprint``): a plan is out of date once
    either differs from the working scenario's."""

    scenario: str = Field(
        description="sha256 of the scenario's flight-relevant fields (the world, the UAVs, "
        "the formation, the safety settings; not its name or the optimiser's settings)."
    )
    terrain: str = Field(description="sha256 of the terrain's heights as the planner read them.")


class Plan(_Out):
    """A planned formation flight; see docs/plan-json.md."""

    scenario: Scenario
    algorithm: Algorithm
    seed: int
    feasible: bool = Field(
        description="Field mode: every cost is finite and the certificate passes (safe along the "
        "whole planned and flown trajectories). Paper mode: every cost is finite (the paper's "
        "waypoint checks); such a plan is never uploaded without an override."
    )
    certificate: Certificate | None = Field(
        None,
        description="Every safety margin along the whole flight (None: planned before "
        "certificates existed; such a plan is not certified).",
    )
    uavs: list[UavPlan]
    segment_times: list[float] = Field(description="T_k per segment shared by all UAVs, s.")
    metrics: Metrics
    history: History
    equilibrium: Equilibrium
    trials: list[TrialResult] | None = None
    fingerprint: Fingerprint | None = Field(
        None,
        description="What it was planned for (None: planned before plans carried one; such a "
        "plan's terrain cannot be checked, and it goes to vehicles only with the override).",
    )

    @property
    def root(self) -> UavPlan:
        """The formation's root UAV (the top leader), wherever it is listed."""
        root_id = self.scenario.root().id
        return next(u for u in self.uavs if u.id == root_id)

    def summary(self) -> PlanSummary:
        """The numbers a comparison shows side by side."""
        m = self.metrics
        return PlanSummary(
            algorithm=self.algorithm,
            feasible=self.feasible,
            field_safe=None if self.certificate is None else self.certificate.field_safe,
            total_length_m=m.total_length_m,
            length_m={u.id: u.length_m for u in self.uavs},
            min_obstacle_clearance_m=m.min_obstacle_clearance_m,
            min_separation_m=m.min_separation_m,
            max_ffi=m.max_ffi,
            nash_gap=m.nash_gap,
            evaluations=m.evaluations,
            wall_s=m.wall_s,
        )
