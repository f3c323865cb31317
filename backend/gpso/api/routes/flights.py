"""Formation flights of a finished job: preflight, start, the live state (and its event
stream), Hold / RTL / Land for all or one, and the flight report."""

from __future__ import annotations

import asyncio
import tempfile
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Annotated, Any, Literal

from anyio import to_thread
from fastapi import APIRouter, Header, Request, Response
from pydantic import BaseModel, Field
from sse_starlette.sse import EventSourceResponse

from gpso.api.deps import FlightsDep, JobsDep, SettingsDep
from gpso.api.errors import ApiError
from gpso.api.routes.missions import VehicleSpec
from gpso.api.schemas import ErrorBody
from gpso.safety.flight_report import FlightReport
from gpso.scenario import LIMITS, Robustness, Scenario
from gpso.vehicle.flights import FlightLive, FlightState
from gpso.vehicle.flying import FlightSettings, PreflightCheck
from gpso.vehicle.layout import MissionSettings
from gpso.vehicle.link import Vehicle
from gpso.vehicle.mission_protocol import Timeouts
from gpso.vehicle.release import release
from gpso.viz.flight_plots import plot_flight

router = APIRouter(tags=["flights"])
_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody},
    409: {"model": ErrorBody},
    422: {"model": ErrorBody},
}
KeyHeader = Annotated[str | None, Header(alias="X-Flight-Key", max_length=64)]


class PreflightRequest(BaseModel):
    job_id: str = Field(max_length=64)
    vehicles: list[VehicleSpec] = Field(min_length=1, max_length=LIMITS["uavs"])


class Preflight(BaseModel):
    checks: list[PreflightCheck]
    ready: bool = Field(description="Every item of every vehicle passes.")
    tolerances: Robustness | None = Field(description="What the plan tolerates (certificate).")


@router.post("/flights/preflight", responses=_ERRORS)
def preflight(body: PreflightRequest, jobs: JobsDep, flights: FlightsDep) -> Preflight:
    """Each vehicle's preflight items (heartbeat, autopilot, GPS, pre-arm, battery, disarmed,
    position against its planned start) and the plan's tolerances, before Start."""
    plan = jobs.plan(body.job_id)
    checks = flights.preflight(plan, _vehicles(body.vehicles))
    return Preflight(
        checks=checks,
        ready=all(c.ok for c in checks),
        tolerances=plan.certificate.robustness if plan.certificate else None,
    )


class FlightRequest(BaseModel):
    job_id: str = Field(max_length=64)
    vehicles: list[VehicleSpec] = Field(min_length=1, max_length=LIMITS["uavs"])
    settings: FlightSettings = Field(default_factory=FlightSettings)
    heartbeat_timeout_s: float = Field(5.0, gt=0, le=60)
    scenario: Scenario | None = Field(
        None, description="The scenario the flight is for (409 if the plan's differs)."
    )


class FlightStarted(BaseModel):
    flight: FlightState
    control_key: str = Field(description="Send it as X-Flight-Key with every command.")


@router.post("/flights", status_code=202, responses=_ERRORS)
def start_flight(
    body: FlightRequest, jobs: JobsDep, flights: FlightsDep, settings: SettingsDep
) -> FlightStarted:
    """Start the formation: refused at once (409) for a plan that may not fly or is out of
    date, or while another flight is in progress; then preflight and the synchronized start
    run in the background (a refusal there reads ``refused`` with its reasons, nothing
    armed). Follow it at ``GET /api/flights/{id}/live`` or ``/stream``."""
    plan = jobs.plan(body.job_id)
    release(
        plan,
        MissionSettings(end="land"),
        base_dir=settings.dem_folders,
        planned_for=body.scenario,
    )
    state, key = flights.start(
        body.job_id,
        plan,
        _vehicles(body.vehicles),
        body.settings,
        Timeouts(heartbeat_s=body.heartbeat_timeout_s),
    )
    return FlightStarted(flight=state, control_key=key)


@router.get("/flights", responses=_ERRORS)
def list_flights(flights: FlightsDep) -> list[FlightState]:
    return flights.all()


@router.get("/flights/{flight_id}", responses=_ERRORS)
def get_flight(flight_id: str, flights: FlightsDep) -> FlightState:
    return flights.get(flight_id)


@router.get("/flights/{flight_id}/live", responses=_ERRORS)
def live(flight_id: str, flights: FlightsDep) -> FlightLive:
    """Each UAV now against the timed plan, the pairs too close, the alarms."""
    return flights.live(flight_id)


@router.get("/flights/{flight_id}/stream", responses=_ERRORS)
async def stream(flight_id: str, request: Request, flights: FlightsDep) -> EventSourceResponse:
    """Server-sent events: ``live`` (the live state) twice a second while the flight is in
    progress, then ``ended`` with its final state; a client that reconnects starts again."""
    await to_thread.run_sync(flights.get, flight_id)

    async def events() -> AsyncIterator[dict[str, str]]:
        while not await request.is_disconnected():
            now = await to_thread.run_sync(flights.live, flight_id)
            yield {"event": "live", "data": now.model_dump_json()}
            if now.status not in ("starting", "flying"):
                state = await to_thread.run_sync(flights.get, flight_id)
                yield {"event": "ended", "data": state.model_dump_json()}
                return
            await asyncio.sleep(0.5)

    return EventSourceResponse(events())


class CommandRequest(BaseModel):
    action: Literal["hold", "rtl", "land"]
    uavs: list[str] | None = Field(
        None, max_length=LIMITS["uavs"], description="Default: every vehicle."
    )


@router.post("/flights/{flight_id}/command", responses=_ERRORS)
def command(
    flight_id: str, body: CommandRequest, flights: FlightsDep, key: KeyHeader = None
) -> dict[str, str]:
    """Hold (ArduCopter BRAKE), RTL or Land, for all or the named UAVs: each vehicle's
    COMMAND_ACK ('ACCEPTED', 'DENIED' … or 'no answer'). 409 without this flight's control
    key."""
    return flights.command(flight_id, key, body.action, body.uavs)


class TakeControl(BaseModel):
    confirm: bool = Field(description="The operator confirmed taking over from the other one.")


@router.post("/flights/{flight_id}/control", responses=_ERRORS)
def take_control(flight_id: str, body: TakeControl, flights: FlightsDep) -> dict[str, str]:
    """Take control of the flight from the operator who has it (recorded as an event)."""
    if not body.confirm:
        raise ApiError(422, "confirm: taking control needs the operator's confirmation")
    return {"control_key": flights.take_control(flight_id)}


@router.post("/flights/{flight_id}/end", status_code=204, responses=_ERRORS)
def end(flight_id: str, flights: FlightsDep, key: KeyHeader = None) -> Response:
    """Stop following the flight (the vehicles go on with what they were told)."""
    flights.end(flight_id, key)
    return Response(status_code=204)


@router.get("/flights/{flight_id}/report", responses=_ERRORS)
def report(flight_id: str, flights: FlightsDep, jobs: JobsDep) -> FlightReport:
    """The flight report: tracking error, speeds, arrivals and their spread, the start skew,
    the smallest flown separation and clearances (live while it flies, from its logs after)."""
    state = flights.get(flight_id)
    return flights.report(flight_id, jobs.plan(state.job_id))


@router.get("/flights/{flight_id}/report.png", responses=_ERRORS)
def report_picture(flight_id: str, flights: FlightsDep, jobs: JobsDep) -> Response:
    """The report as a picture (flown tracks, tracking error, speeds, arrival spread)."""
    state = flights.get(flight_id)
    plan = jobs.plan(state.job_id)
    data = flights.report(flight_id, plan)
    with tempfile.TemporaryDirectory() as tmp:
        path = plot_flight(plan, data, Path(tmp) / "flight.png")
        return Response(path.read_bytes(), media_type="image/png")


def _vehicles(specs: list[VehicleSpec]) -> list[Vehicle]:
    return [Vehicle(v.uav_id, v.connection, v.system_id) for v in specs]
