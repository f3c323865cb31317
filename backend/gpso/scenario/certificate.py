"""The safety certificate every plan carries (``Plan.certificate``, docs/plan-json.md).

Each ``Check`` is one constraint measured along the whole trajectories by ``gpso.safety`` (plain
NumPy, independent of the planner's kernels): its smallest margin, where that is, and whether it
holds. ``margin_m`` ≥ 0 is a pass: for a lower limit (clearances) it is value − limit, for an
upper one (the band's ceiling, along the whole flight) limit − value.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from gpso.scenario.models import FlightModel, SafetyMode

__all__ = [
    "Certificate",
    "Check",
    "Constraint",
    "FlownFlight",
    "PathHighest",
    "Place",
    "Robustness",
]

Constraint = Literal[
    "obstacle_clearance",
    "separation",
    "terrain_clearance",
    "altitude_band",
    "flown_separation",
    "flown_obstacle_clearance",
    "flown_terrain_clearance",
]


class _Out(BaseModel):
    model_config = ConfigDict(extra="forbid", ser_json_inf_nan="strings")


class Place(_Out):
    """Where a check's smallest margin is."""

    uavs: list[str] = Field(description="The UAV, or the pair of UAVs.")
    obstacle: str | None = Field(None, description="The cylinder, for obstacle clearances.")
    segment: int = Field(description="k: the leg from waypoint k to waypoint k + 1.")
    time_s: float = Field(description="Mission time from leaving the starts.")
    x_m: float
    y_m: float
    alt_amsl_m: float = Field(description="True altitude there (of the first UAV).")


class Check(_Out):
    """One constraint along the whole flight."""

    constraint: Constraint
    value_m: float | None = Field(description="The smallest (largest, for the band) value met.")
    limit_m: float = Field(description="What the constraint requires of that value.")
    margin_m: float | None = Field(description="≥ 0 passes; None: nothing to check.")
    passed: bool
    where: Place | None
    message: str = Field(description="One sentence for the operator.")


class FlownFlight(_Out):
    """The missions as a multicopter flies them (point mass, ``model``), against the plan."""

    model: FlightModel
    duration_s: float = Field(description="Until the last UAV reaches its target.")
    planned_duration_s: float = Field(description="Σ T_k of Algorithm 4.")
    arrival_spread_s: list[float] = Field(
        description="Per waypoint k = 1 .. K+1: latest minus earliest arrival of the UAVs."
    )
    arrival_delay_s: list[float] = Field(
        description="Per waypoint k = 1 .. K+1: the latest arrival minus the planned time."
    )
    max_deviation_m: float = Field(description="Farthest any UAV gets from its planned path.")
    min_separation_m: float | None
    min_obstacle_clearance_m: float | None
    min_agl_m: float


class PathHighest(_Out):
    """The highest one UAV's path gets above the terrain, and where and when."""

    uav: str
    agl_m: float = Field(description="Highest height above the DEM along the whole path.")
    where: Place


class Robustness(_Out):
    """How far the flown formation may stray from the timed plan with every margin still held
    (``gpso.safety.robustness``): each bound for that error alone."""

    start_skew_s: float = Field(
        description="Largest shift between two UAVs' timetables (a skewed start, or one "
        "running late) under which every pair keeps its full separation r_i + r_j + d_s."
    )
    start_skew_capped: bool = Field(
        description="No pair fails within the scan's cap: the tolerance is at least this."
    )
    start_skew_pair: list[str] | None = Field(description="The pair that limits the skew.")
    start_skew_time_s: float | None = Field(
        description="Mission time of that pair's closest approach just past the tolerance."
    )
    along_track_m: float = Field(
        description="Largest error ahead of or behind the timed place along a UAV's own path: "
        "start_skew_s × slowest_speed_mps / 2."
    )
    slowest_speed_mps: float = Field(description="The slowest timed leg of any UAV.")
    across_track_m: float | None = Field(
        description="Largest 3-D error from the timed place with no contact (obstacle, "
        "another UAV, the ground) and the ceiling held; d_s is there to absorb it."
    )
    across_track_limited_by: Constraint | None = Field(
        description="The constraint whose margin sets across_track_m."
    )
    terrain_slope: float = Field(description="Steepest slope of the terrain (rise per metre).")

    def in_words(self) -> str:
        """One line for the operator, e.g. 'tolerates a start skew of 2.75 s (leader & f1),
        13.8 m along the track and 14.5 m across it (separation)'."""
        at_least = "at least " if self.start_skew_capped else ""
        pair = f" ({' & '.join(self.start_skew_pair)})" if self.start_skew_pair else ""
        across = (
            ""
            if self.across_track_m is None
            else f" and {self.across_track_m:.1f} m across it "
            f"({(self.across_track_limited_by or '').replace('_', ' ')})"
        )
        return (
            f"tolerates a start skew of {at_least}{self.start_skew_s:.2f} s{pair}, "
            f"{self.along_track_m:.1f} m along the track{across}"
        )


class Certificate(_Out):
    """Every safety constraint measured along the whole trajectories, planned and flown."""

    mode: SafetyMode = Field(description="The safety model the plan was optimised under.")
    field_safe: bool = Field(description="Every check passes.")
    checks: list[Check]
    flown: FlownFlight
    highest_agl: list[PathHighest] = Field(
        default_factory=list,
        description="Per UAV: its highest point above the terrain along its whole path.",
    )
    robustness: Robustness | None = Field(
        None, description="The tolerances of the timed plan (None: certified before they were)."
    )

    def failures(self) -> list[Check]:
        return [c for c in self.checks if not c.passed]
