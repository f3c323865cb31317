"""A scripted PX4 multicopter that flies: its commander's commands and modes, its navigator's
take-off, hold (loiter), reposition, mission, RTL and land, and its telemetry, as a kinematic
model (tests/support/vehicles/kinematics.py) on the fleet's simulated clock.

What it follows (PX4/PX4-Autopilot):

- src/modules/commander/Commander.cpp ``Commander::handle_command``: COMPONENT_ARM_DISARM
  (param1 rounded: 1 arm, 0 disarm, else "Unsupported ARM_DISARM param"; 21196 in param2
  forces; a refusal is TEMPORARILY_REJECTED), DO_SET_MODE (param1's custom-mode flag, param2
  the main mode, param3 the sub mode: AUTO's LOITER, MISSION, RTL, TAKEOFF, LAND; LAND always
  allowed), NAV_TAKEOFF (AUTO_TAKEOFF), NAV_RETURN_TO_LAUNCH ("Returning to launch"),
  NAV_LAND (forced, "Landing at current position"), MISSION_START (a valid mission and first
  item: AUTO_MISSION and armed; else "Mission start denied! No valid mission"),
  DO_REPOSITION (param2 bit 0 must ask for the mode change, else UNSUPPORTED: AUTO_LOITER, the
  navigator flies to param5/6/7); ``Commander::arm`` ("Armed by external command", the
  pre-flight checks: a 3-D GPS fix) and ``Commander::disarm`` ("Disarming denied: not
  landed");
- src/modules/commander/px4_custom_mode.h: custom_mode = main mode << 16 | sub mode << 24;
- src/lib/geo/geo.cpp ``MapProjection::project`` / ``reproject``: the azimuthal equidistant
  projection (R = 6371 km) between latitude/longitude and the local north/east frame;
- src/modules/navigator: takeoff.cpp (climb where it stands to the command's altitude at
  MPC_TKO_SPEED, then hold there), loiter.cpp (hold: stop where it is; a reposition: fly
  there and hold), mission_block.cpp ``is_mission_item_reached_or_completed`` (a waypoint within
  its acceptance radius, else NAV_ACC_RAD; then its hold of time_inside; a delay: its time),
  mission.cpp (DO_CHANGE_SPEED sets the cruise speed; the end of the mission: hold), rtl.cpp
  (climb to RTL_RETURN_ALT, fly home, land), land.cpp (descend at MPC_LAND_SPEED; landed:
  disarmed, as the land detector and COM_DISARM_LAND do).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Message, Vehicle
from tests.support.vehicles.autopilot import Param, State
from tests.support.vehicles.kinematics import Array, Flying, Leg
from tests.support.vehicles.px4 import MissionItemS, Px4

__all__ = ["AUTO", "LAND_SUB", "LOITER", "MISSION_SUB", "RTL_SUB", "TAKEOFF_SUB", "FlyingPx4"]

#: px4_custom_mode.h: PX4_CUSTOM_MAIN_MODE_AUTO and its sub modes.
AUTO = 4
TAKEOFF_SUB, LOITER, MISSION_SUB, RTL_SUB, LAND_SUB = 2, 3, 4, 5, 6
#: CONSTANTS_RADIUS_OF_EARTH (m), lib/geo.
RADIUS = 6371000.0
#: Commander::handle_command: the force value of COMPONENT_ARM_DISARM.
FORCE = 21196


def project(ref: tuple[float, float], lat: float, lon: float) -> tuple[float, float]:
    """MapProjection::project: metres north and east of ``ref`` (degrees)."""
    rl, rn = math.radians(ref[0]), math.radians(ref[1])
    la, lo = math.radians(lat), math.radians(lon)
    cos_d = math.cos(lo - rn)
    arg = max(-1.0, min(1.0, math.sin(rl) * math.sin(la) + math.cos(rl) * math.cos(la) * cos_d))
    c = math.acos(arg)
    k = c / math.sin(c) if abs(c) > 0 else 1.0
    x = k * (math.cos(rl) * math.sin(la) - math.sin(rl) * math.cos(la) * cos_d) * RADIUS
    y = k * math.cos(la) * math.sin(lo - rn) * RADIUS
    return x, y


def reproject(ref: tuple[float, float], x: float, y: float) -> tuple[float, float]:
    """MapProjection::reproject: latitude and longitude (degrees) of x north, y east of
    ``ref``."""
    rl, rn = math.radians(ref[0]), math.radians(ref[1])
    xr, yr = x / RADIUS, y / RADIUS
    c = math.hypot(xr, yr)
    if c == 0:
        return ref
    sc, cc = math.sin(c), math.cos(c)
    lat = math.asin(cc * math.sin(rl) + xr * sc * math.cos(rl) / c)
    lon = rn + math.atan2(yr * sc, c * math.cos(rl) * cc - xr * math.sin(rl) * sc)
    return math.degrees(lat), math.degrees(lon)


class FlyingPx4(Flying, Px4):
    """A PX4 (the mission manager of ``Px4``) that flies."""

    def __init__(self, vehicle: Vehicle, state: State | None = None, **flying: Any) -> None:
        """``flying``: ``Flying``'s gps_noise_m and clock_error_ms."""
        super().__init__(vehicle, state, **flying)
        self.sub_mode = LOITER  # on the ground, PX4 reads "hold"
        self.cruise = self.state.params["MPC_XY_CRUISE"].value
        self.mission_seq_now = 0
        self.reached_at_ms: int | None = None
        #: (time ms, sub mode) of every mode it entered; when it left each mission item.
        self.modes: list[tuple[int, int]] = []
        self.left_at: dict[int, int] = {}

    def default_params(self) -> dict[str, Param]:
        """PX4's, with its take-off (MIS_TAKEOFF_ALT, MPC_TKO_SPEED) and landing speed."""
        return {
            **super().default_params(),
            "MIS_TAKEOFF_ALT": Param(2.5),
            "MPC_TKO_SPEED": Param(1.5),
            "MPC_LAND_SPEED": Param(0.7),
        }

    @property
    def departed(self) -> bool:
        return 0 in self.left_at

    @property
    def mode_label(self) -> str:
        names = {TAKEOFF_SUB: "takeoff", LOITER: "hold", MISSION_SUB: "auto", RTL_SUB: "rtl"}
        return {**names, LAND_SUB: "land"}.get(self.sub_mode, str(self.sub_mode))

    @property
    def departure_ms(self) -> int:
        """When it left its start (mission item 0, the start itself, completed), on its clock."""
        return self.left_at[0]

    # ---------------------------------------------------------------- where it is
    @property
    def ref(self) -> tuple[float, float]:
        return self.state.home[0], self.state.home[1]

    def position(self) -> tuple[int, int, int]:
        lat, lon = reproject(self.ref, float(self.body.pos[0]), float(self.body.pos[1]))
        return (
            round(lat * 1e7),
            round(lon * 1e7),
            round((self.state.home[2] + self.body.pos[2]) * 1000),
        )

    def offset(self, lat: int, lng: int, north: float, east: float) -> tuple[int, int]:
        x, y = project(self.ref, lat * 1e-7, lng * 1e-7)
        la, lo = reproject(self.ref, x + north, y + east)
        return round(la * 1e7), round(lo * 1e7)

    def local(self, lat: float, lon: float, alt_amsl: float) -> Array:
        north, east = project(self.ref, lat, lon)
        return np.array([north, east, alt_amsl - self.state.home[2]])

    def mission_seq(self) -> int:
        return self.mission_seq_now

    def pre_arm_problem(self) -> str | None:
        if self.state.satellites < 6:
            return "Preflight Fail: GPS fix too low"
        return None

    # ---------------------------------------------------------------- commands
    def handle_command_long(self, msg: Message) -> None:
        if msg.target_system not in (0, self.sysid):
            return
        handlers = {
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            mavlink.MAV_CMD_DO_SET_MODE: self._do_set_mode,
            mavlink.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: self._return_to_launch,
            mavlink.MAV_CMD_NAV_LAND: self._land_here,
            mavlink.MAV_CMD_MISSION_START: self._mission_start,
            mavlink.MAV_CMD_DO_REPOSITION: self._reposition,
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: self._message_interval,
        }
        handler = handlers.get(msg.command)
        if handler is None:
            super().handle_command_long(msg)
            return
        result = handler(msg)
        self.send(
            mavlink.MAVLink_command_ack_message(msg.command, result, 0, 0, *self._sender(msg))
        )

    def _takeoff(self, msg: Message) -> int:
        return self._mode(TAKEOFF_SUB, msg.param7)

    def _return_to_launch(self, msg: Message) -> int:
        return self._mode(RTL_SUB)

    def _land_here(self, msg: Message) -> int:
        return self._mode(LAND_SUB)

    def _message_interval(self, msg: Message) -> int:
        return self.set_interval(int(msg.param1), int(msg.param2))

    def _arm_disarm(self, msg: Message) -> int:
        action = round(msg.param1)
        forced = round(msg.param2) == FORCE
        if action == 1:
            return self._arm(not forced)
        if action == 0:
            if not self.state.armed:
                return int(mavlink.MAV_RESULT_ACCEPTED)
            if not self.body.landed and not forced:
                self._text("Disarming denied: not landed")
                return int(mavlink.MAV_RESULT_TEMPORARILY_REJECTED)
            self._disarm()
            return int(mavlink.MAV_RESULT_ACCEPTED)
        self._text(f"Unsupported ARM_DISARM param: {msg.param1:.3f}")
        return int(mavlink.MAV_RESULT_UNSUPPORTED)

    def _arm(self, checks: bool) -> int:
        if self.state.armed:
            return int(mavlink.MAV_RESULT_ACCEPTED)
        if checks and (problem := self.pre_arm_problem()) is not None:
            self._text(problem)
            return int(mavlink.MAV_RESULT_TEMPORARILY_REJECTED)
        self.state.armed = True
        self._text("Armed by external command")
        return int(mavlink.MAV_RESULT_ACCEPTED)

    def _disarm(self) -> None:
        self.state.armed = False
        self.state.running = False
        self._text("Disarmed by external command")

    def _do_set_mode(self, msg: Message) -> int:
        if not int(msg.param1) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return int(mavlink.MAV_RESULT_TEMPORARILY_REJECTED)
        if int(msg.param2) != AUTO or int(msg.param3) not in (
            TAKEOFF_SUB,
            LOITER,
            MISSION_SUB,
            RTL_SUB,
            LAND_SUB,
        ):
            self._text("Unsupported auto mode")
            return int(mavlink.MAV_RESULT_TEMPORARILY_REJECTED)
        return self._mode(int(msg.param3))

    def _mode(self, sub: int, alt: float = math.nan) -> int:
        """The mode change and what the navigator starts in it (``alt``: a take-off's
        altitude AMSL; NaN: MIS_TAKEOFF_ALT above home)."""
        b = self.body
        if sub == TAKEOFF_SUB:
            up = (
                alt - self.state.home[2]
                if math.isfinite(alt)
                else self.state.params["MIS_TAKEOFF_ALT"].value
            )
            b.leg = Leg(b.pos.copy(), np.array([b.pos[0], b.pos[1], max(up, b.pos[2])]), stop=True)
            b.braking = b.landing = False
        elif sub == LOITER:
            b.leg, b.braking, b.landing = None, True, False
        elif sub == MISSION_SUB:
            if not self.mission:
                self._text("Mission start denied! No valid mission")
                return int(mavlink.MAV_RESULT_DENIED)
            self._start_item(self.mission_seq_now)
        elif sub == RTL_SUB:
            self._text("Returning to launch")
            top = max(self.state.params["RTL_RETURN_ALT"].value, float(b.pos[2]))
            b.leg = Leg(b.pos.copy(), np.array([b.pos[0], b.pos[1], top]), stop=True)
            b.braking, b.landing, b.stage = False, False, "climb"
        elif sub == LAND_SUB:
            self._text("Landing at current position")
            b.leg, b.braking, b.landing = None, False, True
        self.state.running = sub == MISSION_SUB
        self.sub_mode = sub
        self.modes.append((self.now_ms, sub))
        return int(mavlink.MAV_RESULT_ACCEPTED)

    def _mission_start(self, msg: Message) -> int:
        if not self.mission:
            self._text("Mission start denied! No valid mission")
            return int(mavlink.MAV_RESULT_DENIED)
        if not (math.isfinite(msg.param1) and -1 <= msg.param1 < len(self.mission)):
            return int(mavlink.MAV_RESULT_DENIED)
        if msg.param1 >= 0:
            self.mission_seq_now = int(msg.param1)
        if self._arm(True) != mavlink.MAV_RESULT_ACCEPTED:
            self._text("Mission start denied")
            return int(mavlink.MAV_RESULT_TEMPORARILY_REJECTED)
        return self._mode(MISSION_SUB)

    def _reposition(self, msg: Message) -> int:
        flags = int(msg.param2)
        if (flags & 1) == 0 or (flags & ~1) != 0:
            return int(mavlink.MAV_RESULT_UNSUPPORTED)
        self._mode(LOITER)
        b = self.body
        b.braking = False
        b.leg = Leg(b.pos.copy(), self.local(msg.param5, msg.param6, msg.param7), stop=True)
        return int(mavlink.MAV_RESULT_ACCEPTED)

    # ---------------------------------------------------------------- the mission
    def _item_place(self, it: MissionItemS) -> Array:
        alt = it.altitude + (self.state.home[2] if it.altitude_is_relative else 0.0)
        return self.local(it.lat, it.lon, alt)

    def _start_item(self, seq: int) -> None:
        """Mission::set_mission_items: the DO items run on the way, the next position item is
        flown to (stopping on it: PX4's multicopter mission does not cut corners here)."""
        while seq < len(self.mission):
            it = self.mission[seq]
            if it.nav_cmd == mavlink.MAV_CMD_DO_CHANGE_SPEED:
                if it.params[1] > 0:
                    self.cruise = it.params[1]
                seq += 1
                continue
            break
        self.mission_seq_now = seq
        self.reached_at_ms = None
        b = self.body
        if seq >= len(self.mission):  # the end: hold
            self.state.running = False
            self._mode(LOITER)
            return
        it = self.mission[seq]
        # the next setpoint starts where the vehicle is, with the speed it has (PX4's
        # trajectory generator goes on from the vehicle's state when a waypoint is reached
        # within its acceptance radius: the corner is cut, nothing is gained)
        landing = it.nav_cmd == mavlink.MAV_CMD_NAV_LAND
        stop = landing or it.time_inside > 0 or self._next_position(seq) is None
        speed = b.leg.speed if b.leg is not None and not b.leg.stop else 0.0
        place = self._item_place(it)
        if landing:  # land.cpp: over the item's place, then down
            place[2] = b.pos[2]
        b.leg = Leg(b.pos.copy(), place, stop=stop, speed=speed)
        b.braking = False

    def _next_position(self, seq: int) -> MissionItemS | None:
        for it in self.mission[seq + 1 :]:
            if it.nav_cmd != mavlink.MAV_CMD_DO_CHANGE_SPEED:
                return it
        return None

    def _mission_step(self) -> None:
        """mission_block.cpp ``is_mission_item_reached_or_completed``: a waypoint is reached
        once the vehicle is within the acceptance radius of it (where the setpoint is does not
        matter), then its hold runs."""
        b = self.body
        if b.leg is None:
            return
        it = self.mission[self.mission_seq_now]
        if it.nav_cmd == mavlink.MAV_CMD_NAV_LAND:
            if b.leg.done:
                b.leg, b.landing = None, True
            return
        radius = (
            it.acceptance_radius
            if it.acceptance_radius > 0
            else self.state.params["NAV_ACC_RAD"].value
        )
        if float(np.linalg.norm(b.pos - b.leg.dest)) > radius:
            return
        if self.reached_at_ms is None:
            self.reached_at_ms = self.now_ms
            self.send(mavlink.MAVLink_mission_item_reached_message(self.mission_seq_now))
        if (self.now_ms - self.reached_at_ms) / 1000.0 < it.time_inside:
            return
        self.left_at[self.mission_seq_now] = self.now_ms
        self._start_item(self.mission_seq_now + 1)
        self.send(mavlink.MAVLink_mission_current_message(self.mission_seq_now))

    # ---------------------------------------------------------------- flying
    def fly(self, dt: float) -> None:
        b = self.body
        if not self.state.armed:
            b.vel[:] = 0.0
            return
        p = self.state.params
        if self.sub_mode == MISSION_SUB and self.state.running and not b.landing:
            self._mission_step()
        if self.sub_mode == RTL_SUB:
            self.body.return_home()
        if b.landing:
            if b.descend(dt, p["MPC_LAND_SPEED"].value):
                self._text("Landing detected")
                self._disarm()
        elif self.sub_mode == TAKEOFF_SUB:
            b.step(dt, 0.0, p["MPC_ACC_HOR"].value, p["MPC_TKO_SPEED"].value, 1.0)
            if b.leg is not None and b.leg.done:  # takeoff done: the commander holds
                self.sub_mode = LOITER
                b.leg = Leg(b.pos.copy(), b.pos.copy(), stop=True)
        else:
            b.step(
                dt,
                self.cruise,
                p["MPC_ACC_HOR"].value,
                p["MPC_Z_V_AUTO_UP"].value,
                p["MPC_Z_V_AUTO_DN"].value,
            )
        b.settle()

    # ---------------------------------------------------------------- telemetry
    def heartbeat(self) -> Message:
        msg = super().heartbeat()
        msg.custom_mode = (AUTO << 16) | (self.sub_mode << 24)
        return msg
