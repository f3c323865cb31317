"""The files ground stations read, from the missions: QGroundControl .plan and QGC WPL 110.

A .plan is written as QGroundControl writes one: positioned items in frame 3 (relative), 0
(AMSL) or 10 (terrain) with ``Altitude``, ``AltitudeMode`` and ``AMSLAltAboveTerrain``, the
others in frame 2, and the planned home at the ground of the start, so that QGC computes each
waypoint's altitude as the plan means it.
"""

from __future__ import annotations

import io
import json
import zipfile
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.layout import PLAIN_FRAME, POSITIONED, Mission, MissionItem, MissionSettings

__all__ = ["to_qgc_plan", "to_wpl", "zip_missions"]

#: How QGroundControl writes each altitude frame in a .plan: the frame of a positioned item and
#: its ``AltitudeMode`` (QGC's AltMode: 1 relative to home, 2 AMSL, 4 the terrain frame).
_QGC_FRAME = {
    "relative": (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, 1),
    "amsl": (mavlink.MAV_FRAME_GLOBAL, 2),
    "terrain": (mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, 4),
}
#: QGroundControl's firmwareType values (MAV_AUTOPILOT).
_FIRMWARE = {"ardupilot": mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": mavlink.MAV_AUTOPILOT_PX4}


def _mission_items(mission: Mission) -> list[MissionItem]:
    """The items without ArduPilot's home item (a .plan carries home separately)."""
    return mission.items[1:] if mission.autopilot == "ardupilot" else mission.items


def to_qgc_plan(mission: Mission, settings: MissionSettings | None = None) -> dict[str, Any]:
    """A QGroundControl ``.plan`` document (JSON) for one UAV."""
    settings = settings or MissionSettings()
    frame, mode = _QGC_FRAME[settings.altitude_frame]
    items = []
    for n, it in enumerate(_mission_items(mission), start=1):
        params = [it.param1, it.param2, it.param3, it.param4, it.lat_deg, it.lon_deg, it.alt_m]
        item: dict[str, Any] = {
            "type": "SimpleItem",
            "autoContinue": bool(it.autocontinue),
            "command": it.command,
            "doJumpId": n,
        }
        if it.command in POSITIONED:
            item |= {
                "frame": frame,
                "AltitudeMode": mode,
                "Altitude": it.alt_m,
                "AMSLAltAboveTerrain": None,
            }
        else:
            item["frame"] = mavlink.MAV_FRAME_MISSION
            params[4:] = [0.0, 0.0, 0.0]
        item["params"] = [None if p != p else p for p in params]  # NaN (keep yaw) → null
        items.append(item)
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "gpso-gcs",
        "mission": {
            "version": 2,
            "firmwareType": _FIRMWARE[mission.autopilot],
            "vehicleType": mavlink.MAV_TYPE_QUADROTOR,
            "cruiseSpeed": settings.max_speed_mps,
            "hoverSpeed": settings.max_speed_mps,
            "plannedHomePosition": list(mission.home),
            "items": items,
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def to_wpl(mission: Mission) -> str:
    """The mission as ``QGC WPL 110`` text (the format of ArduPilot's ground stations): float
    coordinates, so the plain frames (3 relative, 0 AMSL, 10 terrain), as Mission Planner writes
    them. Line 0 is always home, which QGroundControl and Mission Planner read as home and not
    as an item: ArduPilot's own item 0, or for PX4 (which has no home item) the start's ground,
    its items following from 1."""
    items = mission.items
    if mission.autopilot != "ardupilot":
        lat, lon, alt = mission.home
        home = MissionItem(
            seq=0,
            frame=mavlink.MAV_FRAME_GLOBAL,
            command=mavlink.MAV_CMD_NAV_WAYPOINT,
            current=1,
            lat_deg=lat,
            lon_deg=lon,
            alt_m=alt,
        )
        items = [home, *(it.model_copy(update={"seq": it.seq + 1}) for it in items)]
    lines = ["QGC WPL 110"]
    for it in items:
        p4 = 0.0 if it.param4 != it.param4 else it.param4  # NaN is not a valid WPL number
        lines.append(
            "\t".join(
                [
                    str(it.seq),
                    str(it.current),
                    str(PLAIN_FRAME.get(it.frame, it.frame)),
                    str(it.command),
                    *(f"{v:.8f}" for v in (it.param1, it.param2, it.param3, p4)),
                    f"{it.lat_deg:.8f}",
                    f"{it.lon_deg:.8f}",
                    f"{it.alt_m:.6f}",
                    str(it.autocontinue),
                ]
            )
        )
    return "\n".join(lines) + "\n"


def zip_missions(missions: list[Mission], settings: MissionSettings | None = None) -> bytes:
    """All drones' missions, as ``<uav>.plan`` and ``<uav>.waypoints`` in one zip."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for m in missions:
            z.writestr(f"{m.uav_id}.plan", json.dumps(to_qgc_plan(m, settings), indent=2))
            z.writestr(f"{m.uav_id}.waypoints", to_wpl(m))
    return buf.getvalue()
