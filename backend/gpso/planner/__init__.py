"""The planner: ``plan(scenario, algorithm, seed, progress) -> Plan`` (``gpso.planner.run``) and
what its callers need beside it. Pure computation, no I/O except reading the scenario's DEM."""

from gpso.planner.game import Cancelled, OuterProgress, ProgressCallback, StopSignal
from gpso.planner.presets import PRESETS, apply_preset
from gpso.planner.run import plan

__all__ = [
    "PRESETS",
    "Cancelled",
    "OuterProgress",
    "ProgressCallback",
    "StopSignal",
    "apply_preset",
    "plan",
]
