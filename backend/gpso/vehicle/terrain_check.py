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
from gpso.vehicle.link import Link

__all__ = ["TERRAIN_WAIT_S", "TerrainNotLoaded", "await_terrain", "terrain_points"]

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


def await_terrain(link: Link, mission: Mission, wait_s: float = TERRAIN_WAIT_S) -> None:
    """Return once the vehicle reports terrain at every terrain-frame waypoint and none
    pending; TerrainNotLoaded after ``wait_s``."""
    points = terrain_points(mission)
    if not points:
        return
    have: set[tuple[int, int]] = set()
    pending: int | None = None
    deadline = time.monotonic() + wait_s
    asked = -1.0
    while time.monotonic() < deadline:
        if time.monotonic() - asked >= 1.0:
            asked = time.monotonic()
            for lat, lon in sorted(points - have):
                link.send(mavlink.MAVLink_terrain_check_message(lat, lon))
        msg = link.recv(["TERRAIN_REPORT"], 0.5)
        if msg is None:
            continue
        if (msg.lat, msg.lon) in points and msg.spacing != 0:
            have.add((msg.lat, msg.lon))
        pending = msg.pending
        if have == points and pending == 0:
            return
    waiting = "no report" if pending is None else f"{pending} 4x4 grids still pending"
    raise TerrainNotLoaded(
        f"the vehicle has terrain at {len(have)} of the mission's {len(points)} terrain-frame "
        f"waypoints after {wait_s:g} s ({waiting}): a terrain-frame mission flies on the "
        "autopilot's terrain, so nothing was sent"
    )
