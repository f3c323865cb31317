"""Is the mission read back from a vehicle the one sent? Compared as the autopilot keeps it.

An autopilot does not store a mission verbatim, and a byte-for-byte comparison would call every
real upload a mismatch. What each keeps, from its mission code:

- **ArduPilot** (AP_Mission.cpp, ``mavlink_int_to_mission_cmd`` / ``mission_cmd_to_mavlink_int``):
  slot 0 is the vehicle's own home, whatever was sent there (not compared); frames come back
  plain (5, 6, 11 as 0, 3, 10; a command without a position in 0); a waypoint keeps its hold
  (param1, whole seconds), a take-off and a landing param1, a loiter its radius (param3), a speed
  change its type, speed and throttle (param1..3, float32), a delay its seconds and UTC hour,
  minute and second (param1..4); altitudes are kept in whole
  centimetres (``z * 100.0f`` truncated), latitude and longitude in 1e-7°.
- **PX4** (mavlink_mission.cpp, ``parse_mavlink_mission_item`` / ``format_mavlink_mission_item``):
  no home slot; frames in its current mode (5/6 after MISSION_ITEM_INT); a waypoint keeps its
  hold, acceptance radius and yaw (param1, 2, 4), a loiter its radius and yaw, a landing its
  precision mode and yaw; items in MAV_FRAME_MISSION every parameter; altitudes as float32.
- any other autopilot: frames modulo the same ``_INT`` equivalence, a waypoint's hold and a
  speed change's speed.

Everything that decides where the vehicle flies and how fast is compared: command, position
(lat/lon exactly in 1e-7° from MISSION_ITEM_INT; to float32 resolution from a vehicle that only
speaks MISSION_ITEM), altitude to the centimetre, frame for positioned commands, the kept
parameters to float32 precision.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from gpso.core.types import Autopilot
from gpso.vehicle.layout import PLAIN_FRAME, POSITIONED, MissionItem
from gpso.vehicle.link import Message

__all__ = ["HOME_SLOT_AUTOPILOTS", "difference"]

#: Autopilots that put their own home in slot 0.
HOME_SLOT_AUTOPILOTS = frozenset({"ardupilot"})
_WP = mavlink.MAV_CMD_NAV_WAYPOINT
_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED
#: The parameters each autopilot keeps per command (1-based), beyond the position.
_KEPT: dict[Autopilot | None, dict[int, tuple[int, ...]]] = {
    "ardupilot": {
        _WP: (1,),
        _SPEED: (1, 2, 3),
        mavlink.MAV_CMD_NAV_TAKEOFF: (1,),
        mavlink.MAV_CMD_NAV_LAND: (1,),
        mavlink.MAV_CMD_NAV_LOITER_UNLIM: (3,),
        mavlink.MAV_CMD_NAV_DELAY: (1, 2, 3, 4),
    },
    "px4": {
        _WP: (1, 2, 4),
        _SPEED: (1, 2, 3, 4),
        mavlink.MAV_CMD_NAV_TAKEOFF: (4,),
        mavlink.MAV_CMD_NAV_LAND: (2, 4),
        mavlink.MAV_CMD_NAV_LOITER_UNLIM: (3, 4),
    },
    None: {_WP: (1,), _SPEED: (2,)},
}


def _frame(f: int) -> int:
    return int(PLAIN_FRAME.get(f, f))


def _same_place(it: MissionItem, msg: Message) -> bool:
    """Whether an item read back is where ``it`` was sent: latitude and longitude exactly in
    1e-7° from a MISSION_ITEM_INT; from a MISSION_ITEM, whose degrees are float32 on the wire,
    to that resolution (one float32 step, ~1 m: all such a vehicle can say); the altitude to
    the centimetre an autopilot truncates it to, plus the float32 rounding of the value."""
    if msg.get_type() == "MISSION_ITEM":
        lat, lon = (np.float32(v) for v in (it.lat_deg, it.lon_deg))
        step = np.abs(np.spacing([lat, lon]))  # negative below 0: its size
        horizontal = bool(abs(msg.x - lat) <= step[0] and abs(msg.y - lon) <= step[1])
    else:
        horizontal = (int(msg.x), int(msg.y)) == (round(it.lat_deg * 1e7), round(it.lon_deg * 1e7))
    tolerance = 0.01 + 2 * float(abs(np.spacing(np.float32(it.alt_m))))
    return horizontal and _same(float(msg.z), it.alt_m, tolerance)


def _same(a: float, b: float, tol: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= tol


def difference(
    sent: list[MissionItem], got: list[Message], autopilot: Autopilot | None
) -> str | None:
    """What differs between the mission sent and the items read back (None: the same, as
    ``autopilot`` keeps it; None for an autopilot other than ArduPilot and PX4)."""
    if len(got) != len(sent):
        return f"read back {len(got)} items, sent {len(sent)}"
    kept = _KEPT[autopilot]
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
        for k in kept.get(it.command, ()):
            want, have = getattr(it, f"param{k}"), float(getattr(msg, f"param{k}"))
            if not _same(have, want, 1e-4 * max(1.0, abs(want))):
                return f"item {it.seq}: param{k} {have:g} read back, {want:g} sent"
    return None
