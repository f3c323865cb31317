"""Is the mission read back from a vehicle the one sent? Compared as the autopilot keeps it.

An autopilot does not store a mission verbatim, and a byte-for-byte comparison would call every
real upload a mismatch. What each keeps, from its mission code:

- **ArduPilot** (``AP_Mission.cpp``, ``mavlink_int_to_mission_cmd``): slot 0 is the vehicle's own
  home, whatever was sent there (it is not compared; the caller reports it); frames are
  normalised (the ``_INT`` frames 5, 6, 11 come back as 0, 3, 10, and a command without a
  position as 0); NAV_WAYPOINT keeps only param1 (hold time); DO_CHANGE_SPEED keeps the speed
  (param2); altitudes in centimetres; latitude and longitude in 1e-7°.
- **PX4** and any other autopilot: frames compared modulo the same ``_INT`` equivalence, a
  command without a position by its parameters only, the same kept parameters.

Everything that decides where the vehicle flies and how fast is compared: command, position
(lat/lon exactly in 1e-7°, altitude to the centimetre), frame for positioned commands, hold time,
speed.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.layout import PLAIN_FRAME, POSITIONED, MissionItem
from gpso.vehicle.link import Message

__all__ = ["HOME_SLOT_AUTOPILOTS", "autopilot_of", "difference"]

#: Autopilots that put their own home in slot 0.
HOME_SLOT_AUTOPILOTS = frozenset({"ardupilot"})
#: The parameters each command keeps (1-based), beyond the position.
_KEPT = {mavlink.MAV_CMD_NAV_WAYPOINT: (1,), mavlink.MAV_CMD_DO_CHANGE_SPEED: (2,)}


def autopilot_of(heartbeat: Message) -> str:
    """``ardupilot``, ``px4`` or ``generic``, from a HEARTBEAT's autopilot field."""
    return {mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA: "ardupilot", mavlink.MAV_AUTOPILOT_PX4: "px4"}.get(
        getattr(heartbeat, "autopilot", -1), "generic"
    )


def _frame(f: int) -> int:
    return int(PLAIN_FRAME.get(f, f))


def _same_place(it: MissionItem, msg: Message) -> bool:
    """Whether an item read back is where ``it`` was sent: latitude and longitude exactly in
    1e-7° from a MISSION_ITEM_INT; from a legacy MISSION_ITEM, whose degrees are float32 on the
    wire, to that resolution (one float32 step, ~1 m: a vehicle answering MISSION_REQUEST
    cannot say more); the altitude to the centimetre."""
    if msg.get_type() == "MISSION_ITEM":
        lat, lon = (np.float32(v) for v in (it.lat_deg, it.lon_deg))
        step = np.abs(np.spacing([lat, lon]))  # negative below 0: its size
        horizontal = bool(abs(msg.x - lat) <= step[0] and abs(msg.y - lon) <= step[1])
    else:
        horizontal = (int(msg.x), int(msg.y)) == (round(it.lat_deg * 1e7), round(it.lon_deg * 1e7))
    return horizontal and _same(float(msg.z), it.alt_m, 0.01)


def _same(a: float, b: float, tol: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= tol


def difference(sent: list[MissionItem], got: list[Message], autopilot: str) -> str | None:
    """What differs between the mission sent and the items read back (None: the same, as
    ``autopilot`` keeps it)."""
    if len(got) != len(sent):
        return f"read back {len(got)} items, sent {len(sent)}"
    for it, msg in zip(sent, got, strict=True):
        if it.seq == 0 and autopilot in HOME_SLOT_AUTOPILOTS:
            continue  # the vehicle's own home
        if msg.seq != it.seq:
            return f"item {it.seq}: seq {msg.seq} read back"
        if msg.command != it.command:
            return f"item {it.seq}: command {msg.command} read back, {it.command} sent"
        if it.command in POSITIONED:
            if _frame(msg.frame) != _frame(it.frame):
                return f"item {it.seq}: frame {msg.frame} read back, {it.frame} sent"
            if not _same_place(it, msg):
                return f"item {it.seq}: position differs when read back"
        for k in _KEPT.get(it.command, ()):
            want, have = getattr(it, f"param{k}"), float(getattr(msg, f"param{k}"))
            if not _same(have, want, 1e-4):
                return f"item {it.seq}: param{k} {have:g} read back, {want:g} sent"
    return None
