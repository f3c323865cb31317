"""Field safety: the certificate of a plan, the flight as an autopilot flies it, and the rule
that decides whether anything may reach a drone.

Pure computation on plain NumPy (and one compiled time loop), independent of the planner's
kernels: the certificate is how the planner's own feasibility is checked.
"""

from gpso.safety.certificate import TimedPaths, certify, field_safe
from gpso.safety.flight import Flight, fly
from gpso.safety.timing import MAX_SPEED_MPS, MIN_SPEED_MPS, leg_commands

__all__ = [
    "MAX_SPEED_MPS",
    "MIN_SPEED_MPS",
    "Flight",
    "TimedPaths",
    "certify",
    "field_safe",
    "fly",
    "leg_commands",
]
