"""Missions of a finished job: files for ground stations, and the upload to the fleet."""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Response
from pydantic import BaseModel, Field, ValidationError, field_validator

from gpso.api.deps import JobsDep, SettingsDep, UploadsDep
from gpso.api.errors import ApiError, terrain_refused
from gpso.api.schemas import ErrorBody
from gpso.core.types import AltitudeFrame, Autopilot
from gpso.safety.profile import Profile, altitude_profiles
from gpso.scenario import LIMITS, Scenario
from gpso.scenario.problems import Problem
from gpso.scenario.wording import in_words
from gpso.terrain import TerrainError, load_height_grid
from gpso.vehicle.files import to_qgc_plan, to_wpl, zip_missions
from gpso.vehicle.fleet import FleetUpload, UploadState
from gpso.vehicle.layout import MissionSettings
from gpso.vehicle.link import CONNECTION_PATTERN, Vehicle, connection_problem
from gpso.vehicle.mission_protocol import Timeouts, clear_mission
from gpso.vehicle.probe import VehicleState, probe_all
from gpso.vehicle.release import Fleet, release, still_current, terrain_asks

router = APIRouter(tags=["missions"])
_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody},
    409: {"model": ErrorBody},
    422: {"model": ErrorBody},
}


@router.get("/jobs/{job_id}/mission", responses=_ERRORS)
def mission_files(
    job_id: str,
    jobs: JobsDep,
    settings: SettingsDep,
    fmt: Annotated[Literal["plan", "wpl", "zip", "json"], Query(alias="format")] = "zip",
    uav: Annotated[str | None, Query(max_length=32)] = None,
    autopilot: Autopilot = "ardupilot",
    altitude_frame: AltitudeFrame = "relative",
    accept_risk: bool = False,
    accept_outdated: bool = False,
) -> Response:
    """The job's missions: a QGroundControl .plan or QGC WPL 110 file for one UAV (``uav``),
    a zip of every drone's files, or the mission items as JSON. Only for a plan certified
    field-safe (409 naming the failing constraints otherwise), unless ``accept_risk``; and
    only while its terrain reads as when it was planned (409), unless ``accept_outdated``."""
    ms = _settings(autopilot=autopilot, altitude_frame=altitude_frame)
    plan = jobs.plan(job_id)
    missions = release(
        plan,
        ms,
        accept_risk=accept_risk,
        base_dir=settings.dem_folders,
        accept_outdated=accept_outdated,
    ).missions
    if fmt == "zip":
        disposition = f'attachment; filename="{job_id}.zip"'
        return Response(
            zip_missions(missions, ms),
            media_type="application/zip",
            headers={"Content-Disposition": disposition},
        )
    if fmt == "json":
        return Response(
            json.dumps([m.model_dump() for m in missions]), media_type="application/json"
        )
    chosen = [m for m in missions if m.uav_id == uav]
    if not chosen:
        raise ApiError(422, f"give uav= one of {[m.uav_id for m in missions]} for format {fmt}")
    if fmt == "plan":
        return Response(
            json.dumps(to_qgc_plan(chosen[0], ms), indent=2), media_type="application/json"
        )
    return Response(to_wpl(chosen[0]), media_type="text/plain")


def _settings(**fields: Any) -> MissionSettings:
    """MissionSettings, or a 422 naming what does not go together (PX4 and the terrain frame)."""
    try:
        return MissionSettings(**fields)
    except ValidationError as e:
        problems = [
            Problem(".".join(str(p) for p in err["loc"]) or "altitude_frame", in_words(err))
            for err in e.errors()
        ]
        raise ApiError(422, problems[0].message, problems) from None


@router.get("/jobs/{job_id}/profile", responses=_ERRORS)
def altitude_profile(job_id: str, jobs: JobsDep, settings: SettingsDep) -> list[Profile]:
    """Terrain, path and band along each UAV's path (m AMSL), sampled at most half a DEM cell
    apart: the picture of the terrain clearance."""
    plan = jobs.plan(job_id)
    return altitude_profiles(plan, load_height_grid(plan.scenario, settings.dem_folders))


class VehicleSpec(BaseModel):
    uav_id: str = Field(max_length=32)
    connection: str = Field(
        max_length=128,
        examples=["udpout:127.0.0.1:14551"],
        description="A network endpoint (port 1..65535) or a serial device (baud rate one of "
        "gpso.vehicle.link.BAUDS); the web client checks the pattern as it is typed.",
        json_schema_extra={"pattern": CONNECTION_PATTERN},
    )
    system_id: int = Field(ge=1, le=255)

    @field_validator("connection")
    @classmethod
    def _known_kind(cls, v: str) -> str:
        if problem := connection_problem(v):
            raise ValueError(problem)
        return v


class FleetUploadRequest(BaseModel):
    vehicles: list[VehicleSpec] = Field(min_length=1, max_length=LIMITS["uavs"])
    autopilot: Autopilot | None = Field(
        None,
        description="The mission layout; default: each vehicle's heartbeat decides. Given, it "
        "must agree with the heartbeat (or name the layout of a vehicle that is neither).",
    )
    altitude_frame: AltitudeFrame = "relative"
    heartbeat_timeout_s: float = Field(5.0, gt=0, le=60)
    accept_risk: bool = Field(
        False,
        description="Upload although the plan is not certified field-safe (the operator's "
        "explicit override; the reasons come back as warnings).",
    )
    armed_override: int = Field(
        0,
        ge=0,
        le=2,
        description="Upload to armed (possibly flying) vehicles: 2 when the operator confirmed "
        "it twice; anything less is refused with 409.",
    )
    scenario: Scenario | None = Field(
        None,
        description="The scenario the upload is made for (the web client's working "
        "scenario): if the plan's differs in anything the flight depends on, 409 naming each "
        "difference (gpso.terrain.fingerprint).",
    )
    incomplete_ok: bool = Field(
        False,
        description="Upload to the given vehicles only although the plan has UAVs without one "
        "(the operator confirmed it naming them; each comes back as a warning: the formation "
        "is incomplete — do not launch). Also how one drone is retried.",
    )
    accept_outdated: bool = Field(
        False,
        description="Upload although the plan is for an earlier scenario or terrain (the "
        "operator's explicit override; the differences come back as warnings).",
    )


@router.post("/jobs/{job_id}/fleet-upload", status_code=202, responses=_ERRORS)
def fleet_upload(
    job_id: str, body: FleetUploadRequest, jobs: JobsDep, uploads: UploadsDep, settings: SettingsDep
) -> UploadState:
    """Look at every vehicle (autopilot, armed state, flight parameters: a few seconds), lay
    each mission out and check it for its vehicle, and upload them all at once; follow it at
    ``GET /api/uploads/{id}``."""
    plan = jobs.plan(job_id)
    still_current(plan, body.scenario, settings.dem_folders, body.accept_outdated)
    vehicles = [Vehicle(v.uav_id, v.connection, v.system_id) for v in body.vehicles]
    states = probe_all(vehicles, listen_s=max(3.0, min(body.heartbeat_timeout_s, 10.0)))
    fleet = Fleet(vehicles, states, body.autopilot, body.armed_override, body.incomplete_ok)
    ms = MissionSettings(altitude_frame=body.altitude_frame)
    out = release(
        plan,
        ms,
        accept_risk=body.accept_risk,
        fleet=fleet,
        base_dir=settings.dem_folders,
        planned_for=body.scenario,
        accept_outdated=body.accept_outdated,
    )
    upload = FleetUpload(
        job_id,
        vehicles,
        out.missions,
        out.warnings,
        allow_armed=body.armed_override >= 2,
        terrain=out.terrain,
    )
    return uploads.start(upload, Timeouts(heartbeat_s=body.heartbeat_timeout_s))


class ClearRequest(BaseModel):
    vehicle: VehicleSpec
    heartbeat_timeout_s: float = Field(5.0, gt=0, le=60)


class ClearResult(BaseModel):
    uav_id: str
    cleared: bool
    message: str = Field(description="Why the mission was not cleared ('' once it was).")


@router.post("/vehicles/clear-mission", responses=_ERRORS)
def clear_vehicle_mission(body: ClearRequest) -> ClearResult:
    """Clear one vehicle's mission (MISSION_CLEAR_ALL, its MISSION_ACK honoured): the fleet
    panel's "clear mission" on a drone that failed or is not wanted. An armed vehicle is left
    alone."""
    v = body.vehicle
    why = clear_mission(
        Vehicle(v.uav_id, v.connection, v.system_id),
        timeouts=Timeouts(heartbeat_s=body.heartbeat_timeout_s),
    )
    return ClearResult(uav_id=v.uav_id, cleared=not why, message=why)


@router.get("/uploads/{upload_id}", responses=_ERRORS)
def upload_state(upload_id: str, uploads: UploadsDep) -> UploadState:
    """Per-drone progress (items sent / total) and result: verified, failed, unknown, or
    interrupted (the server stopped during the upload)."""
    return uploads.get(upload_id)


class ProbeRequest(BaseModel):
    vehicles: list[VehicleSpec] = Field(min_length=1, max_length=LIMITS["uavs"])
    listen_s: float = Field(3.0, gt=0, le=30, description="How long to listen to each link.")
    job_id: str | None = Field(
        None,
        max_length=64,
        description="With altitude_frame 'terrain': the plan whose terrain an ArduPilot "
        "vehicle is served and checked for (it is ready once it has the terrain of its "
        "mission's waypoints).",
    )
    altitude_frame: AltitudeFrame = "relative"


@router.post("/vehicles/probe", responses=_ERRORS)
def probe_vehicles(body: ProbeRequest, jobs: JobsDep, settings: SettingsDep) -> list[VehicleState]:
    """Which vehicles answer on their links, and whether each is ready for an upload
    (heartbeat from the right system id's autopilot, disarmed, 3-D GPS fix, home set, flight
    parameters read; battery and those parameters shown). For a terrain-frame mission of
    ``job_id``'s plan, an ArduPilot vehicle is served the plan's terrain while it is looked
    at, and is ready once it has the terrain of its waypoints."""
    vehicles = [Vehicle(v.uav_id, v.connection, v.system_id) for v in body.vehicles]
    asks = None
    if body.job_id is not None and body.altitude_frame == "terrain":
        try:
            asks = terrain_asks(jobs.plan(body.job_id), settings.dem_folders)
        except TerrainError as e:
            raise terrain_refused(e) from None
    return probe_all(vehicles, body.listen_s, terrain=asks)
