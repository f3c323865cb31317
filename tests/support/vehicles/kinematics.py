"""What the flying scripted vehicles share (copter_flight.py for ArduCopter, px4_flight.py for
PX4): the fleet's simulated clock, the kinematic model of a multicopter following its position
controller's target along a leg, and the telemetry streams at the rates the ground station asks
for (MAV_CMD_SET_MESSAGE_INTERVAL), with GPS noise.

The kinematic model, per step dt: the position target moves along the leg at the commanded
horizontal speed (a 3-D speed whose horizontal part is that speed, within the climb and descent
limits), speeding up and slowing down at the horizontal acceleration and braking to stop where
the leg stops; the vehicle follows it with the velocity controller's feed-forward plus a
position P gain of 1 /s (ArduPilot's PSC_POSXY_P, PX4's MPC_XY_P default), within the
acceleration of a 30° lean. A kinematic model, not either firmware's controllers: the
firmware-specific parts (how a leg is reached, modes, commands) are in each vehicle's module.
"""

from __future__ import annotations

import math
import random
import threading
import time
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
import numpy.typing as npt
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Message, Vehicle
from tests.support.vehicles.autopilot import STEP_MS, ScriptedAutopilot, State

Array = npt.NDArray[np.float64]
F = TypeVar("F", bound="Flying")

#: The acceleration of a 30° lean: g·tan(30°).
MAX_ACCEL = 9.80665 * math.tan(math.radians(30.0))
#: The position controller's P gain (1 /s).
POS_P = 1.0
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
        self.vehicles: list[Flying] = []
        self.lock = threading.RLock()  # uploads to several vehicles wait (tick) at once

    def add(self, vehicle: F) -> F:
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


@dataclass
class Leg:
    """A track from ``origin`` to ``dest`` (NEU metres from home), the position target
    ``along`` it at ``speed``; ``stop``: it stops on ``dest``."""

    origin: Array
    dest: Array
    stop: bool
    along: float = 0.0
    speed: float = 0.0

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.dest - self.origin))

    @property
    def done(self) -> bool:
        """The target is on the destination."""
        return self.along >= self.length - 1e-6

    def target(self) -> Array:
        if self.length == 0.0:
            return self.dest.copy()
        out: Array = self.origin + (self.dest - self.origin) * (self.along / self.length)
        return out


@dataclass
class Body:
    """Where the vehicle is and how it moves (NEU metres from home, m/s), and what it does:
    follow a leg, brake, or descend to land."""

    pos: Array = field(default_factory=lambda: np.zeros(3))
    vel: Array = field(default_factory=lambda: np.zeros(3))
    landed: bool = True
    leg: Leg | None = None
    braking: bool = False
    landing: bool = False
    stage: str = ""

    def track(self, dt: float, speed_xy: float, accel: float, up: float, down: float) -> None:
        """One step along ``leg`` (see the module's docstring)."""
        leg = self.leg
        assert leg is not None
        length = leg.length
        unit = (leg.dest - leg.origin) / length if length > 0 else np.zeros(3)
        horizontal = float(np.linalg.norm(unit[:2]))
        limit = speed_xy / horizontal if horizontal > 1e-9 else math.inf
        if unit[2] > 1e-9:
            limit = min(limit, up / unit[2])
        elif unit[2] < -1e-9:
            limit = min(limit, down / -unit[2])
        if leg.stop:
            limit = min(limit, math.sqrt(2 * accel * max(length - leg.along, 0.0)))
        if leg.speed < limit:
            leg.speed = min(limit, leg.speed + accel * dt)
        else:
            leg.speed = max(limit, leg.speed - accel * dt)
        leg.along = min(length, leg.along + leg.speed * dt)
        moving = leg.speed if leg.along < length else 0.0
        want = unit * moving + POS_P * (leg.target() - self.pos)
        change = want - self.vel
        norm = float(np.linalg.norm(change))
        if norm > MAX_ACCEL * dt:
            change *= MAX_ACCEL * dt / norm
        self.vel += change
        self.pos += self.vel * dt

    def brake(self, dt: float, decel: float) -> None:
        """Slow to a stop where it is at ``decel``."""
        speed = float(np.linalg.norm(self.vel))
        self.vel *= max(0.0, speed - decel * dt) / speed if speed > 0 else 0.0
        self.pos += self.vel * dt

    def descend(self, dt: float, rate: float) -> bool:
        """Descend at ``rate`` where it is; True once on the ground."""
        self.vel = np.array([0.0, 0.0, -rate])
        self.pos[2] = max(0.0, self.pos[2] - rate * dt)
        if self.pos[2] > 0.0:
            return False
        self.landing, self.landed = False, True
        self.vel[:] = 0.0
        return True

    def settle(self) -> None:
        """On the ground when at height 0 and not climbing away."""
        self.landed = self.pos[2] <= 0.0 and not (self.leg is not None and self.leg.dest[2] > 0)
        if self.landed:
            self.pos[2] = 0.0

    def return_home(self) -> None:
        """A return to launch, stage by stage (ArduCopter's ModeRTL, PX4's rtl.cpp): once the
        climb to the return altitude is done, home at that altitude, then land there."""
        if self.leg is None or not self.leg.done:
            return
        if self.stage == "climb":
            self.stage = "return"
            self.leg = Leg(self.pos.copy(), np.array([0.0, 0.0, self.pos[2]]), stop=True)
        elif self.stage == "return":
            self.stage, self.leg, self.landing = "land", None, True

    def step(self, dt: float, speed_xy: float, accel: float, up: float, down: float) -> None:
        """Whatever it is doing but landing (the firmware descends itself)."""
        if self.braking:
            self.brake(dt, accel)
        elif self.leg is not None:
            self.track(dt, speed_xy, accel, up, down)


class Flying(ScriptedAutopilot):
    """The clock, the streams and the noise of a flying scripted autopilot: the first base of a
    flying firmware (``class FlyingArduCopter(Flying, ArduCopter)``), whose module gives
    ``position`` (where it is), ``offset`` (its own lat/lon arithmetic), ``fly`` (one step),
    ``pre_arm_problem`` and ``mission_seq``. ``world`` is the fleet's clock (None: real time);
    ``clock_error_ms`` how far its clock (from GPS time) is off UTC."""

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
        self.body = Body()
        self.gps_noise_m, self.clock_error_ms = gps_noise_m, clock_error_ms
        self.rng = random.Random(vehicle.system_id)
        self.intervals = dict(DEFAULT_INTERVALS)
        self._due: dict[int, int] = {}
        self.silent = False  # a lost vehicle: it sends nothing

    # ---------------------------------------------------------------- for the firmware
    def offset(self, lat: int, lng: int, north: float, east: float) -> tuple[int, int]:
        raise NotImplementedError

    def fly(self, dt: float) -> None:
        raise NotImplementedError

    def pre_arm_problem(self) -> str | None:
        raise NotImplementedError

    def mission_seq(self) -> int:
        raise NotImplementedError

    @property
    def departed(self) -> bool:
        """It has left its start in the synchronized start."""
        raise NotImplementedError

    @property
    def mode_label(self) -> str:
        """Its flight mode in the commands' words (hold, auto, rtl, land, …)."""
        raise NotImplementedError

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
            self.fly(ms / 1000.0)
            self.send_due()

    def advance(self, ms: int) -> None:
        for _ in range(max(1, ms // STEP_MS)):
            self.advance_own(STEP_MS)

    def frames(self) -> list[bytes]:
        """What it sends; nothing once it is lost (``silent``)."""
        out = super().frames()
        return [] if self.silent else out

    def utc_ms(self) -> int:
        """UTC from GPS time (the world's, or the machine's on a real-time link such as
        ``UdpVehicle``), off by ``clock_error_ms``."""
        base = self.world.utc_ms if self.world is not None else round(time.time() * 1000)
        return base + self.clock_error_ms

    def _telemetry(self) -> None:
        """The 1 Hz telemetry of ``ScriptedAutopilot`` is replaced by the scheduled streams."""

    # ---------------------------------------------------------------- the streams
    def set_interval(self, msg_id: int, interval_us: int) -> int:
        """The common rule of MAV_CMD_SET_MESSAGE_INTERVAL (ArduPilot's
        GCS_MAVLINK::set_message_interval, PX4's mavlink_receiver set_message_interval): 0 the
        default rate, −1 stop, otherwise µs (at most 60 s, at least 1 ms)."""
        if interval_us == 0:
            if msg_id not in DEFAULT_INTERVALS:
                return int(mavlink.MAV_RESULT_FAILED)
            ms = DEFAULT_INTERVALS[msg_id]
        elif interval_us == -1:
            ms = 0
        else:
            ms = min(max(interval_us // 1000, 1), 60000)
        self.intervals[msg_id] = ms
        self._due[msg_id] = self.now_ms
        return int(mavlink.MAV_RESULT_ACCEPTED)

    def send_due(self) -> None:
        if self.silent:
            return
        for msg_id, interval in self.intervals.items():
            if interval <= 0 or self.now_ms < self._due.get(msg_id, 0):
                continue
            self._due[msg_id] = self.now_ms + interval
            if (msg := self.stream(msg_id)) is not None:
                self.send(msg)

    def noisy(self) -> tuple[int, int, int]:
        lat, lng, alt = self.position()
        if self.gps_noise_m <= 0:
            return lat, lng, alt
        n, e, u = (self.rng.gauss(0.0, self.gps_noise_m) for _ in range(3))
        lat, lng = self.offset(lat, lng, n, e)
        return lat, lng, alt + round(u * 1000)

    def stream(self, msg_id: int) -> Message | None:
        """The standard telemetry messages, as both firmwares fill them."""
        b, now, sats = self.body, self.now_ms, self.state.satellites
        if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            return self.heartbeat()
        if msg_id == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            lat, lng, alt = self.noisy()
            rel = alt - round(self.state.home[2] * 1000)
            vn, ve, vu = (round(v * 100) for v in b.vel)
            heading = round(math.degrees(math.atan2(b.vel[1], b.vel[0])) % 360 * 100)
            return mavlink.MAVLink_global_position_int_message(
                now, lat, lng, alt, rel, vn, ve, -vu, heading
            )
        if msg_id == mavlink.MAVLINK_MSG_ID_GPS_RAW_INT:
            fix = mavlink.GPS_FIX_TYPE_3D_FIX if sats >= 6 else mavlink.GPS_FIX_TYPE_NO_FIX
            lat, lng, alt = self.noisy()
            ground = round(float(np.linalg.norm(b.vel[:2])) * 100)
            return mavlink.MAVLink_gps_raw_int_message(
                now * 1000, fix, lat, lng, alt, 80, 120, ground, 0, sats
            )
        if msg_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS:
            present = mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_PREARM_CHECK
            healthy = mavlink.MAV_SYS_STATUS_SENSOR_GPS if sats >= 6 else 0
            if self.pre_arm_problem() is None:
                healthy |= mavlink.MAV_SYS_STATUS_PREARM_CHECK
            return mavlink.MAVLink_sys_status_message(
                present, present, healthy, 0, 15800, 120, 87, 0, 0, 0, 0, 0, 0
            )
        if msg_id == mavlink.MAVLINK_MSG_ID_ATTITUDE:
            yaw = math.atan2(b.vel[1], b.vel[0]) if np.linalg.norm(b.vel[:2]) > 0.1 else 0.0
            return mavlink.MAVLink_attitude_message(now, 0.0, 0.0, yaw, 0.0, 0.0, 0.0)
        if msg_id == mavlink.MAVLINK_MSG_ID_SYSTEM_TIME:
            return mavlink.MAVLink_system_time_message(self.utc_ms() * 1000, now)
        if msg_id == mavlink.MAVLINK_MSG_ID_MISSION_CURRENT:
            return mavlink.MAVLink_mission_current_message(self.mission_seq())
        return None
