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
import random
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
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
from tests.support.vehicles.autopilot import STEP_MS, Param, State

Array = npt.NDArray[np.float64]

#: ArduCopter/mode.h Mode::Number.
AUTO, GUIDED, LOITER, RTL_MODE, LAND_MODE, BRAKE = 3, 4, 5, 6, 9, 17
#: GCS.h: the force values of COMPONENT_ARM_DISARM's param2.
FORCE_ARM, FORCE_DISARM = 2989.0, 21196.0
#: libraries/AP_Common/Location.h.
LOCATION_SCALING_FACTOR = 0.011131884502145034
LOCATION_SCALING_FACTOR_INV = 89.83204953368922
#: mode_brake.cpp BRAKE_MODE_DECEL_RATE (cm/s²), as m/s².
BRAKE_DECEL = 7.5
#: The acceleration of a 30° lean (ANGLE_MAX 3000 cdeg): g·tan(30°).
MAX_ACCEL = 9.80665 * math.tan(math.radians(30.0))
#: AC_PosControl's horizontal and vertical position P gains (PSC_POSXY_P, PSC_POSZ_P).
POS_P = 1.0
#: mode_land.cpp: LAND_SPEED applies below LAND_ALT_LOW (1000 cm).
LAND_ALT_LOW = 10.0
#: The telemetry each message id is sent at by default (ms), before SET_MESSAGE_INTERVAL.
DEFAULT_INTERVALS = {
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: 1000,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: 1000,
    mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: 1000,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 1000,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 1000,
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: 1000,
    mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: 1000,
}


class SimWorld:
    """The simulated clock of a fleet: one UTC time for every vehicle and the ground station's
    clock (``SimClock``); ``advance`` lets ``ms`` pass for all in ``STEP_MS`` steps."""

    def __init__(self, utc_s: float = 1_798_000_000.0) -> None:
        self.utc_ms = int(utc_s * 1000)
        self.vehicles: list[FlyingArduCopter] = []
        self.lock = threading.RLock()  # uploads to several vehicles wait (tick) at once

    def add(self, vehicle: FlyingArduCopter) -> FlyingArduCopter:
        vehicle.world = self
        self.vehicles.append(vehicle)
        return vehicle

    def advance(self, ms: int) -> None:
        with self.lock:
            for _ in range(max(1, ms // STEP_MS)):
                self.utc_ms += STEP_MS
                for v in self.vehicles:
                    v.advance_own(STEP_MS)


class SimClock:
    """The ground station's ``gpso.vehicle.flying.Clock`` on a ``SimWorld``: its sleep is the
    world's time passing."""

    def __init__(self, world: SimWorld) -> None:
        self.world = world

    def now(self) -> float:
        return self.world.utc_ms / 1000.0

    def sleep(self, seconds: float) -> None:
        self.world.advance(max(STEP_MS, round(seconds * 1000)))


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


@dataclass
class _Leg:
    """AC_WPNav's track: from ``origin`` to ``dest`` (NEU metres from home), the position
    target ``along`` it at ``speed``; ``stop``: it stops on ``dest``."""

    origin: Array
    dest: Array
    stop: bool
    along: float = 0.0
    speed: float = 0.0

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.dest - self.origin))

    def target(self) -> Array:
        if self.length == 0.0:
            return self.dest.copy()
        out: Array = self.origin + (self.dest - self.origin) * (self.along / self.length)
        return out


@dataclass
class Flight:
    """The flying state: position and velocity (NEU metres from home, m/s), the submode and
    what it works on."""

    pos: Array = field(default_factory=lambda: np.zeros(3))
    vel: Array = field(default_factory=lambda: np.zeros(3))
    landed: bool = True
    leg: _Leg | None = None
    takeoff_alt: float | None = None
    braking: bool = False
    landing: bool = False
    rtl_stage: str = ""


class FlyingArduCopter(ArduCopter):
    """An ArduCopter (the mission protocol of ``ArduCopter``) that flies its mission. ``world``
    is the fleet's clock; ``clock_error_ms`` how far its RTC (from GPS time) is off UTC."""

    def __init__(
        self,
        vehicle: Vehicle,
        state: State | None = None,
        *,
        gps_noise_m: float = 0.05,
        clock_error_ms: int = 0,
    ) -> None:
        super().__init__(vehicle, state)
        self.world: SimWorld | None = None
        self.mode = LOITER
        self.flight = Flight()
        self.gps_noise_m = gps_noise_m
        self.clock_error_ms = clock_error_ms
        self.rng = random.Random(vehicle.system_id)
        self.intervals = dict(DEFAULT_INTERVALS)
        self._due: dict[int, int] = {}
        # AP_Mission / ModeAuto state
        self.mission_running = False
        self.nav_index = 0  # the running nav command's index (0: none yet)
        self.loiter_time_ms = 0
        self.loiter_time_max = 0
        self.delay_start_ms = 0
        self.delay_max_ms = 0
        self.speed_xy = self.state.params["WPNAV_SPEED"].value / 100.0
        self.silent = False  # a lost vehicle: it sends nothing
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

    # ---------------------------------------------------------------- the clock
    def tick(self) -> None:
        """A second passes for the whole fleet (the ground station found nothing to read)."""
        if self.world is not None:
            self.world.advance(1000)
        else:
            self.advance(1000)

    def advance_own(self, ms: int) -> None:
        """``ms`` of this vehicle's time: the firmware's periodic work and the telemetry."""
        with self.lock:
            self.now_ms += ms
            self.update()
            self._fly(ms / 1000.0)
            self._send_due()

    def advance(self, ms: int) -> None:
        with self.lock:
            for _ in range(max(1, ms // STEP_MS)):
                self.advance_own(STEP_MS)

    def frames(self) -> list[bytes]:
        """What it sends; nothing once it is lost (``silent``)."""
        out = super().frames()
        return [] if self.silent else out

    def utc_ms(self) -> int:
        """AP_RTC: UTC from GPS time (the world's, or the machine's on a real-time link such
        as ``UdpVehicle``), off by ``clock_error_ms``."""
        base = self.world.utc_ms if self.world is not None else round(time.time() * 1000)
        return base + self.clock_error_ms

    def nav_index_of_delay(self) -> int:
        """The index of its mission's NAV_DELAY (the synchronized start)."""
        return next(i for i, c in self.commands.items() if c.id == NAV_DELAY and i < self.total)

    # ---------------------------------------------------------------- where it is
    @property
    def home_latlng(self) -> tuple[int, int]:
        lat, lon, _ = self.state.home
        return round(lat * 1e7), round(lon * 1e7)

    def position(self) -> tuple[int, int, int]:
        lat, lng = offset_latlng(*self.home_latlng, self.flight.pos[0], self.flight.pos[1])
        return lat, lng, round((self.state.home[2] + self.flight.pos[2]) * 1000)

    def _neu(self, cmd: Command) -> Array:
        """A command's location in NEU metres from home (relative and AMSL altitudes; a zero
        position is where the vehicle is: ModeAuto::loc_from_cmd)."""
        loc = cmd.location
        assert loc is not None
        if loc.lat == 0 and loc.lng == 0:
            north, east = self.flight.pos[0], self.flight.pos[1]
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
            if self.flight.landed or msg.param2 == FORCE_DISARM:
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
        """GCS_MAVLINK::set_message_interval."""
        msg_id, interval_us = int(msg.param1), int(msg.param2)
        if interval_us == 0:
            if msg_id not in DEFAULT_INTERVALS:
                return int(mavlink.MAV_RESULT_FAILED)
            ms = DEFAULT_INTERVALS[msg_id]
        elif interval_us == -1:
            ms = 0
        elif interval_us < 1000:
            ms = 1
        else:
            ms = min(interval_us // 1000, 60000)
        self.intervals[msg_id] = ms
        self._due[msg_id] = self.now_ms
        return int(mavlink.MAV_RESULT_ACCEPTED)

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
        if self.state.armed and self.flight.landed and (first is None or first.id != TAKEOFF):
            self._text(mavlink.MAV_SEVERITY_CRITICAL, "Auto: Missing Takeoff Cmd")
            return False
        self.mission_running = self.state.running = True
        self.nav_index = 0
        self.speed_xy = self.state.params["WPNAV_SPEED"].value / 100.0
        self._advance_nav(1)
        return True

    def _hold_init(self) -> bool:
        """GUIDED and LOITER as used here: hold where it is (its stopping point)."""
        self.flight.leg = _Leg(self.flight.pos.copy(), self._stopping_point(), stop=True)
        self.flight.braking = False
        return True

    def _brake_init(self) -> bool:
        self.flight.leg = None
        self.flight.braking = True
        return True

    def _rtl_init(self) -> bool:
        self.flight.rtl_stage = "climb"
        climb_to = max(self.state.params["RTL_ALT"].value / 100.0, self.flight.pos[2])
        top = np.array([self.flight.pos[0], self.flight.pos[1], climb_to])
        self.flight.leg = _Leg(self.flight.pos.copy(), top, stop=True)
        self.flight.braking = False
        return True

    def _land_init(self) -> bool:
        self.flight.leg = None
        self.flight.braking = False
        self.flight.landing = True
        return True

    def _stopping_point(self) -> Array:
        v = self.flight.vel
        speed = float(np.linalg.norm(v[:2]))
        accel = self.state.params["WPNAV_ACCEL"].value / 100.0
        ahead = v[:2] / speed * speed**2 / (2 * accel) if speed > 0 else np.zeros(2)
        return np.array([*(self.flight.pos[:2] + ahead), self.flight.pos[2]])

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
        f = self.flight
        if cmd.id == TAKEOFF:  # ModeAuto::takeoff_start: climb where it stands
            alt = self._neu(cmd)[2]
            f.takeoff_alt = max(alt, f.pos[2] + (1.0 if f.landed else 0.0))
            f.leg = _Leg(f.pos.copy(), np.array([f.pos[0], f.pos[1], f.takeoff_alt]), stop=True)
        elif cmd.id in (WP, LOITER_UNLIM):  # do_nav_wp, do_loiter_unlimited
            origin = f.leg.dest.copy() if f.leg is not None else f.pos.copy()
            speed = f.leg.speed if f.leg is not None and not f.leg.stop else 0.0
            f.leg = _Leg(origin, self._neu(cmd), stop=self._stops_at(cmd), speed=speed)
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
        f = self.flight
        if cmd.id == TAKEOFF:
            return f.leg is not None and f.leg.along >= f.leg.length - 1e-6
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
        leg = self.flight.leg
        if leg is None or leg.along < leg.length - 1e-6:
            return False
        if leg.stop:
            return True
        radius = self.state.params["WPNAV_RADIUS"].value / 100.0
        return bool(np.linalg.norm(self.flight.pos - leg.dest) <= radius)

    # ---------------------------------------------------------------- flying
    def _fly(self, dt: float) -> None:
        f = self.flight
        if not self.state.armed:
            f.vel[:] = 0.0
            return
        if self.mode == AUTO and self.mission_running and self._verify_nav():
            self.left_at[self.nav_index] = self.now_ms
            self._advance_nav(self.nav_index + 1)
        if self.mode == RTL_MODE:
            self._rtl_step()
        if f.braking:
            speed = float(np.linalg.norm(f.vel))
            f.vel *= max(0.0, speed - BRAKE_DECEL * dt) / speed if speed > 0 else 0.0
            f.pos += f.vel * dt
        elif f.landing:
            self._land_step(dt)
        elif f.leg is not None:
            self._track(f.leg, dt)
        f.landed = f.pos[2] <= 0.0 and not (f.leg is not None and f.leg.dest[2] > f.pos[2])
        if f.landed:
            f.pos[2] = 0.0

    def _track(self, leg: _Leg, dt: float) -> None:
        """AC_WPNav: the target moves along the track within the speed limits; the vehicle
        follows it (AC_PosControl: the target's velocity plus POS_P × the error, within the
        lean's acceleration)."""
        p = self.state.params
        accel = p["WPNAV_ACCEL"].value / 100.0
        length = leg.length
        unit = (leg.dest - leg.origin) / length if length > 0 else np.zeros(3)
        horizontal = float(np.linalg.norm(unit[:2]))
        limit = self.speed_xy / horizontal if horizontal > 1e-9 else math.inf
        if unit[2] > 1e-9:
            limit = min(limit, p["WPNAV_SPEED_UP"].value / 100.0 / unit[2])
        elif unit[2] < -1e-9:
            limit = min(limit, p["WPNAV_SPEED_DN"].value / 100.0 / -unit[2])
        left = length - leg.along
        if leg.stop:
            limit = min(limit, math.sqrt(2 * accel * max(left, 0.0)))
        if leg.speed < limit:
            leg.speed = min(limit, leg.speed + accel * dt)
        else:
            leg.speed = max(limit, leg.speed - accel * dt)
        leg.along = min(length, leg.along + leg.speed * dt)
        moving = leg.speed if leg.along < length else 0.0
        want = unit * moving + POS_P * (leg.target() - self.flight.pos)
        change = want - self.flight.vel
        norm = float(np.linalg.norm(change))
        if norm > MAX_ACCEL * dt:
            change *= MAX_ACCEL * dt / norm
        self.flight.vel += change
        self.flight.pos += self.flight.vel * dt

    def _land_step(self, dt: float) -> None:
        """ModeLand: descend (LAND_SPEED_HIGH, then LAND_SPEED below 10 m); landed: disarm."""
        f = self.flight
        fast = self.state.params["WPNAV_SPEED_DN"].value / 100.0
        rate = self.state.params["LAND_SPEED"].value / 100.0 if f.pos[2] <= LAND_ALT_LOW else fast
        f.vel = np.array([0.0, 0.0, -rate])
        f.pos[2] = max(0.0, f.pos[2] - rate * dt)
        if f.pos[2] <= 0.0:
            f.landing = False
            f.vel[:] = 0.0
            f.landed = True
            self._text(mavlink.MAV_SEVERITY_INFO, "Land complete")
            self._disarm()

    def _rtl_step(self) -> None:
        """ModeRTL: climb to RTL_ALT, fly home at that altitude, then land."""
        f = self.flight
        if f.leg is None or f.leg.along < f.leg.length - 1e-6:
            return
        if f.rtl_stage == "climb":
            f.rtl_stage = "return"
            f.leg = _Leg(f.pos.copy(), np.array([0.0, 0.0, f.pos[2]]), stop=True)
        elif f.rtl_stage == "return":
            f.rtl_stage = "land"
            f.leg = None
            f.landing = True

    # ---------------------------------------------------------------- telemetry
    def heartbeat(self) -> Message:
        msg = super().heartbeat()
        msg.custom_mode = self.mode
        return msg

    def _telemetry(self) -> None:
        """The 1 Hz telemetry of ``ScriptedAutopilot`` is replaced by the scheduled streams."""

    def _send_due(self) -> None:
        if self.silent:
            return
        for msg_id, interval in self.intervals.items():
            if interval <= 0 or self.now_ms < self._due.get(msg_id, 0):
                continue
            self._due[msg_id] = self.now_ms + interval
            if (msg := self._stream(msg_id)) is not None:
                self.send(msg)
        if self.terrain_enabled and self.now_ms % 1000 < STEP_MS:
            self.terrain.send_request()

    def _noisy(self) -> tuple[int, int, int]:
        lat, lng, alt = self.position()
        if self.gps_noise_m <= 0:
            return lat, lng, alt
        n, e, u = (self.rng.gauss(0.0, self.gps_noise_m) for _ in range(3))
        lat, lng = offset_latlng(lat, lng, n, e)
        return lat, lng, alt + round(u * 1000)

    def _stream(self, msg_id: int) -> Message | None:
        f = self.flight
        if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            return self.heartbeat()
        if msg_id == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            lat, lng, alt = self._noisy()
            rel = alt - round(self.state.home[2] * 1000)
            vn, ve, vu = (round(v * 100) for v in f.vel)
            heading = round(math.degrees(math.atan2(f.vel[1], f.vel[0])) % 360 * 100)
            return mavlink.MAVLink_global_position_int_message(
                self.now_ms, lat, lng, alt, rel, vn, ve, -vu, heading
            )
        if msg_id == mavlink.MAVLINK_MSG_ID_GPS_RAW_INT:
            sats = self.state.satellites
            fix = mavlink.GPS_FIX_TYPE_3D_FIX if sats >= 6 else mavlink.GPS_FIX_TYPE_NO_FIX
            lat, lng, alt = self._noisy()
            ground = round(float(np.linalg.norm(f.vel[:2])) * 100)
            return mavlink.MAVLink_gps_raw_int_message(
                self.now_ms * 1000, fix, lat, lng, alt, 80, 120, ground, 0, sats
            )
        if msg_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS:
            present = mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_PREARM_CHECK
            healthy = mavlink.MAV_SYS_STATUS_SENSOR_GPS if self.state.satellites >= 6 else 0
            if self.pre_arm_problem() is None:
                healthy |= mavlink.MAV_SYS_STATUS_PREARM_CHECK
            return mavlink.MAVLink_sys_status_message(
                present, present, healthy, 0, 15800, 120, 87, 0, 0, 0, 0, 0, 0
            )
        if msg_id == mavlink.MAVLINK_MSG_ID_ATTITUDE:
            yaw = math.atan2(f.vel[1], f.vel[0]) if np.linalg.norm(f.vel[:2]) > 0.1 else 0.0
            return mavlink.MAVLink_attitude_message(self.now_ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.0)
        if msg_id == mavlink.MAVLINK_MSG_ID_SYSTEM_TIME:
            return mavlink.MAVLink_system_time_message(self.utc_ms() * 1000, self.now_ms)
        if msg_id == mavlink.MAVLINK_MSG_ID_MISSION_CURRENT:
            return mavlink.MAVLink_mission_current_message(self.nav_index)
        return None

    def _text(self, severity: int, text: str) -> None:
        if not self.silent:
            self.send(mavlink.MAVLink_statustext_message(severity, text.encode()[:50]))
