"""Flights as the API runs them: one formation flight at a time, controlled by one operator,
watched by any, stored beside the jobs (table ``flights``) with its telemetry logs in the
flight store.

``Flights.start`` looks at the vehicles (``probe_all``: autopilot, parameters), then runs a
``FormationFlight`` in a thread: preflight, the synchronized start (the missions made by the
release path with the common start instant), then the flight loop until every vehicle that
flew has landed and disarmed, the operator ends it, or ``MAX_OVER_S`` past the plan's end.
What was found and done is saved as it happens (status, start instant, refusals, events);
``live`` is the state now (each UAV against the timed plan, alarms), ``report`` the flight
report (from the live tracks, or from the logs once the flight is over).

The operator who started the flight holds its ``control_key``: commands without it are refused
(409: another operator controls this flight) unless taken over explicitly (``take_control``,
recorded as an event). A flight the server stopped in the middle reads ``interrupted`` after a
restart: its record and logs are kept; the vehicles fly on with their missions.
"""

from __future__ import annotations

import secrets
import threading
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field
from sqlalchemy import select

from gpso.core.errors import Conflict, NotFound
from gpso.safety.flight_report import FlightReport
from gpso.scenario import Plan
from gpso.store import FlightRow, Store, new_id
from gpso.terrain import DemFolders
from gpso.vehicle.flight_log import read_tlog, report_of
from gpso.vehicle.flying import (
    STEP_S,
    FlightEvent,
    FlightSettings,
    FormationFlight,
    PreflightCheck,
    StartRefused,
    SystemClock,
    mode_name,
    result_name,
)
from gpso.vehicle.layout import Mission, MissionSettings
from gpso.vehicle.link import Link, MavlinkLink, Vehicle
from gpso.vehicle.mission_protocol import Timeouts
from gpso.vehicle.probe import probe_all
from gpso.vehicle.release import Fleet, release

__all__ = ["FlightLive", "FlightState", "Flights", "UavLive"]

FlightStatus = Literal["starting", "flying", "ended", "refused", "interrupted", "failed"]
#: The flight loop stops this long after the plan's end even if a vehicle is still armed.
MAX_OVER_S = 1800.0
#: How often a flight's record is saved while it flies (s).
SAVE_EVERY_S = 1.0
#: Trail points per UAV in the live state.
TRAIL_POINTS = 300


class FlightState(BaseModel):
    """A flight as stored."""

    id: str
    job_id: str
    status: FlightStatus
    vehicles: list[dict[str, object]]
    start_at_utc_s: float | None
    problems: list[str] = Field(description="Why the start was refused, or what went wrong.")
    events: list[FlightEvent]


class UavLive(BaseModel):
    """One UAV now."""

    uav: str
    heard: bool
    lost: bool
    armed: bool
    mode: str | None
    satellites: int
    battery_pct: int | None
    lat: float | None
    lon: float | None
    alt_amsl_m: float | None
    x_m: float | None
    y_m: float | None
    cross_m: float | None = Field(description="Distance from its planned path.")
    along_m: float | None = Field(description="Ahead (+) of or behind its timed place (m).")
    ahead_s: float | None = Field(description="Ahead (+) of or behind the timetable (s).")
    planned_x_m: float | None
    planned_y_m: float | None
    trail: list[tuple[float, float, float]] = Field(
        description="Recent positions: local x, y and altitude AMSL (m)."
    )
    texts: list[str]
    margins: list[str] = Field(description="The margins it is eating into now, in words.")


class FlightLive(BaseModel):
    """The flight now, for the live view."""

    id: str
    status: FlightStatus
    mission_time_s: float | None = Field(description="Since the start instant (< 0 before).")
    uavs: list[UavLive]
    close_pairs: list[tuple[str, str, float]]
    alarms: list[FlightEvent]
    tolerances: dict[str, float | None]


class _Running:
    """The flight in progress: its controller and its thread's end."""

    def __init__(self, flight: FormationFlight, key: str) -> None:
        self.flight, self.key = flight, key
        self.end = threading.Event()
        self.status: FlightStatus = "starting"
        self.problems: list[str] = []


class Flights:
    """Flights stored beside the jobs; at most one flying at a time."""

    def __init__(
        self,
        store: Store,
        folder: Path,
        base_dir: DemFolders = None,
        connect: Callable[[Vehicle], Link] = MavlinkLink,
    ) -> None:
        self.store, self.folder, self.base_dir, self.connect = store, folder, base_dir, connect
        #: Told the live state of the flight in progress about twice a second (the API shows
        #: it in the 3-D view); None: nobody.
        self.on_live: Callable[[FlightLive], None] | None = None
        self._running: dict[str, _Running] = {}
        self._lock = threading.Lock()

    # ---------------------------------------------------------------- store
    def _save(self, flight_id: str, run: _Running) -> None:
        f = run.flight
        with self.store.session() as s:
            row = s.get(FlightRow, flight_id)
            if row is None:
                return
            row.status, row.start_at, row.problems = run.status, f.start_at, run.problems
            row.events = [e.model_dump() for e in list(f.events)]

    def get(self, flight_id: str) -> FlightState:
        with self.store.session() as s:
            row = s.get(FlightRow, flight_id)
            if row is None:
                raise NotFound("flight", flight_id)
            return _state(row)

    def all(self) -> list[FlightState]:
        with self.store.session() as s:
            rows = s.scalars(select(FlightRow).order_by(FlightRow.created_at.desc())).all()
            return [_state(r) for r in rows]

    def recover(self) -> None:
        """Flights a stopped server left starting or flying are ``interrupted``."""
        note = "the server stopped during the flight: the vehicles fly on with their missions"
        with self.store.session() as s:
            for row in s.scalars(
                select(FlightRow).where(FlightRow.status.in_(["starting", "flying"]))
            ):
                row.status, row.problems = "interrupted", [*row.problems, note]

    # ---------------------------------------------------------------- preflight and start
    def preflight(self, plan: Plan, vehicles: list[Vehicle]) -> list[PreflightCheck]:
        """Each vehicle's preflight items, on links opened for it and closed after."""
        links, closed = self._open(vehicles)
        try:
            flight = FormationFlight(plan, links, SystemClock(), base_dir=self.base_dir)
            flight.request_rates()
            checks = flight.preflight()
        finally:
            for link in links.values():
                link.close()
        # a vehicle whose link did not open: why, in its place ("no vehicle" would say nothing)
        return [
            PreflightCheck(uav=c.uav, item="link", ok=False, detail=closed[c.uav])
            if c.uav in closed
            else c
            for c in checks
        ]

    def _open(self, vehicles: list[Vehicle]) -> tuple[dict[str, Link], dict[str, str]]:
        """A link to each vehicle, and why the others could not be opened (by UAV id): a
        serial port that is not there, a vehicle another user of this service has."""
        links: dict[str, Link] = {}
        closed: dict[str, str] = {}
        for v in vehicles:
            try:
                links[v.uav_id] = self.connect(v)
            except Exception as e:  # said per vehicle, never a 500
                closed[v.uav_id] = f"cannot open {v.connection}: {e}"
        return links, closed

    def start(
        self,
        job_id: str,
        plan: Plan,
        vehicles: list[Vehicle],
        settings: FlightSettings,
        timeouts: Timeouts,
    ) -> tuple[FlightState, str]:
        """Start a flight in a thread: its state as stored now, and the control key."""
        with self._lock:
            if any(r.status in ("starting", "flying") for r in self._running.values()):
                raise Conflict("a flight is already in progress: one formation at a time")
            flight_id = new_id()
            states = probe_all(vehicles, listen_s=3.0)
            fleet = Fleet(vehicles, states)
            links, closed = self._open(vehicles)
            if closed:
                for link in links.values():
                    link.close()
                raise Conflict("; ".join(f"{u}: {why}" for u, why in closed.items()))
            folder = self.folder / flight_id
            flight = FormationFlight(
                plan, links, SystemClock(), folder=folder, settings=settings, base_dir=self.base_dir
            )
            run = _Running(flight, secrets.token_urlsafe(16))
            self._running[flight_id] = run
            with self.store.session() as s:
                s.add(
                    FlightRow(
                        id=flight_id,
                        job_id=job_id,
                        status="starting",
                        vehicles=[_spec(v) for v in vehicles],
                        settings=settings.model_dump(),
                        start_at=None,
                        problems=[],
                        events=[],
                    )
                )

        def prepare(at: datetime) -> list[Mission]:
            ms = MissionSettings(start_at=at, end="land")
            return release(plan, ms, fleet=fleet, base_dir=self.base_dir).missions

        threading.Thread(
            target=self._fly,
            args=(flight_id, run, prepare, timeouts),
            name=f"flight-{flight_id}",
            daemon=True,
        ).start()
        return self.get(flight_id), run.key

    def _fly(
        self,
        flight_id: str,
        run: _Running,
        prepare: Callable[[datetime], list[Mission]],
        timeouts: Timeouts,
    ) -> None:
        f = run.flight
        try:
            f.start(prepare, timeouts)
            run.status = "flying"
            self._save(flight_id, run)
            self._loop(flight_id, run)
            run.status = "ended"
        except StartRefused as e:
            run.status, run.problems = "refused", e.problems
        except Exception as e:  # a link that broke, a vehicle that went away: said, not hidden
            run.status, run.problems = "failed", [f"{type(e).__name__}: {e}"]
        finally:
            f.close()
            self._save(flight_id, run)
            for v in f.vehicles.values():
                v.link.close()
            # over: its record and logs speak for it now (a flight's tracks are not kept in
            # memory for the server's life)
            with self._lock:
                self._running.pop(flight_id, None)

    def _loop(self, flight_id: str, run: _Running) -> None:
        f = run.flight
        assert f.start_at is not None
        last_save = f.clock.now()
        flew: set[str] = set()
        while not run.end.is_set():
            f.clock.sleep(STEP_S)
            f.step()
            now = f.clock.now()
            flew |= {u for u, v in f.vehicles.items() if v.track.armed}
            landed = flew and all(not f.vehicles[u].track.armed for u in flew)
            if (now > f.start_at and landed) or now > f.start_at + f.motion.duration_s + MAX_OVER_S:
                return
            if now - last_save >= SAVE_EVERY_S:
                self._save(flight_id, run)
                last_save = now
                if self.on_live is not None:
                    self.on_live(self.live(flight_id))

    # ---------------------------------------------------------------- control
    def _controlled(self, flight_id: str, key: str | None) -> _Running:
        run = self._running.get(flight_id)
        if run is None or run.status not in ("starting", "flying"):
            self.get(flight_id)  # 404 for an unknown one
            raise Conflict(f"flight {flight_id} is not in progress")
        if key != run.key:
            raise Conflict(
                "another operator controls this flight: watch it, or take control (confirmed)"
            )
        return run

    def take_control(self, flight_id: str) -> str:
        """A new control key for the operator taking over (the old one stops working)."""
        run = self._running.get(flight_id)
        if run is None or run.status not in ("starting", "flying"):
            self.get(flight_id)
            raise Conflict(f"flight {flight_id} is not in progress")
        run.key = secrets.token_urlsafe(16)
        run.flight._event("note", "another operator took control")
        return run.key

    def command(
        self, flight_id: str, key: str | None, action: str, uavs: list[str] | None
    ) -> dict[str, str]:
        """Hold, RTL or Land for ``uavs`` (all when None): each vehicle's answer."""
        run = self._controlled(flight_id, key)
        f = run.flight
        unknown = [u for u in uavs or [] if u not in f.vehicles]
        if unknown:
            raise Conflict(f"no vehicle for {', '.join(unknown)} in this flight")
        results = {"hold": f.hold, "rtl": f.rtl, "land": f.land}[action](uavs)
        return {u: result_name(r) for u, r in results.items()}

    def end(self, flight_id: str, key: str | None) -> None:
        """Stop following the flight (the vehicles keep flying what they were told)."""
        self._controlled(flight_id, key).end.set()

    # ---------------------------------------------------------------- watching
    def live(self, flight_id: str) -> FlightLive:
        run = self._running.get(flight_id)
        if run is None:
            state = self.get(flight_id)
            return FlightLive(
                id=flight_id,
                status=state.status,
                mission_time_s=None,
                uavs=[],
                close_pairs=[],
                alarms=[e for e in state.events if e.kind == "alarm"],
                tolerances={},
            )
        f = run.flight
        with f.lock:
            now = f.live()
            positions = f.positions()
            uavs = []
            for u, v in f.vehicles.items():
                t = v.track
                last = t.last
                pos = positions.get(u)
                dev = now.deviations.get(u)
                trail = list(t.samples)[-TRAIL_POINTS:]
                xs, ys = (
                    f.frame.local(
                        np.array([s.lat for s in trail]), np.array([s.lon for s in trail])
                    )
                    if trail
                    else (np.zeros(0), np.zeros(0))
                )
                uavs.append(
                    UavLive(
                        uav=u,
                        heard=t.heard_s is not None,
                        lost=v.lost,
                        armed=t.armed,
                        mode=mode_name(t.custom_mode, t.autopilot),
                        satellites=t.satellites,
                        battery_pct=t.battery_pct,
                        lat=None if last is None else last.lat,
                        lon=None if last is None else last.lon,
                        alt_amsl_m=None if last is None else last.alt_amsl_m,
                        x_m=None if pos is None else float(pos[0]),
                        y_m=None if pos is None else float(pos[1]),
                        cross_m=None if dev is None else dev.cross_m,
                        along_m=None if dev is None else dev.along_m,
                        ahead_s=None if dev is None else dev.ahead_s,
                        planned_x_m=None if dev is None else float(dev.planned[0]),
                        planned_y_m=None if dev is None else float(dev.planned[1]),
                        trail=[
                            (float(x), float(y), s.alt_amsl_m)
                            for x, y, s in zip(xs, ys, trail, strict=True)
                        ],
                        texts=[text for _, _, text in list(t.texts)[-5:]],
                        margins=[what for _, what in now.eaten.get(u, [])],
                    )
                )
            r = f.plan.certificate.robustness if f.plan.certificate else None
            return FlightLive(
                id=flight_id,
                status=run.status,
                mission_time_s=f.mission_time(),
                uavs=uavs,
                close_pairs=now.close_pairs,
                alarms=list(f.raised),
                tolerances={
                    "start_skew_s": None if r is None else r.start_skew_s,
                    "along_track_m": None if r is None else r.along_track_m,
                    "across_track_m": None if r is None else r.across_track_m,
                },
            )

    def report(self, flight_id: str, plan: Plan) -> FlightReport:
        """The flight report: from the live tracks while it flies, from its logs after."""
        run = self._running.get(flight_id)
        if run is not None and run.flight.start_at is not None:
            with run.flight.lock:
                return run.flight.report()
        state = self.get(flight_id)
        if state.start_at_utc_s is None:
            raise Conflict(f"flight {flight_id} never started: there is nothing to report")
        logs = {
            str(v["uav_id"]): self.folder / flight_id / f"{v['uav_id']}.tlog"
            for v in state.vehicles
        }
        # a vehicle whose log is missing (the flight never reached it) has no samples
        tracks = {u: read_tlog(p, u) for u, p in logs.items() if p.is_file()}

        return report_of(plan, tracks, state.start_at_utc_s, self.base_dir)


def _spec(v: Vehicle) -> dict[str, object]:
    return {"uav_id": v.uav_id, "connection": v.connection, "system_id": v.system_id}


def _state(row: FlightRow) -> FlightState:
    return FlightState(
        id=row.id,
        job_id=row.job_id,
        status=row.status,
        vehicles=list(row.vehicles),
        start_at_utc_s=row.start_at,
        problems=list(row.problems),
        events=[FlightEvent.model_validate(e) for e in row.events],
    )
