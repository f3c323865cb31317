"""Before a terrain-frame mission goes to ArduPilot: the vehicle has the terrain of every
waypoint loaded (libraries/AP_Terrain/TerrainGCS.cpp ``handle_terrain_check`` and
``send_terrain_report``).

A terrain-frame mission flies at heights above the autopilot's own terrain grid, which it
fills from the ground station (``terrain_data``: the link answers its TERRAIN_REQUESTs from
the plan's DEM). A TERRAIN_CHECK at a point makes the vehicle report whether it has the
terrain there (TERRAIN_REPORT ``spacing`` non-zero) and how many 4 × 4 grids it still waits for
(``pending``, over its whole cache); asking also makes it request that point's block. The
upload waits until every waypoint has terrain and nothing is pending, asking again every
second, for at most ``TERRAIN_WAIT_S``; then nothing is sent and the upload fails saying why.
"""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.layout import Mission
from gpso.vehicle.link import Link, Message

__all__ = [
    "TERRAIN_WAIT_S",
    "TerrainNotLoaded",
    "TerrainProgress",
    "await_terrain",
    "terrain_points",
]

#: The longest wait for the vehicle's terrain (s): ~2 s per 28 × 32 block it asks for.
TERRAIN_WAIT_S = 60.0
#: Terrain frames of mission items (plain and _INT).
TERRAIN_FRAMES = frozenset(
    {mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}
)


class TerrainNotLoaded(Exception):
    """The vehicle has not got the terrain of the mission's waypoints."""


def terrain_points(mission: Mission) -> set[tuple[int, int]]:
    """(lat, lon) in 1e-7 degrees of every item flown above the terrain."""
    return {
        (round(it.lat_deg * 1e7), round(it.lon_deg * 1e7))
        for it in mission.items
        if it.frame in TERRAIN_FRAMES
    }


class TerrainProgress:
    """What the vehicle has reported of the terrain at ``points`` (1e-7 degrees)."""

    def __init__(self, points: set[tuple[int, int]]) -> None:
        self.points = points
        self.have: set[tuple[int, int]] = set()
        self.pending: int | None = None

    def ask(self, link: Link) -> None:
        """A TERRAIN_CHECK at every point it has not reported terrain at yet."""
        for lat, lon in sorted(self.points - self.have):
            link.send(mavlink.MAVLink_terrain_check_message(lat, lon))

    def note(self, report: Message) -> None:
        """Take in a TERRAIN_REPORT (its ``pending`` is over the vehicle's whole cache)."""
        if (report.lat, report.lon) in self.points and report.spacing != 0:
            self.have.add((report.lat, report.lon))
        self.pending = report.pending

    @property
    def loaded(self) -> bool:
        return self.have == self.points and self.pending == 0

    def summary(self) -> str:
        waiting = "no report" if self.pending is None else f"{self.pending} 4x4 grids pending"
        return (
            f"terrain at {len(self.have)} of the mission's {len(self.points)} terrain-frame "
            f"waypoints ({waiting})"
        )


def await_terrain(link: Link, mission: Mission, wait_s: float = TERRAIN_WAIT_S) -> None:
    """Return once the vehicle reports terrain at every terrain-frame waypoint and none
    pending; TerrainNotLoaded after ``wait_s``."""
    progress = TerrainProgress(terrain_points(mission))
    if not progress.points:
        return
    deadline = time.monotonic() + wait_s
    asked = -1.0
    while time.monotonic() < deadline:
        if time.monotonic() - asked >= 1.0:
            asked = time.monotonic()
            progress.ask(link)
        msg = link.recv(["TERRAIN_REPORT"], 0.5)
        if msg is None:
            continue
        progress.note(msg)
        if progress.loaded:
            return
    raise TerrainNotLoaded(
        f"the vehicle has {progress.summary()} after {wait_s:g} s: a terrain-frame mission "
        "flies on the autopilot's terrain, so nothing was sent"
    )
