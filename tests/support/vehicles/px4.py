"""A vehicle behind the ``Link`` seam that keeps a mission as PX4 does.

Written from PX4's mission manager (``src/modules/mavlink/mavlink_mission.cpp``:
``handle_mission_count``, ``handle_mission_item_both``, ``parse_mavlink_mission_item``,
``format_mavlink_mission_item``), read as documentation, not copied; telemetry and timing as the
ArduCopter of tests/support/vehicles/ardupilot.py (a heartbeat, GPS, battery and home every second,
the awaited item requested again after a second of silence):

- its HEARTBEAT says MAV_AUTOPILOT_PX4; it has no home slot: item 0 is the first item sent;
- it requests items with MISSION_REQUEST_INT, and with MISSION_REQUEST after it has received a
  float MISSION_ITEM (and answers the readback in the same kind);
- an item other than the one it waits for is ignored (no NACK); a MISSION_COUNT while it waits
  for item 0 restarts the request, while it waits for a later item gets MAV_MISSION_ERROR (busy);
- positioned items only in the global frames 0, 3, 5 and 6 (the terrain frames 10 and 11:
  MAV_MISSION_UNSUPPORTED_FRAME), and only its NAV commands there (a DO_CHANGE_SPEED or a return
  to launch in a global frame: MAV_MISSION_UNSUPPORTED); commands without a position only in
  MAV_FRAME_MISSION (2); a refused item ends the transfer with that code;
- it keeps per command only what it uses (NAV_WAYPOINT: hold time, acceptance radius and yaw;
  take-off: yaw; landing: precision and yaw), whether the altitude is relative, the altitude as
  a 32-bit float, and for MAV_FRAME_MISSION items all seven parameters;
- once the transfer is complete, the last item again is answered with MAV_MISSION_ACCEPTED (the
  ground station missed the ACK), any other item with MAV_MISSION_ERROR.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Message
from tests.support.vehicles.ardupilot import ArduCopter

_GLOBAL = {mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT}
_RELATIVE = {mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
#: Its NAV commands in a global frame, and which of param1..param4 each keeps (1-based).
_NAV_KEEPS = {
    mavlink.MAV_CMD_NAV_WAYPOINT: (1, 2, 4),
    mavlink.MAV_CMD_NAV_LOITER_UNLIM: (3, 4),
    mavlink.MAV_CMD_NAV_LOITER_TIME: (1, 2, 3, 4),
    mavlink.MAV_CMD_NAV_LAND: (2, 4),
    mavlink.MAV_CMD_NAV_TAKEOFF: (4,),
}
#: Commands it takes in MAV_FRAME_MISSION (a part of its list: the ones a mission here may use).
_MISSION_FRAME = {
    mavlink.MAV_CMD_DO_CHANGE_SPEED,
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    mavlink.MAV_CMD_DO_JUMP,
    mavlink.MAV_CMD_DO_SET_HOME,
    mavlink.MAV_CMD_NAV_DELAY,
}


class Px4Copter(ArduCopter):
    """A PX4 multicopter's mission manager; ``stored`` rows as ArduCopter's."""

    AUTOPILOT = mavlink.MAV_AUTOPILOT_PX4

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.refused: list[tuple[int, int]] = []  # (seq, MAV_MISSION_RESULT) it answered

    def _parse(
        self, seq: int, frame: int, command: int, p: list[float], x: int, y: int, z: float
    ) -> tuple[int, tuple[Any, ...] | None]:
        """(MAV_MISSION_RESULT, the row it keeps)."""
        if frame in _GLOBAL | _RELATIVE:
            keeps = _NAV_KEEPS.get(command)
            if keeps is None:
                return mavlink.MAV_MISSION_UNSUPPORTED, None
            kept = [p[i] if i + 1 in keeps else 0.0 for i in range(4)]
            frame_back = 3 if frame in _RELATIVE else 0
            return mavlink.MAV_MISSION_ACCEPTED, (
                seq,
                frame_back,
                command,
                0,
                1,
                *kept,
                x,
                y,
                float(np.float32(z)),
            )
        if frame == mavlink.MAV_FRAME_MISSION:
            if command not in _MISSION_FRAME:
                return mavlink.MAV_MISSION_UNSUPPORTED, None
            return mavlink.MAV_MISSION_ACCEPTED, (seq, frame, command, 0, 1, *p, x, y, z)
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME, None

    def _handle(self, msg: Message) -> None:
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            if self.receiving is None:
                self.count, self.receiving = msg.count, []
            elif self.receiving:  # busy with a later item
                self._ack(mavlink.MAV_MISSION_ERROR)
                return
            self._request(0)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self.legacy = kind == "MISSION_ITEM"  # it answers in the kind it is sent
            seq = msg.seq
            if self.receiving is None:  # no transfer
                last = seq == len(self.stored) - 1
                self._ack(mavlink.MAV_MISSION_ACCEPTED if last else mavlink.MAV_MISSION_ERROR)
                return
            if seq != len(self.receiving):
                return  # not the one it waits for: ignored
            x, y = self.position(msg)
            params = [msg.param1, msg.param2, msg.param3, msg.param4]
            result, row = self._parse(seq, msg.frame, msg.command, params, x, y, msg.z)
            if row is None:
                self.refused.append((seq, result))
                self.receiving = None
                self._ack(result)
                return
            self.receiving.append(row)
            if len(self.receiving) < self.count:
                self._request(len(self.receiving))
            else:
                self.stored, self.receiving = self.receiving, None
                self._ack(mavlink.MAV_MISSION_ACCEPTED)
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = msg.seq
            if 0 <= seq < len(self.stored):
                row = self.stored[seq]
                seq_, frame, *rest = row
                if frame in (0, 3) and kind == "MISSION_REQUEST_INT":  # its int-mode frames
                    frame = {
                        0: mavlink.MAV_FRAME_GLOBAL_INT,
                        3: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                    }[frame]
                self.inbox.append(self._item((seq_, frame, *rest), kind == "MISSION_REQUEST"))
        else:  # the clear, the list request and the home request: as ArduCopter
            super()._handle(msg)
