"""Missions of a finished job: files for ground stations, and the upload to the fleet."""

from __future__ import annotations

import json
import re
import threading
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Query, Request, Response
from pydantic import BaseModel, Field, field_validator

from gpso.api.deps import SettingsDep, StoreDep, require_token
from gpso.api.errors import ApiError
from gpso.api.routes.jobs import _job
from gpso.api.routes.scenarios import dem_folders
from gpso.api.schemas import ErrorBody
from gpso.catalog import Problem
from gpso.jobs.store import new_id
from gpso.mavlink import Vehicle, preflight, upload_all
from gpso.mission import (
    Mission,
    MissionSettings,
    build_missions,
    release_check,
    to_qgc_plan,
    to_wpl,
    zip_missions,
)
from gpso.safety.profile import Profile, altitude_profiles
from gpso.scenario import Plan
from gpso.terrain import load_height_grid

router = APIRouter(tags=["missions"])
_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody}, 409: {"model": ErrorBody}, 422: {"model": ErrorBody}
}  # fmt: skip
#: Connection strings the fleet upload accepts: network endpoints, or a serial device.
_CONNECTION = re.compile(
    r"^(udpin|udpout|udp|tcp):[A-Za-z0-9.\-]+:\d{1,5}$|^/dev/tty[A-Za-z0-9]+(:\d+)?$"
)


def finished_plan(store: StoreDep, job_id: str) -> Plan:
    """The plan of a finished job, or a 404 / 409 saying why there is none."""
    job = _job(store, job_id)
    if job.status != "done" or job.plan is None:
        raise ApiError(409, f"job {job_id} is {job.status}: no plan to fly")
    return Plan.model_validate_json(job.plan)


def released(
    plan: Plan, missions: list[Mission], settings: SettingsDep, accept_risk: bool
) -> list[str]:
    """The release rule (gpso.mission.release_check): a 409 naming every failing constraint and
    where it fails, unless the client accepts the risk; then the reasons come back as
    warnings."""
    refusals = release_check(plan, missions, base_dir=dem_folders(settings))
    if refusals and not accept_risk:
        raise ApiError(
            409,
            "refused: the plan is not certified field-safe: "
            + "; ".join(r.message for r in refusals)
            + " (accept_risk overrides)",
            [Problem(f"certificate.{r.what}", r.message) for r in refusals],
        )
    return [f"risk accepted: {r.message}" for r in refusals]


@router.get("/jobs/{job_id}/mission", responses=_ERRORS)
def mission_files(
    job_id: str,
    store: StoreDep,
    settings: SettingsDep,
    fmt: Annotated[Literal["plan", "wpl", "zip", "json"], Query(alias="format")] = "zip",
    uav: Annotated[str | None, Query(max_length=32)] = None,
    autopilot: Literal["ardupilot", "px4"] = "ardupilot",
    altitude_frame: Literal["relative", "terrain", "amsl"] = "relative",
    accept_risk: bool = False,
) -> Response:
    """The job's missions: a QGroundControl .plan or QGC WPL 110 file for one UAV (``uav``),
    a zip of every drone's files, or the mission items as JSON. Only for a plan certified
    field-safe (409 naming the failing constraints otherwise), unless ``accept_risk``."""
    ms = MissionSettings(autopilot=autopilot, altitude_frame=altitude_frame)
    plan = finished_plan(store, job_id)
    missions = build_missions(plan, ms, base_dir=dem_folders(settings))
    released(plan, missions, settings, accept_risk)
    if fmt == "zip":
        disposition = f'attachment; filename="{job_id}.zip"'
        return Response(zip_missions(missions, ms), media_type="application/zip",
                        headers={"Content-Disposition": disposition})  # fmt: skip
    if fmt == "json":
        return Response(json.dumps([m.model_dump() for m in missions]),
                        media_type="application/json")  # fmt: skip
    chosen = [m for m in missions if m.uav_id == uav]
    if not chosen:
        raise ApiError(422, f"give uav= one of {[m.uav_id for m in missions]} for format {fmt}")
    if fmt == "plan":
        return Response(json.dumps(to_qgc_plan(chosen[0], ms), indent=2),
                        media_type="application/json")  # fmt: skip
    return Response(to_wpl(chosen[0]), media_type="text/plain")


@router.get("/jobs/{job_id}/profile", responses=_ERRORS)
def altitude_profile(job_id: str, store: StoreDep, settings: SettingsDep) -> list[Profile]:
    """Terrain, path and band along each UAV's path (m AMSL), sampled at most half a DEM cell
    apart: the picture of the terrain clearance."""
    plan = finished_plan(store, job_id)
    return altitude_profiles(plan, load_height_grid(plan.scenario, dem_folders(settings)))


class VehicleSpec(BaseModel):
    uav_id: str = Field(max_length=32)
    connection: str = Field(max_length=128, examples=["udpout:127.0.0.1:14551"])
    system_id: int = Field(ge=1, le=255)

    @field_validator("connection")
    @classmethod
    def _known_kind(cls, v: str) -> str:
        if not _CONNECTION.match(v):
            raise ValueError("expected udpin:/udpout:/tcp:HOST:PORT or /dev/ttyXXX[:BAUD]")
        return v


class FleetUpload(BaseModel):
    vehicles: list[VehicleSpec] = Field(min_length=1, max_length=32)
    autopilot: Literal["ardupilot", "px4"] = "ardupilot"
    altitude_frame: Literal["relative", "terrain", "amsl"] = "relative"
    heartbeat_timeout_s: float = Field(5.0, gt=0, le=60)
    accept_risk: bool = Field(
        False,
        description="Upload although the plan is not certified field-safe (the operator's "
        "explicit override; the reasons come back as warnings).",
    )


class DroneProgress(BaseModel):
    uav_id: str
    sent: int = 0
    total: int = 0
    status: Literal["pending", "uploading", "verified", "failed", "unknown"] = "pending"
    message: str = ""
    warnings: list[str] = Field(default_factory=list)


class UploadState(BaseModel):
    id: str
    job_id: str
    done: bool
    drones: list[DroneProgress]
    warnings: list[str] = Field(
        default_factory=list, description="What the operator accepted with accept_risk."
    )


@router.post("/jobs/{job_id}/fleet-upload", status_code=202, responses=_ERRORS,
             dependencies=[Depends(require_token)])  # fmt: skip
def fleet_upload(
    job_id: str, body: FleetUpload, request: Request, store: StoreDep, settings: SettingsDep
) -> UploadState:
    """Upload every drone's mission at once; follow it at ``GET /api/uploads/{id}``."""
    from gpso.mavlink import Timeouts

    plan = finished_plan(store, job_id)
    vehicles = [Vehicle(v.uav_id, v.connection, v.system_id) for v in body.vehicles]
    if problems := preflight(plan, vehicles):
        raise ApiError(422, "refused: " + "; ".join(problems))
    ms = MissionSettings(autopilot=body.autopilot, altitude_frame=body.altitude_frame)
    missions = build_missions(plan, ms, base_dir=dem_folders(settings))
    accepted = released(plan, missions, settings, body.accept_risk)
    state = UploadState(id=new_id(), job_id=job_id, done=False, warnings=accepted, drones=[
        DroneProgress(uav_id=v.uav_id, total=len(next(m for m in missions
                      if m.uav_id == v.uav_id).items)) for v in vehicles])  # fmt: skip
    uploads: dict[str, UploadState] = request.app.state.uploads
    uploads[state.id] = state
    drones = {d.uav_id: d for d in state.drones}

    def progress(uav: str, sent: int, total: int) -> None:
        drones[uav].sent, drones[uav].total, drones[uav].status = sent, total, "uploading"

    def run() -> None:
        results = upload_all(vehicles, missions, progress=progress,
                             timeouts=Timeouts(heartbeat_s=body.heartbeat_timeout_s))  # fmt: skip
        for r in results:
            d = drones[r.uav_id]
            d.status, d.message, d.warnings, d.sent = r.status, r.message, r.warnings, r.sent
        state.done = True

    threading.Thread(target=run, name=f"upload-{state.id}", daemon=True).start()
    return state


@router.get("/uploads/{upload_id}", responses=_ERRORS)
def upload_state(upload_id: str, request: Request) -> UploadState:
    """Per-drone progress (items sent / total) and result: verified, failed, or unknown."""
    state = request.app.state.uploads.get(upload_id)
    if state is None:
        raise ApiError(404, f"no upload {upload_id!r} (uploads are kept until the server stops)")
    return state
