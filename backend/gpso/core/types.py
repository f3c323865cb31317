"""The enumerations shared by the models, the CLI, the API and the store, declared once.

They are ``Literal`` types rather than ``Enum`` classes: pydantic, typer, FastAPI's query
parameters and SQLAlchemy's ``Enum`` column all take them as they are, plain strings stay valid
values (plan.json, scenario files and tests spell them as strings), and mypy checks every use.
``values(T)`` gives the tuple of a type's values; ``parse(T, text)`` checks a string from outside
against it.
"""

from __future__ import annotations

from typing import Any, Literal, TypeVar, get_args

__all__ = [
    "ACTIVE",
    "FINISHED",
    "Algorithm",
    "AltitudeFrame",
    "Autopilot",
    "DroneStatus",
    "JobStatus",
    "Preset",
    "UploadOutcome",
    "parse",
    "values",
]

#: The planners: the paper's game (GPSO), its rigid-formation, independent and Stag Hunt
#: baselines, and one UAV's spherical-vector PSO.
Algorithm = Literal["gpso", "rigid", "independent", "stag-hunt", "spso"]
#: Budget presets (gpso.planner.presets).
Preset = Literal["paper", "quick"]
#: How mission altitudes are given to the autopilot (gpso.terrain.frame).
AltitudeFrame = Literal["relative", "terrain", "amsl"]
#: Which autopilot's mission dialect to write (gpso.vehicle.layout).
Autopilot = Literal["ardupilot", "px4"]
#: A plan job's state (gpso.jobs.service owns the transitions).
JobStatus = Literal["queued", "running", "done", "failed", "cancelled"]
#: How one vehicle's upload ended (gpso.vehicle.mission_protocol): read back and equal, refused,
#: or sent but not confirmed.
UploadOutcome = Literal["verified", "failed", "unknown"]
#: One drone's state in a fleet upload (gpso.vehicle.fleet): ``interrupted`` if the server stopped
#: mid-upload, so what the vehicle holds is unknown.
DroneStatus = Literal["pending", "uploading", UploadOutcome, "interrupted"]

#: Job states that never change again.
FINISHED: tuple[JobStatus, ...] = ("done", "failed", "cancelled")
#: Job states that still need the runner.
ACTIVE: tuple[JobStatus, ...] = ("queued", "running")

T = TypeVar("T", bound=str)


def values(kind: Any) -> tuple[str, ...]:
    """The values of a ``Literal`` type, in declaration order."""
    return tuple(get_args(kind))


def parse(choices: tuple[T, ...], text: str, what: str) -> T:
    """``text`` as one of ``choices`` (e.g. ``FINISHED``), or a ValueError naming ``what``."""
    for c in choices:
        if c == text:
            return c
    raise ValueError(f"{what} must be one of {', '.join(choices)}; got {text!r}")
