"""Fly a formation: preflight, a synchronized start, live tracking against the timed plan and
its margins, Hold / RTL / Land for all or one, and the flight's logs.

The plan is a timed plan: its separation holds only if the UAVs leave their starts together
and keep to the timetable (``gpso.safety.robustness`` says how much skew it tolerates). On
ArduCopter the start is a timed wait *in each mission* (``MissionSettings.start_at``: a
NAV_DELAY to one UTC second, the vehicle's clock from GPS time), so it does not depend on the
radio's latency; PX4 has no timed wait in a mission (its NAV_DELAY is relative only), so the
ground station takes each PX4 off, puts it on its start and sends MISSION_START to every PX4 at
the instant, one right after another (the spread of the sends is recorded).

``FormationFlight`` runs on a ``Clock`` (the system's; a simulated one in the tests, where a
fleet of scripted vehicles flies in its time) and one ``Link`` per UAV:

1. ``preflight``: per vehicle the heartbeat, the link (≥ 4 positions a second, as asked for
   with MAV_CMD_SET_MESSAGE_INTERVAL), the autopilot (ArduPilot or PX4), a 3-D GPS fix
   with ≥ 6 satellites, the pre-arm bit of SYS_STATUS, the battery, not armed, and its
   position against its UAV's planned start (horizontal and vertical); each failure names the
   vehicle and the reason.
2. ``start``: refused (nothing armed) unless every vehicle passes preflight and the plan's
   start-skew tolerance covers what the start achieves (``NAV_DELAY_SKEW_S``); then the
   missions with the common start instant are made by the caller's ``prepare`` (the release
   path: certificate and overrides) and uploaded verified; every ArduCopter is put in GUIDED,
   every vehicle armed — if any refuses, every armed one is disarmed and nothing flies — then
   each ArduCopter in AUTO (it takes off, goes onto its start and waits there) and each PX4
   taken off and put on its start (``_px4_onto_starts``; a refusal in the air holds all). A
   vehicle not on its start ``READY_BEFORE_S`` before the instant holds the whole formation
   (an ArduCopter's NAV_DELAY would otherwise wait a day: ``AP_RTC::get_time_utc``).
3. ``step``: reads every link, writes the tlogs, updates each vehicle's track, and raises the
   alarms: a vehicle silent for ``LOST_AFTER_S`` (then the operator's policy: the others hold,
   or go on), a pair closer than r_i + r_j + d_s (optionally holding everyone: ``auto_hold``).
4. ``hold`` (ArduCopter BRAKE, PX4 HOLD), ``rtl``, ``land``: to all or one, each COMMAND_ACK
   recorded.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from itertools import combinations
from pathlib import Path
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, Field
from pymavlink.dialects.v20 import common as mavlink

from gpso.safety import TimedPaths
from gpso.safety.flight_report import FlightReport
from gpso.safety.geometry import bilinear
from gpso.safety.tracking import Deviation, TimedMotion
from gpso.scenario import Plan
from gpso.terrain import DemFolders
from gpso.terrain.frame import LocalFrame, local_frame
from gpso.terrain.grid import load_height_grid
from gpso.vehicle.flight_log import report_of
from gpso.vehicle.layout import Mission
from gpso.vehicle.link import Link, Message
from gpso.vehicle.mission_protocol import Timeouts, UploadResult, upload_all
from gpso.vehicle.telemetry import REQUESTED_RATES_HZ, TELEMETRY, Tlog, Track

__all__ = [
    "NAV_DELAY_SKEW_S",
    "Clock",
    "FlightEvent",
    "FormationFlight",
    "Live",
    "PreflightCheck",
    "StartRefused",
    "SystemClock",
    "mode_name",
    "result_name",
]

#: ArduCopter's custom modes (ArduCopter/mode.h Mode::Number).
COPTER_MODES = {"auto": 3, "guided": 4, "loiter": 5, "rtl": 6, "land": 9, "hold": 17}
#: PX4's main mode AUTO and its sub modes (px4_custom_mode.h; "auto" is MISSION, "hold" LOITER).
PX4_AUTO = 4
PX4_SUB_MODES = {"ready": 1, "takeoff": 2, "hold": 3, "auto": 4, "rtl": 5, "land": 6}
#: The start skew a synchronized start achieves: between ArduCopters, a NAV_DELAY to a UTC
#: second (their RTCs come from GPS time, AP_RTC; the wait ends at the main loop's first pass
#: past it, verify_nav_delay at 400 Hz; 0.1 s bounds the GPS-to-RTC error of a serial GPS
#: without a time pulse); for PX4s, MISSION_START sent to each one after another at the
#: instant (the sends' spread is recorded: milliseconds; the links' latency adds to it).
#: Measured for every flight on the vehicles' own clocks (the flight report's start skew).
NAV_DELAY_SKEW_S = 0.1
#: Every vehicle must be waiting on its start this long before the instant.
READY_BEFORE_S = 2.0
#: How long preflight listens to every link, and the position rate a live view needs (Hz).
PREFLIGHT_LISTEN_S = 1.5
MIN_POSITION_HZ = 4.0
#: A vehicle silent this long is lost.
LOST_AFTER_S = 3.0
#: How long a command's COMMAND_ACK is waited for.
ACK_WAIT_S = 3.0
#: The polling step of the flight loop.
STEP_S = 0.05
#: Events kept per flight (the newest).
MAX_EVENTS = 2000


class Clock(Protocol):
    """UTC seconds, and a way to let time pass."""

    def now(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class SystemClock:
    """The machine's clock."""

    def now(self) -> float:
        return time.time()

    def sleep(self, seconds: float) -> None:
        time.sleep(seconds)


class PreflightCheck(BaseModel):
    """One preflight item of one vehicle (the position item: where the vehicle is, in the
    plan's local frame, so that a client can replan from there)."""

    uav: str
    item: str
    ok: bool
    detail: str
    x_m: float | None = None
    y_m: float | None = None


class FlightEvent(BaseModel):
    """Something that happened in the flight: a command and its answers, an alarm, a text."""

    utc_s: float
    kind: Literal["command", "ack", "alarm", "text", "start", "note"]
    uav: str | None = None
    text: str


class StartRefused(Exception):
    """The formation was not started; ``problems`` name each vehicle and why."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("; ".join(problems))
        self.problems = problems


class FlightSettings(BaseModel):
    """The operator's choices for a flight."""

    start_tolerance_m: float = Field(
        2.0, gt=0.0, le=100.0, description="Farthest a vehicle may stand from its start."
    )
    vertical_tolerance_m: float = Field(
        5.0, gt=0.0, le=100.0, description="Largest altitude difference at the start (GPS)."
    )
    min_battery_pct: int = Field(30, ge=0, le=100)
    lead_s: float = Field(
        20.0,
        ge=2.0,
        le=600.0,
        description="Time for the uploads and the arming, before the take-offs' own time and "
        "the wait on the starts (a start the uploads overran is refused: start again with "
        "more).",
    )
    lost_policy: Literal["hold", "continue"] = Field(
        "hold", description="When a vehicle is lost: the others hold, or go on."
    )
    auto_hold: bool = Field(False, description="Hold everyone when a margin is being eaten.")


@dataclass(frozen=True)
class Live:
    """The flight now: mission time (None before the start), each UAV's deviation from the
    timed plan, the pairs closer than r_i + r_j + d_s / 2 (a, b, distance m), and per UAV the
    margins being eaten during the planned flight, in words: more than half of d_s gone to an
    obstacle, lower than h_min / 2 or higher than h_max above the terrain, further off its track
    or its timetable than the plan tolerates. A plan that grazes d_s (an optimised one does) is
    not an alarm at every graze: d_s is there to absorb the tracking error; half of it gone is."""

    time_s: float | None
    deviations: dict[str, Deviation]
    close_pairs: list[tuple[str, str, float]]
    eaten: dict[str, list[tuple[str, str]]]  # per UAV: (kind, what)


@dataclass
class _Vehicle:
    uav: str
    link: Link
    track: Track
    tlog: Tlog | None
    acks: list[tuple[float, int, int]] = field(default_factory=list)  # (t, command, result)
    lost: bool = False


class FormationFlight:
    """One flight of ``plan``'s formation (see the module's docstring)."""

    def __init__(
        self,
        plan: Plan,
        links: Mapping[str, Link],
        clock: Clock,
        *,
        folder: Path | None = None,
        settings: FlightSettings | None = None,
        base_dir: DemFolders = None,
    ) -> None:
        self.plan = plan
        self.clock = clock
        self.settings = settings or FlightSettings()
        self.folder = folder
        self.base_dir = base_dir
        self.frame: LocalFrame = local_frame(plan.scenario, base_dir)
        paths = TimedPaths.of(plan)
        self.motion = TimedMotion(paths.xyz, paths.times)
        self.grid = load_height_grid(plan.scenario, base_dir)
        self.vehicles = {
            u: _Vehicle(u, link, Track(u), Tlog(folder / f"{u}.tlog") if folder else None)
            for u, link in links.items()
        }
        #: What happened, the newest ``MAX_EVENTS`` (a vehicle flooding status texts cannot
        #: grow it without bound); every alarm also in ``raised``, once per kind and vehicle.
        self.events: deque[FlightEvent] = deque(maxlen=MAX_EVENTS)
        self.raised: list[FlightEvent] = []
        self.start_at: float | None = None
        self.alarms: dict[tuple[str, str], float] = {}
        #: One thread at a time reads the links or commands (the flight loop, an operator).
        self.lock = threading.RLock()

    # ---------------------------------------------------------------- reading
    def step(self) -> None:
        """Read every link, log it, update the tracks; then the alarms."""
        with self.lock:
            self._step()

    def _step(self) -> None:
        now = self.clock.now()
        for v in self.vehicles.values():
            for msg in v.link.drain(TELEMETRY):
                if v.tlog is not None:
                    v.tlog.write(msg, now)
                v.track.update(msg, now)
                if msg.get_type() == "COMMAND_ACK":
                    v.acks.append((now, int(msg.command), int(msg.result)))
                elif msg.get_type() == "STATUSTEXT":
                    self._event("text", v.track.texts[-1][2], v.uav)
        self._alarms(now)

    def run_for(self, seconds: float) -> None:
        """``step`` every ``STEP_S`` for ``seconds``."""
        end = self.clock.now() + seconds
        while self.clock.now() < end:
            self.clock.sleep(STEP_S)
            self.step()

    def _event(self, kind: str, text: str, uav: str | None = None) -> None:
        event = FlightEvent(utc_s=self.clock.now(), kind=kind, uav=uav, text=text)
        self.events.append(event)
        if kind == "alarm":
            self.raised.append(event)

    def _alarm(self, key: str, uav: str | None, text: str) -> bool:
        """Raise an alarm once (True the first time)."""
        if (uav or "", key) in self.alarms:
            return False
        self.alarms[(uav or "", key)] = self.clock.now()
        self._event("alarm", text, uav)
        return True

    def _alarms(self, now: float) -> None:
        for v in self.vehicles.values():
            heard = v.track.heard_s
            if heard is not None and now - heard >= LOST_AFTER_S and not v.lost:
                v.lost = True
                self._alarm("lost", v.uav, f"{v.uav} lost: no heartbeat for {now - heard:.1f} s")
                if self.settings.lost_policy == "hold" and self.start_at is not None:
                    self.hold([u for u, o in self.vehicles.items() if not o.lost])
        if self.start_at is None or now < self.start_at:
            return
        live = self.live()
        raised = [
            self._alarm(f"separation {b}", a, f"{a} and {b} {d:.2f} m apart")
            for a, b, d in live.close_pairs
        ]
        for u, eaten in live.eaten.items():
            raised += [self._alarm(kind, u, f"{u}: {what}") for kind, what in eaten]
        if any(raised) and self.settings.auto_hold:
            self._event("note", "a margin is being eaten: holding everyone (auto hold)")
            self.hold()

    # ---------------------------------------------------------------- commands
    def command(
        self, uavs: Sequence[str], command: int, *params: float, wait: bool = True
    ) -> dict[str, int | None]:
        """COMMAND_LONG to each of ``uavs``; their MAV_RESULT (None: no answer in time)."""
        with self.lock:
            return self._command(uavs, command, *params, wait=wait)

    def _command(
        self, uavs: Sequence[str], command: int, *params: float, wait: bool = True
    ) -> dict[str, int | None]:
        p = [*params, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0][:7]
        sent = self.clock.now()
        for u in uavs:
            v = self.vehicles[u]
            v.link.send(
                mavlink.MAVLink_command_long_message(
                    v.link.vehicle.system_id, v.link.vehicle.component_id, command, 0, *p
                )
            )
            self._event("command", f"{_name(command)} {p[:2]}", u)
        results: dict[str, int | None] = dict.fromkeys(uavs)
        if not wait:
            return results
        while self.clock.now() - sent < ACK_WAIT_S and any(r is None for r in results.values()):
            self.clock.sleep(STEP_S)
            self.step()
            for u in uavs:
                for t, cmd, result in self.vehicles[u].acks:
                    if cmd == command and t >= sent and results[u] is None:
                        results[u] = result
        for u, r in results.items():
            self._event("ack", f"{_name(command)}: {result_name(r)}", u)
        return results

    def is_px4(self, uav: str) -> bool:
        return bool(self.vehicles[uav].track.autopilot == mavlink.MAV_AUTOPILOT_PX4)

    def set_mode(self, uavs: Sequence[str], mode: str) -> dict[str, int | None]:
        """MAV_CMD_DO_SET_MODE with each autopilot's custom mode: ArduCopter's mode number in
        param2; PX4's main mode in param2 and sub mode in param3 (Commander::handle_command)."""
        flag = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
        px4 = [u for u in uavs if self.is_px4(u)]
        ardupilot = [u for u in uavs if u not in px4]
        results: dict[str, int | None] = {}
        if ardupilot:
            results |= self.command(
                ardupilot, mavlink.MAV_CMD_DO_SET_MODE, flag, float(COPTER_MODES[mode])
            )
        if px4:
            sub = float(PX4_SUB_MODES[mode])
            results |= self.command(px4, mavlink.MAV_CMD_DO_SET_MODE, flag, PX4_AUTO, sub)
        return results

    def hold(self, uavs: Sequence[str] | None = None) -> dict[str, int | None]:
        """Hold: every vehicle (or ``uavs``) stops where it is (ArduCopter BRAKE, PX4
        HOLD)."""
        return self.set_mode(list(uavs or self.vehicles), "hold")

    def rtl(self, uavs: Sequence[str] | None = None) -> dict[str, int | None]:
        return self.set_mode(list(uavs or self.vehicles), "rtl")

    def land(self, uavs: Sequence[str] | None = None) -> dict[str, int | None]:
        return self.set_mode(list(uavs or self.vehicles), "land")

    def request_rates(self) -> None:
        """Ask each vehicle for the telemetry a flight needs (MAV_CMD_SET_MESSAGE_INTERVAL)."""
        for msg_id, hz in REQUESTED_RATES_HZ.items():
            self.command(
                list(self.vehicles), mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz
            )

    # ---------------------------------------------------------------- preflight and start
    def preflight(self) -> list[PreflightCheck]:
        """Every vehicle's preflight items (see the module's docstring)."""
        heard = {u: v.track.positions_heard for u, v in self.vehicles.items()}
        self.run_for(PREFLIGHT_LISTEN_S)
        # a vehicle not heard yet (a busy link, another station sharing it) gets until
        # LOST_AFTER_S before it is called silent
        waited = PREFLIGHT_LISTEN_S
        while waited < LOST_AFTER_S and any(
            v.track.heard_s is None for v in self.vehicles.values()
        ):
            self.run_for(0.25)
            waited += 0.25
        rates = {u: (v.track.positions_heard - heard[u]) / waited for u, v in self.vehicles.items()}
        now = self.clock.now()
        out = []
        starts = self.motion.xyz[:, 0]
        ids = [u.id for u in self.plan.uavs]
        for u in ids:
            v = self.vehicles.get(u)
            if v is None:
                out.append(PreflightCheck(uav=u, item="vehicle", ok=False, detail="no vehicle"))
                continue
            t = v.track

            def check(item: str, ok: bool, detail: str, uav: str = u, **at: float) -> None:
                out.append(PreflightCheck(uav=uav, item=item, ok=ok, detail=detail, **at))

            alive = t.heard_s is not None and now - t.heard_s < LOST_AFTER_S
            check("heartbeat", alive, "heard" if alive else "no heartbeat")
            rate = rates[u]
            check(
                "link",
                rate >= MIN_POSITION_HZ,
                f"{rate:.0f} positions/s ({MIN_POSITION_HZ:g} needed)",
            )
            known = {
                mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA: "ArduPilot",
                mavlink.MAV_AUTOPILOT_PX4: "PX4",
            }
            name = known.get(t.autopilot or -1)
            check("autopilot", name is not None, name or "neither ArduPilot nor PX4: not flown")
            gps = t.fix_type >= mavlink.GPS_FIX_TYPE_3D_FIX and t.satellites >= 6
            check("gps", gps, f"fix type {t.fix_type}, {t.satellites} satellites")
            check(
                "pre-arm", t.prearm_ok is True, "healthy" if t.prearm_ok else "pre-arm checks fail"
            )
            battery = t.battery_pct is None or t.battery_pct >= self.settings.min_battery_pct
            check(
                "battery", battery, f"{t.battery_pct} %" if t.battery_pct is not None else "unknown"
            )
            check("disarmed", not t.armed, "armed" if t.armed else "disarmed")
            last = t.last
            if last is None:
                check("position", False, "no position")
                continue
            x, y = self.frame.local(np.array([last.lat]), np.array([last.lon]))
            n = ids.index(u)
            off = float(math.hypot(float(x[0]) - starts[n, 0], float(y[0]) - starts[n, 1]))
            ground = float(self.plan.uavs[n].ground[0])
            up = last.alt_amsl_m - ground
            near = off <= self.settings.start_tolerance_m
            level = abs(up) <= self.settings.vertical_tolerance_m
            check(
                "position",
                near and level,
                f"{off:.1f} m from its start, {up:+.1f} m from the ground there",
                x_m=float(x[0]),
                y_m=float(y[0]),
            )
        return out

    def start(self, prepare: Callable[[datetime], list[Mission]], timeouts: Timeouts) -> float:
        """Start the formation (see the module's docstring); returns the start instant (UTC s).
        StartRefused, with nothing armed, when anything is not right."""
        self.request_rates()
        problems = [f"{c.uav}: {c.item} — {c.detail}" for c in self.preflight() if not c.ok]
        r = self.plan.certificate.robustness if self.plan.certificate else None
        if r is None:
            problems.append("the plan carries no start-skew tolerance: plan it again")
        elif r.start_skew_s < NAV_DELAY_SKEW_S:
            problems.append(
                f"the plan tolerates a start skew of {r.start_skew_s:.2f} s, less than the "
                f"{NAV_DELAY_SKEW_S:.2f} s a timed start achieves"
            )
        if problems:
            raise StartRefused(problems)
        at = math.ceil(self.clock.now() + self.settings.lead_s + self._climb_s() + READY_BEFORE_S)
        missions = prepare(datetime.fromtimestamp(at, UTC))
        ids = list(self.vehicles)
        by_uav = {m.uav_id: m for m in missions}
        results = upload_all(
            [self.vehicles[u].link.vehicle for u in ids],
            [by_uav[u] for u in ids],
            timeouts=timeouts,
            connect=lambda vehicle: _Borrowed(self.vehicles[vehicle.uav_id].link),
        )
        failed = [
            f"{u}: upload — {res.message}"
            for u, res in zip(ids, results, strict=True)
            if not _ok(res)
        ]
        if failed:
            raise StartRefused(failed)
        # the uploads took time: the instant must still leave the take-offs their time
        if self.clock.now() + self._climb_s() + READY_BEFORE_S > at:
            raise StartRefused(["the uploads took too long for the chosen start: start again"])
        px4 = [u for u in ids if self.is_px4(u)]
        ardupilot = [u for u in ids if u not in px4]
        if ardupilot:
            self._all_or_none(self.set_mode(ardupilot, "guided"), "guided", then="nothing")
        arm = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
        self._all_or_none(self.command(ids, arm, 1.0), "arm", then="disarm")
        if ardupilot:
            self._all_or_none(self.set_mode(ardupilot, "auto"), "auto", then="disarm")
        if px4:
            self._px4_onto_starts(px4)
        self.start_at = float(at)
        self._event(
            "start",
            f"formation leaves its starts at {datetime.fromtimestamp(at, UTC):%H:%M:%S} UTC",
        )
        delay_seq = {u: _delay_index(by_uav[u]) for u in ardupilot}
        while self.clock.now() < at - READY_BEFORE_S:
            self.clock.sleep(STEP_S)
            self.step()
        late = [u for u in ardupilot if self.vehicles[u].track.mission_seq != delay_seq[u]]
        late += [u for u in px4 if not self._on_start(u)]
        if late:
            self._alarm("not ready", None, f"not waiting on their starts: {', '.join(late)}")
            self.hold()
            raise StartRefused(
                [f"{u}: not on its start in time: the formation holds" for u in late]
            )
        if px4:
            self._px4_go(px4, at)
        return float(at)

    def _climb_s(self) -> float:
        """The longest take-off: the highest start above its ground at the slowest climb of
        the fleet (PX4's MPC_TKO_SPEED 1.5 m/s; ArduCopter's WPNAV_SPEED_UP 2.5 m/s), plus 3 s
        for the way onto the start and the acceleration."""
        climb = 1.5 if any(self.is_px4(u) for u in self.vehicles) else 2.5
        return float(max(p[0][2] for p in (u.waypoints for u in self.plan.uavs)) / climb + 3.0)

    def _start_place(self, uav: str) -> tuple[float, float, float]:
        """A UAV's planned start: latitude, longitude (°), altitude AMSL (m)."""
        n = [u.id for u in self.plan.uavs].index(uav)
        x, y, z = self.plan.uavs[n].waypoints[0]
        lat, lon = self.frame.geodetic(np.array([x]), np.array([y]))
        return float(lat[0]), float(lon[0]), float(self.plan.uavs[n].ground[0] + z)

    def _on_start(self, uav: str) -> bool:
        """Within a metre of its planned start (horizontally and in height)."""
        now = self.positions().get(uav)
        if now is None:
            return False
        n = [u.id for u in self.plan.uavs].index(uav)
        start = self.motion.xyz[n, 0]
        return bool(np.hypot(*(now[:2] - start[:2])) <= 1.0 and abs(now[2] - start[2]) <= 1.0)

    def _px4_onto_starts(self, px4: list[str]) -> None:
        """PX4 has no timed wait in a mission: each takes off (MAV_CMD_NAV_TAKEOFF, param7 its
        start's altitude AMSL: AUTO_TAKEOFF, then it holds) and is put on its start
        (MAV_CMD_DO_REPOSITION, param2 bit 0 the mode change: AUTO_LOITER there)."""
        results: dict[str, int | None] = {}
        for u in px4:
            _, _, alt = self._start_place(u)
            nan = math.nan
            results |= self.command([u], mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, alt)
        self._all_or_none(results, "take-off", then="land")
        deadline = self.clock.now() + self._climb_s() + 10.0
        while self.clock.now() < deadline and not all(
            (self.positions().get(u, np.zeros(3))[2] >= self._start_place(u)[2] - 0.5) for u in px4
        ):
            self.clock.sleep(STEP_S)
            self.step()
        results.clear()
        for u in px4:
            lat, lon, alt = self._start_place(u)
            results |= self.command(
                [u], mavlink.MAV_CMD_DO_REPOSITION, -1.0, 1.0, 0.0, math.nan, lat, lon, alt
            )
        self._all_or_none(results, "reposition", then="hold")

    def _px4_go(self, px4: list[str], at: float) -> None:
        """MISSION_START (param1 0: from the start) to every PX4 at the instant, one after
        another without waiting between; the spread of the sends is recorded, the answers
        checked (a refusal holds the formation)."""
        with self.lock:
            while (left := at - self.clock.now()) > 0:
                self.clock.sleep(min(left, STEP_S))
            first = self.clock.now()
            self._command(px4, mavlink.MAV_CMD_MISSION_START, 0.0, wait=False)
            spread = self.clock.now() - first
        self._event("start", f"MISSION_START sent to {len(px4)} PX4 within {spread * 1000:.0f} ms")
        sent = self.clock.now()
        while self.clock.now() - sent < ACK_WAIT_S:
            self.clock.sleep(STEP_S)
            self.step()
            answers = {u: self._ack_since(u, mavlink.MAV_CMD_MISSION_START, first) for u in px4}
            if all(a is not None for a in answers.values()):
                break
        bad = [u for u in px4 if answers[u] != mavlink.MAV_RESULT_ACCEPTED]
        for u in px4:
            self._event("ack", f"MISSION_START: {result_name(answers[u])}", u)
        if bad:
            self._alarm("start refused", None, f"MISSION_START refused by {', '.join(bad)}")
            self.hold()

    def _ack_since(self, uav: str, command: int, since: float) -> int | None:
        return next((r for t, c, r in self.vehicles[uav].acks if c == command and t >= since), None)

    def _all_or_none(
        self,
        results: dict[str, int | None],
        what: str,
        then: Literal["nothing", "disarm", "hold", "land"],
    ) -> None:
        bad = [u for u, r in results.items() if r != mavlink.MAV_RESULT_ACCEPTED]
        if not bad:
            return
        problems = []  # what each refusing vehicle said, before the disarming adds its own
        for u in bad:
            said = "; ".join(t for _, _, t in list(self.vehicles[u].track.texts)[-2:])
            problems.append(
                f"{u}: {what} refused ({result_name(results[u])})" + (f": {said}" if said else "")
            )
        if then == "disarm":  # still on the ground
            self.command(list(self.vehicles), mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)
        elif then in ("hold", "land"):  # in the air: none goes on
            getattr(self, then)()
        raise StartRefused(problems)

    # ---------------------------------------------------------------- live
    def mission_time(self) -> float | None:
        return None if self.start_at is None else self.clock.now() - self.start_at

    def positions(self) -> dict[str, npt.NDArray[np.float64]]:
        """Each vehicle's last position in the plan's local frame (x, y, alt AMSL)."""
        out = {}
        for u, v in self.vehicles.items():
            if (s := v.track.last) is not None:
                x, y = self.frame.local(np.array([s.lat]), np.array([s.lon]))
                out[u] = np.array([float(x[0]), float(y[0]), s.alt_amsl_m])
        return out

    def live(self) -> Live:
        """Deviations from the timed plan and the pairs closer than they may be, now."""
        t = self.mission_time()
        pos = self.positions()
        ids = [u.id for u in self.plan.uavs]
        sc = self.plan.scenario
        deviations = {}
        if t is not None:
            for n, u in enumerate(ids):
                if u in pos:
                    deviations[u] = self.motion.deviation(n, t, pos[u])
        close = []
        for a, b in combinations([u for u in ids if u in pos], 2):
            ua, ub = sc.uavs[ids.index(a)], sc.uavs[ids.index(b)]
            need = ua.body_radius_m + ub.body_radius_m + sc.safety_clearance_m / 2
            d = float(np.linalg.norm(pos[a] - pos[b]))
            if d < need:
                close.append((a, b, d))
        eaten = {u: self._eaten(ids.index(u), pos[u], deviations.get(u)) for u in pos}
        return Live(t, deviations, close, {u: e for u, e in eaten.items() if e})

    def _eaten(
        self, n: int, pos: npt.NDArray[np.float64], dev: Deviation | None
    ) -> list[tuple[str, str]]:
        """The margins UAV ``n`` at ``pos`` is eating into now (see ``Live``); only once the
        formation has left (before, it is taking off and waiting)."""
        t = self.mission_time()
        if dev is None or t is None or not 0.0 <= t <= self.motion.duration_s:
            return []  # before the start it takes off and waits, after the end it lands
        sc = self.plan.scenario
        body = sc.uavs[n].body_radius_m
        out: list[tuple[str, str]] = []
        d_s = sc.safety_clearance_m
        for ob in sc.obstacles:
            gap = float(np.hypot(pos[0] - ob.x, pos[1] - ob.y)) - ob.radius_m - body
            if gap < d_s / 2:
                what = f"{gap:.1f} m from '{ob.name}' (more than half of d_s {d_s:g} m gone)"
                out.append((f"obstacle {ob.name}", what))
        agl = float(pos[2] - bilinear(self.grid, pos[0], pos[1]))
        band = sc.altitude
        if agl < band.h_min_m / 2:
            out.append(("floor", f"{agl:.1f} m above the terrain (h_min {band.h_min_m:g} m)"))
        if agl > band.h_max_m:
            out.append(("ceiling", f"{agl:.1f} m above the terrain (h_max {band.h_max_m:g} m)"))
        r = self.plan.certificate.robustness if self.plan.certificate else None
        if r is not None and r.across_track_m is not None and dev.cross_m > r.across_track_m:
            out.append(
                ("track", f"{dev.cross_m:.1f} m off its track (tolerated {r.across_track_m:.1f} m)")
            )
        if r is not None and abs(dev.ahead_s) > r.start_skew_s / 2:
            side = "ahead of" if dev.ahead_s > 0 else "behind"
            tolerated = r.start_skew_s / 2
            out.append(
                (
                    "timetable",
                    f"{abs(dev.ahead_s):.1f} s {side} the timetable (tolerated {tolerated:.1f} s)",
                )
            )
        return out

    def report(self) -> FlightReport:
        """The flight report so far (``gpso.safety.flight_report``), from the live tracks."""
        if self.start_at is None:
            raise ValueError("the formation has not started")
        tracks = {u: v.track for u, v in self.vehicles.items()}
        return report_of(self.plan, tracks, self.start_at, self.base_dir)

    def close(self) -> None:
        """Close the logs and write the flight's record beside them."""
        for v in self.vehicles.values():
            if v.tlog is not None:
                v.tlog.close()
        if self.folder is not None:
            record = {
                "plan_seed": self.plan.seed,
                "scenario": self.plan.scenario.name,
                "start_at": self.start_at,
                "vehicles": {u: v.link.vehicle.connection for u, v in self.vehicles.items()},
                "events": [e.model_dump() for e in self.events],
            }
            (self.folder / "flight.json").write_text(json.dumps(record, indent=1))


class _Borrowed:
    """The flight's own link lent to an upload (which closes what it opened): one connection
    per vehicle, as a ``udpin`` port or a serial device allows."""

    def __init__(self, link: Link) -> None:
        self._link = link
        self.vehicle, self.heard = link.vehicle, link.heard
        self.terrain = link.terrain

    def send(self, msg: Message) -> None:
        self._link.send(msg)

    def recv(self, types: Sequence[str], timeout: float) -> Message | None:
        return self._link.recv(types, timeout)

    def drain(self, types: Sequence[str]) -> list[Message]:
        return self._link.drain(types)

    def close(self) -> None:
        """Not closed: the flight goes on with it."""


def _delay_index(mission: Mission) -> int | None:
    return next((it.seq for it in mission.items if it.command == mavlink.MAV_CMD_NAV_DELAY), None)


def _ok(result: UploadResult) -> bool:
    return result.status == "verified"


def mode_name(custom_mode: int | None, autopilot: int | None = None) -> str | None:
    """A custom mode's name in the commands' words ('hold' for ArduCopter's BRAKE and PX4's
    LOITER, 'auto' for a mission running)."""
    if custom_mode is None:
        return None
    if autopilot == mavlink.MAV_AUTOPILOT_PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        names = {v: k for k, v in PX4_SUB_MODES.items()}
        return names.get(sub, f"{main}/{sub}") if main == PX4_AUTO else f"{main}/{sub}"
    return next((k for k, v in COPTER_MODES.items() if v == custom_mode), str(custom_mode))


def _name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else str(command)


def result_name(result: int | None) -> str:
    """A MAV_RESULT in words ('ACCEPTED', 'DENIED' …; 'no answer' for None)."""
    if result is None:
        return "no answer"
    entry = mavlink.enums["MAV_RESULT"].get(result)
    return entry.name.removeprefix("MAV_RESULT_") if entry is not None else str(result)
