"""A scripted ArduCopter that flies: its modes, arming, its AUTO mission (take-off, waypoints,
speed changes, the timed wait, loiter, land, RTL), BRAKE, RTL and LAND, and its telemetry, as a
kinematic model on a simulated clock shared by the whole fleet (``SimWorld``), so that a 100 s
mission flies in a second or two of test time.

What it follows, function by function (ArduPilot/ardupilot):

- ArduCopter/GCS_Mavlink.cpp ``handle_command_long_packet``: COMPONENT_ARM_DISARM (arm with
  the checks unless param2 is 2989; disarm only landed unless param2 is 21196), MISSION_START
  (armed, then AUTO), NAV_RETURN_TO_LAUNCH and NAV_LAND (a mode change each);
  libraries/GCS_MAVLink/GCS_Common.cpp ``handle_command_do_set_mode`` (param1 with
  MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 the mode number) and ``set_message_interval``
  (0: the default rate, −1: stop, otherwise µs, clamped to 1 ms .. 60 s);
- ArduCopter/mode.h ``Mode::Number`` (AUTO 3, GUIDED 4, LOITER 5, RTL 6, LAND 9, BRAKE 17),
  mode.cpp ``Copter::set_mode`` (a refused mode keeps the old one and says so),
  mode_guided.cpp ``ModeGuided::allows_arming`` (always from a ground station), mode_auto.cpp
  ``ModeAuto::allows_arming`` (only with AUTO_OPTIONS' AllowArming, not modelled: never) and
  ``ModeAuto::init`` (a mission must be present; armed on the ground it must start with a
  take-off: "Auto: Missing Takeoff Cmd");
- AP_Arming_Copter.cpp ``arm_checks`` ("Mode not armable") and the GPS pre-arm check (a 3-D
  fix: "PreArm: Need 3D Fix"); SYS_STATUS' MAV_SYS_STATUS_PREARM_CHECK bit healthy when the
  pre-arm checks pass;
- mode_auto.cpp: ``start_command`` / ``verify_command`` for the modelled commands:
  ``takeoff_start`` (climb where it stands to the item's altitude above home, at least 1 m
  more when landed), ``do_nav_wp`` / ``verify_nav_wp`` (reached, then the hold of param1 whole
  seconds: "Reached command #n"), ``set_next_wp`` (no stop at a waypoint followed by a
  waypoint, unless it holds), ``do_nav_delay`` / ``verify_nav_delay`` (a UTC time of day when
  param1 ≤ 0: ``AP_RTC::get_time_utc``, a day later when the time has passed; "Delaying n
  sec"; the vehicle keeps the submode it had, holding its place), ``do_change_speed``
  (groundspeed type: the horizontal speed from then on), ``do_land`` / ``verify_land``
  (landed: disarmed), LOITER_UNLIM (never completes), ``exit_mission`` (loiter where it is);
- AP_Mission.cpp ``update`` / ``advance_current_nav_cmd``: DO commands after a NAV command run
  when it starts; MISSION_CURRENT and MISSION_ITEM_REACHED as GCS_Common sends them;
- libraries/AP_Common/Location.cpp ``offset_latlng`` / ``get_distance_NE``: the flat-earth
  conversion between latitude/longitude and metres north and east that the firmware uses.

The flight itself is a kinematic model, not the firmware's controllers: AC_WPNav's position
target moves along each leg at the commanded horizontal speed (WPNAV_SPEED, or the
DO_CHANGE_SPEED), speeding up and braking at WPNAV_ACCEL and within WPNAV_SPEED_UP/DN, and
stops on a waypoint it must stop at; a waypoint it passes is reached once the target is on it
and the vehicle within WPNAV_RADIUS (``AC_WPNav::update_wpnav``). The vehicle follows the target
as AC_PosControl does, with its P gain of 1 /s and at most the acceleration of a 30° lean
(ANGLE_MAX). BRAKE stops at 7.5 m/s² (mode_brake.cpp BRAKE_MODE_DECEL_RATE), LAND descends at
LAND_SPEED_HIGH (WPNAV_SPEED_DN) to 10 m then LAND_SPEED, RTL climbs to RTL_ALT,
flies home and lands. GPS noise (``gps_noise_m``, seeded) is added to what it reports.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Message, Vehicle
from tests.support.vehicles.ardupilot import (
    CHANGE_SPEED,
    LAND,
    LOITER_UNLIM,
    NAV_DELAY,
    RTL,
    TAKEOFF,
    WP,
    ArduCopter,
    Command,
)
from tests.support.vehicles.autopilot import Param, State
from tests.support.vehicles.kinematics import Array, Flying, Leg, SimClock, SimWorld

__all__ = ["BRAKE", "FlyingArduCopter", "SimClock", "SimWorld"]

#: ArduCopter/mode.h Mode::Number.
AUTO, GUIDED, LOITER, RTL_MODE, LAND_MODE, BRAKE = 3, 4, 5, 6, 9, 17
#: GCS.h: the force values of COMPONENT_ARM_DISARM's param2.
FORCE_ARM, FORCE_DISARM = 2989.0, 21196.0
#: libraries/AP_Common/Location.h.
LOCATION_SCALING_FACTOR = 0.011131884502145034
LOCATION_SCALING_FACTOR_INV = 89.83204953368922
#: mode_brake.cpp BRAKE_MODE_DECEL_RATE (cm/s²), as m/s².
BRAKE_DECEL = 7.5
#: mode_land.cpp: LAND_SPEED applies below LAND_ALT_LOW (1000 cm).
LAND_ALT_LOW = 10.0


def offset_latlng(lat: int, lng: int, north: float, east: float) -> tuple[int, int]:
    """Location.cpp ``offset_latlng``: 1e-7° moved by metres north and east (the longitude
    scaled at the mid latitude)."""
    dlat = north * LOCATION_SCALING_FACTOR_INV
    scale = max(math.cos(math.radians((lat + dlat / 2) * 1e-7)), 0.01)
    dlng = east * LOCATION_SCALING_FACTOR_INV / scale
    return round(lat + dlat), round(lng + dlng)


def distance_ne(lat: int, lng: int, lat2: int, lng2: int) -> tuple[float, float]:
    """Location.cpp ``get_distance_NE``: metres north and east from (lat, lng) to (lat2, lng2)."""
    scale = max(math.cos(math.radians((lat + lat2) / 2 * 1e-7)), 0.01)
    return (lat2 - lat) * LOCATION_SCALING_FACTOR, (lng2 - lng) * LOCATION_SCALING_FACTOR * scale


class FlyingArduCopter(Flying, ArduCopter):
    """An ArduCopter (the mission protocol of ``ArduCopter``) that flies its mission. ``world``
    is the fleet's clock; ``clock_error_ms`` how far its RTC (from GPS time) is off UTC."""

    def __init__(self, vehicle: Vehicle, state: State | None = None, **flying: Any) -> None:
        """``flying``: ``Flying``'s gps_noise_m and clock_error_ms."""
        super().__init__(vehicle, state, **flying)
        self.mode = LOITER
        self.takeoff_alt: float | None = None
        # AP_Mission / ModeAuto state
        self.mission_running = False
        self.nav_index = 0  # the running nav command's index (0: none yet)
        self.loiter_time_ms = 0
        self.loiter_time_max = 0
        self.delay_start_ms = 0
        self.delay_max_ms = 0
        self.speed_xy = self.state.params["WPNAV_SPEED"].value / 100.0
        #: A check that fails only when arming (AP_Arming::arm_checks), e.g. a sensor.
        self.arming_problem: str | None = None
        #: (time ms, mode) of every mode it entered, and when it left each waypoint (index → ms).
        self.modes: list[tuple[int, int]] = []
        self.left_at: dict[int, int] = {}

    def default_params(self) -> dict[str, Param]:
        """ArduCopter's, with its final descent speed (Parameters.cpp LAND_SPEED, cm/s)."""
        return {
            **super().default_params(),
            "LAND_SPEED": Param(50.0, mavlink.MAV_PARAM_TYPE_INT16),
        }

    @property
    def departed(self) -> bool:
        return any(c.id == NAV_DELAY for c in self.commands.values()) and (
            self.nav_index_of_delay() in self.left_at
        )

    @property
    def mode_label(self) -> str:
        names = {AUTO: "auto", GUIDED: "guided", LOITER: "loiter", RTL_MODE: "rtl"}
        return {**names, LAND_MODE: "land", BRAKE: "hold"}.get(self.mode, str(self.mode))

    @property
    def departure_ms(self) -> int:
        """When it left its start (the NAV_DELAY ended), on its clock."""
        return self.left_at[self.nav_index_of_delay()]

    def nav_index_of_delay(self) -> int:
        """The index of its mission's NAV_DELAY (the synchronized start)."""
        return next(i for i, c in self.commands.items() if c.id == NAV_DELAY and i < self.total)

    # ---------------------------------------------------------------- where it is
    @property
    def home_latlng(self) -> tuple[int, int]:
        lat, lon, _ = self.state.home
        return round(lat * 1e7), round(lon * 1e7)

    def position(self) -> tuple[int, int, int]:
        lat, lng = offset_latlng(*self.home_latlng, self.body.pos[0], self.body.pos[1])
        return lat, lng, round((self.state.home[2] + self.body.pos[2]) * 1000)

    def offset(self, lat: int, lng: int, north: float, east: float) -> tuple[int, int]:
        return offset_latlng(lat, lng, north, east)

    def mission_seq(self) -> int:
        return self.nav_index

    def _neu(self, cmd: Command) -> Array:
        """A command's location in NEU metres from home (relative and AMSL altitudes; a zero
        position is where the vehicle is: ModeAuto::loc_from_cmd)."""
        loc = cmd.location
        assert loc is not None
        if loc.lat == 0 and loc.lng == 0:
            north, east = self.body.pos[0], self.body.pos[1]
        else:
            north, east = distance_ne(*self.home_latlng, loc.lat, loc.lng)
        up = loc.alt_cm / 100.0 - (0.0 if loc.relative_alt else self.state.home[2])
        return np.array([north, east, up])

    # ---------------------------------------------------------------- commands
    def handle_command_long(self, msg: Message) -> None:
        handlers = {
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            mavlink.MAV_CMD_DO_SET_MODE: self._do_set_mode,
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_message_interval,
            mavlink.MAV_CMD_MISSION_START: self._mission_start,
            mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: self._return_to_launch,
            mavlink.MAV_CMD_NAV_LAND: self._land_now,
        }
        handler = handlers.get(msg.command)
        if handler is None:
            super().handle_command_long(msg)
            return
        self._command_ack(msg, handler(msg))

    def _arm_disarm(self, msg: Message) -> int:
        if msg.param1 == 1.0:
            if self.state.armed:
                return int(mavlink.MAV_RESULT_ACCEPTED)
            checks = msg.param2 != FORCE_ARM
            return int(
                mavlink.MAV_RESULT_ACCEPTED if self._arm(checks) else mavlink.MAV_RESULT_FAILED
            )
        if msg.param1 == 0.0:
            if self.body.landed or msg.param2 == FORCE_DISARM:
                if self.state.armed:  # Copter::init_disarm_motors: nothing to do if disarmed
                    self._disarm()
                return int(mavlink.MAV_RESULT_ACCEPTED)
            return int(mavlink.MAV_RESULT_FAILED)
        return int(mavlink.MAV_RESULT_UNSUPPORTED)

    def pre_arm_problem(self) -> str | None:
        """AP_Arming_Copter's pre-arm checks, as far as modelled: a 3-D GPS fix."""
        if self.state.satellites < 6:
            return "PreArm: Need 3D Fix"
        return None

    def _arm(self, checks: bool) -> bool:
        """AP_Arming_Copter::arm: the pre-arm and arming checks, then armed."""
        if checks:
            if (problem := self.pre_arm_problem()) is not None:
                self._text(mavlink.MAV_SEVERITY_CRITICAL, problem)
                return False
            if self.mode not in (GUIDED, LOITER):  # ModeAuto: AUTO_OPTIONS not modelled
                self._text(mavlink.MAV_SEVERITY_CRITICAL, "Arm: Mode not armable")
                return False
            if self.arming_problem is not None:
                self._text(mavlink.MAV_SEVERITY_CRITICAL, self.arming_problem)
                return False
        self.state.armed = True
        self._text(mavlink.MAV_SEVERITY_INFO, "Arming motors")
        return True

    def _disarm(self) -> None:
        self.state.armed = False
        self.mission_running = self.state.running = False
        self._text(mavlink.MAV_SEVERITY_INFO, "Disarming motors")

    def _do_set_mode(self, msg: Message) -> int:
        if not int(msg.param1) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return int(mavlink.MAV_RESULT_FAILED)
        return self._mode_result(int(msg.param2))

    def _mode_result(self, mode: int) -> int:
        return int(
            mavlink.MAV_RESULT_ACCEPTED if self.set_mode(mode) else mavlink.MAV_RESULT_FAILED
        )

    def _return_to_launch(self, msg: Message) -> int:
        return self._mode_result(RTL_MODE)

    def _land_now(self, msg: Message) -> int:
        return self._mode_result(LAND_MODE)

    def _mission_start(self, msg: Message) -> int:
        if self.state.armed and self.set_mode(AUTO):
            return int(mavlink.MAV_RESULT_ACCEPTED)
        return int(mavlink.MAV_RESULT_FAILED)

    def _set_message_interval(self, msg: Message) -> int:
        return self.set_interval(int(msg.param1), int(msg.param2))

    # ---------------------------------------------------------------- modes
    def set_mode(self, mode: int) -> bool:
        """Copter::set_mode: the new mode's init, or the old mode kept."""
        if mode == self.mode:
            return True
        ok = {
            AUTO: self._auto_init,
            GUIDED: self._hold_init,
            LOITER: self._hold_init,
            BRAKE: self._brake_init,
            RTL_MODE: self._rtl_init,
            LAND_MODE: self._land_init,
        }.get(mode, lambda: False)()
        if not ok:
            self._text(mavlink.MAV_SEVERITY_WARNING, f"Flight mode change failed {mode}")
            return False
        if self.mode == AUTO:
            self.mission_running = self.state.running = False  # ModeAuto::exit
        self.mode = mode
        self.modes.append((self.now_ms, mode))
        return True

    def _auto_init(self) -> bool:
        """ModeAuto::init, then the mission starts from its first command (MIS_RESTART 0 with
        a fresh mission: AP_Mission::start)."""
        if self.total <= 1:
            return False
        first = self.commands.get(1)
        if self.state.armed and self.body.landed and (first is None or first.id != TAKEOFF):
            self._text(mavlink.MAV_SEVERITY_CRITICAL, "Auto: Missing Takeoff Cmd")
            return False
        self.mission_running = self.state.running = True
        self.nav_index = 0
        self.speed_xy = self.state.params["WPNAV_SPEED"].value / 100.0
        self._advance_nav(1)
        return True

    def _hold_init(self) -> bool:
        """GUIDED and LOITER as used here: hold where it is (its stopping point)."""
        self.body.leg = Leg(self.body.pos.copy(), self._stopping_point(), stop=True)
        self.body.braking = False
        return True

    def _brake_init(self) -> bool:
        self.body.leg = None
        self.body.braking = True
        return True

    def _rtl_init(self) -> bool:
        self.body.stage = "climb"
        climb_to = max(self.state.params["RTL_ALT"].value / 100.0, self.body.pos[2])
        top = np.array([self.body.pos[0], self.body.pos[1], climb_to])
        self.body.leg = Leg(self.body.pos.copy(), top, stop=True)
        self.body.braking = False
        return True

    def _land_init(self) -> bool:
        self.body.leg = None
        self.body.braking = False
        self.body.landing = True
        return True

    def _stopping_point(self) -> Array:
        v = self.body.vel
        speed = float(np.linalg.norm(v[:2]))
        accel = self.state.params["WPNAV_ACCEL"].value / 100.0
        ahead = v[:2] / speed * speed**2 / (2 * accel) if speed > 0 else np.zeros(2)
        return np.array([*(self.body.pos[:2] + ahead), self.body.pos[2]])

    # ---------------------------------------------------------------- the mission
    def _advance_nav(self, start: int) -> None:
        """AP_Mission::advance_current_nav_cmd: the DO commands from ``start`` run until the
        next NAV command, which starts (the end of the mission: ModeAuto::exit_mission)."""
        index = start
        while index < self.total:
            cmd = self.commands.get(index)
            if cmd is None:
                index += 1
                continue
            if cmd.id == CHANGE_SPEED:
                self._do_change_speed(cmd)
                index += 1
                continue
            self.nav_index = index
            self.current_nav_index = cmd.id
            self._start_nav(cmd)
            self.send(mavlink.MAVLink_mission_current_message(index))
            return
        self.mission_running = self.state.running = False
        self._text(mavlink.MAV_SEVERITY_INFO, "Mission complete, changing mode")
        self._hold_init()  # ModeAuto::exit_mission: loiter where it is

    def _do_change_speed(self, cmd: Command) -> None:
        """ModeAuto::do_change_speed: a positive groundspeed or airspeed is the horizontal
        speed from now on."""
        assert cmd.speed is not None
        kind, target, _ = cmd.speed
        if target > 0 and kind in (mavlink.SPEED_TYPE_AIRSPEED, mavlink.SPEED_TYPE_GROUNDSPEED):
            self.speed_xy = target

    def _start_nav(self, cmd: Command) -> None:
        b = self.body
        if cmd.id == TAKEOFF:  # ModeAuto::takeoff_start: climb where it stands
            alt = self._neu(cmd)[2]
            self.takeoff_alt = max(alt, b.pos[2] + (1.0 if b.landed else 0.0))
            b.leg = Leg(b.pos.copy(), np.array([b.pos[0], b.pos[1], self.takeoff_alt]), stop=True)
        elif cmd.id in (WP, LOITER_UNLIM):  # do_nav_wp, do_loiter_unlimited
            origin = b.leg.dest.copy() if b.leg is not None else b.pos.copy()
            speed = b.leg.speed if b.leg is not None and not b.leg.stop else 0.0
            b.leg = Leg(origin, self._neu(cmd), stop=self._stops_at(cmd), speed=speed)
            self.loiter_time_ms, self.loiter_time_max = 0, cmd.p1
        elif cmd.id == NAV_DELAY:  # do_nav_delay: the submode is left as it is
            assert cmd.delay is not None
            seconds, hour, minute, second = cmd.delay
            self.delay_start_ms = self.now_ms
            if seconds > 0:
                self.delay_max_ms = int(seconds * 1000)
            else:
                self.delay_max_ms = self._ms_until_utc(hour, minute, second)
            self._text(mavlink.MAV_SEVERITY_INFO, f"Delaying {self.delay_max_ms // 1000} sec")
        elif cmd.id == LAND:  # do_land at the current location (no position: descend here)
            self._land_init()
        elif cmd.id == RTL:
            self._rtl_init()

    def _stops_at(self, cmd: Command) -> bool:
        """ModeAuto::set_next_wp: no stop where a waypoint or a loiter follows and there is no
        hold; a stop before anything else (and at the end)."""
        if cmd.id != WP or cmd.p1 > 0:
            return True
        nxt = next(
            (
                self.commands[i]
                for i in range(cmd.index + 1, self.total)
                if i in self.commands and self.commands[i].id != CHANGE_SPEED
            ),
            None,
        )
        return nxt is None or nxt.id not in (WP, LOITER_UNLIM)

    def _ms_until_utc(self, hour: int, minute: int, second: int) -> int:
        """AP_RTC::get_time_utc(hour, min, sec, 0): ms from now to that time of day, a day
        later if it has passed (the hour is the largest element given)."""
        now = self.utc_ms()
        day_ms = now % 86_400_000
        target = ((hour * 60 + minute) * 60 + second) * 1000
        delay = target - day_ms
        return delay + 86_400_000 if delay < 0 else delay

    def _verify_nav(self) -> bool:
        """ModeAuto::verify_command for the running NAV command."""
        cmd = self.commands[self.nav_index]
        b = self.body
        if cmd.id == TAKEOFF:
            return b.leg is not None and b.leg.done
        if cmd.id == WP:
            if not self._reached():
                return False
            if self.loiter_time_ms == 0:
                self.loiter_time_ms = self.now_ms
            if (self.now_ms - self.loiter_time_ms) // 1000 >= self.loiter_time_max:
                self._text(mavlink.MAV_SEVERITY_INFO, f"Reached command #{cmd.index}")
                self.send(mavlink.MAVLink_mission_item_reached_message(cmd.index))
                return True
            return False
        if cmd.id == NAV_DELAY:
            if self.now_ms - self.delay_start_ms > self.delay_max_ms:
                self.delay_max_ms = 0
                return True
            return False
        if cmd.id == LAND:
            return False  # landed: disarmed, the mission stays on the landing (verify_land)
        return False  # LOITER_UNLIM, RTL (until landed)

    def _reached(self) -> bool:
        """AC_WPNav::reached_wp_destination: the target on the destination, and for a
        waypoint it passes, the vehicle within WPNAV_RADIUS of it."""
        leg = self.body.leg
        if leg is None or leg.along < leg.length - 1e-6:
            return False
        if leg.stop:
            return True
        radius = self.state.params["WPNAV_RADIUS"].value / 100.0
        return bool(np.linalg.norm(self.body.pos - leg.dest) <= radius)

    # ---------------------------------------------------------------- flying
    def fly(self, dt: float) -> None:
        b = self.body
        if not self.state.armed:
            b.vel[:] = 0.0
            return
        if self.mode == AUTO and self.mission_running and self._verify_nav():
            self.left_at[self.nav_index] = self.now_ms
            self._advance_nav(self.nav_index + 1)
        if self.mode == RTL_MODE:
            self.body.return_home()
        p = self.state.params
        if b.landing:
            self._land_step(dt)
        elif b.braking:
            b.brake(dt, BRAKE_DECEL)
        else:  # AC_WPNav along its track (tests/support/vehicles/kinematics.py)
            b.step(
                dt,
                self.speed_xy,
                p["WPNAV_ACCEL"].value / 100.0,
                p["WPNAV_SPEED_UP"].value / 100.0,
                p["WPNAV_SPEED_DN"].value / 100.0,
            )
        b.settle()

    def _land_step(self, dt: float) -> None:
        """ModeLand: descend (LAND_SPEED_HIGH, then LAND_SPEED below 10 m); landed: disarm."""
        p = self.state.params
        low = self.body.pos[2] <= LAND_ALT_LOW
        rate = (p["LAND_SPEED"].value if low else p["WPNAV_SPEED_DN"].value) / 100.0
        if self.body.descend(dt, rate):
            self._text(mavlink.MAV_SEVERITY_INFO, "Land complete")
            self._disarm()

    # ---------------------------------------------------------------- telemetry
    def heartbeat(self) -> Message:
        msg = super().heartbeat()
        msg.custom_mode = self.mode
        return msg

    def _text(self, severity: int, text: str) -> None:
        if not self.silent:
            self.send(mavlink.MAVLink_statustext_message(severity, text.encode()[:50]))
