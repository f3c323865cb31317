"""Scenarios: create, list, get, replace, delete; the JSON Schema; validation without storing."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from fastapi import APIRouter, Body, Response
from pydantic import BaseModel, Field
from pyproj import CRS
from sqlalchemy import select

from gpso.api.deps import SettingsDep, StoreDep, found
from gpso.api.errors import ApiError, client_terrain, terrain_refused
from gpso.api.schemas import (
    ErrorBody,
    FieldProblem,
    ReliefRequest,
    ScenarioPublic,
    ScenarioSummary,
    TerrainRequest,
    ValidationReport,
    WhereRequest,
)
from gpso.core.settings import Settings
from gpso.scenario import GeoTiffTerrain, Scenario
from gpso.scenario.problems import Problem
from gpso.store import ScenarioRow, now
from gpso.terrain import TerrainError, load_height_grid, open_dems
from gpso.terrain.datum import describe as describe_heights
from gpso.terrain.fingerprint import current_fingerprint
from gpso.terrain.frame import local_frame
from gpso.terrain.placement import place_dem
from gpso.terrain.relief import relief_png, window_heights
from gpso.terrain.validation import require_valid, validate_scenario

router = APIRouter(prefix="/scenarios", tags=["scenarios"])
_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody},
    422: {"model": ErrorBody},
}
ScenarioBody = Body(
    description="A Scenario (see GET /api/scenarios/schema).",
    examples=[
        {
            "name": "my-flight",
            "uavs": [
                {"id": "uav", "role": "leader", "start": [10, 10, 20], "target": [90, 90, 20]}
            ],
        }
    ],
)


def checked(data: Scenario, settings: Settings) -> Scenario:
    """The scenario with its DEM checked, or a 422 naming every problem (field path and
    reason)."""
    return require_valid(data.model_dump(mode="json"), settings.dem_folders, trusted=False)


def _public(row: ScenarioRow) -> ScenarioPublic:
    return ScenarioPublic(
        id=row.id,
        scenario=Scenario.model_validate(row.data),
        created_at=row.created_at,
        updated_at=row.updated_at,
    )


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9-]+", "-", name.lower()).strip("-")[:48] or "scenario"


@router.get("")
def list_scenarios(store: StoreDep) -> list[ScenarioSummary]:
    with store.session() as s:
        rows = s.scalars(select(ScenarioRow).order_by(ScenarioRow.id)).all()
        return [
            ScenarioSummary(
                id=r.id,
                name=r.data.get("name", r.id),
                description=r.data.get("description", ""),
                uavs=len(r.data.get("uavs", [])),
                updated_at=r.updated_at,
            )
            for r in rows
        ]


@router.get("/schema")
def scenario_schema() -> dict[str, Any]:
    """The Scenario model's JSON Schema (the editor builds its forms from it)."""
    return Scenario.model_json_schema()


@router.post("/validate")
def validate(settings: SettingsDep, data: dict[str, Any] = ScenarioBody) -> ValidationReport:
    """All problems of a scenario, without storing it; a valid one's fingerprint."""
    scenario, problems = validate_scenario(data, settings.dem_folders, trusted=False)
    return ValidationReport(
        valid=not problems,
        problems=[FieldProblem(loc=p.loc, message=p.message) for p in problems],
        fingerprint=None
        if scenario is None
        else current_fingerprint(scenario, settings.dem_folders),
    )


@router.post("/terrain.png", responses={**_ERRORS, 200: {"content": {"image/png": {}}}})
def terrain_png(body: ReliefRequest, settings: SettingsDep) -> Response:
    """The terrain over exactly the map window, north up (the editor's backdrop): tinted by
    height under a hillshade, with contour lines every ``contour_m`` metres if asked; the
    heights it spans in the ``X-Heights-M`` header ("lowest,highest", for the legend);
    uniformly grey for flat terrain."""
    client_terrain(body.terrain)
    try:
        heights = window_heights(body, settings.dem_folders, max_cells=800)
    except TerrainError as e:
        raise terrain_refused(e) from None
    dx, dy = heights.spacing
    try:
        png = relief_png(heights.z, dx, dy, body.contour_m)
    except ValueError as e:
        raise ApiError(422, str(e), [Problem("contour_m", str(e))]) from None
    span = f"{float(heights.z.min()):.1f},{float(heights.z.max()):.1f}"
    return Response(png, media_type="image/png", headers={"X-Heights-M": span})


class Placement(BaseModel):
    """How a DEM scenario's local frame sits on Earth, in the operator's words."""

    frame: str = Field(description="The CRS kept as it is, or warped into metres, and why.")
    heights: str = Field(description="The DEM's vertical datum and how heights become AMSL.")


@router.post("/placement", responses=_ERRORS)
def placement(body: TerrainRequest, settings: SettingsDep) -> Placement:
    """For a DEM in CRS units: whether the planner works in its CRS (its scale within 1e-3
    of 1 over the window) or in the DEM warped into the tangent plane at the origin, and what
    its heights are measured from (gpso.terrain.placement, gpso.terrain.datum)."""
    client_terrain(body.terrain)
    terrain = body.terrain
    if not isinstance(terrain, GeoTiffTerrain) or terrain.units != "crs":
        raise ApiError(
            422,
            "no placement to describe",
            [Problem("terrain", "only a DEM in CRS units has a place on Earth to describe")],
        )
    try:
        with open_dems(terrain, settings.dem_folders) as opened:
            crs = CRS.from_user_input(opened[0][1].crs)
        placed = place_dem(crs, terrain.origin, body.window)
    except TerrainError as e:
        raise terrain_refused(e) from None
    except ValueError as e:
        raise terrain_refused(TerrainError(("terrain", "origin"), str(e))) from None
    return Placement(frame=placed.describe(), heights=describe_heights(crs))


class Where(BaseModel):
    """One local point on Earth: latitude and longitude (WGS84, as the missions are written;
    None for a map in DEM pixels) and the ground's height above sea level there."""

    x_m: float
    y_m: float
    lat_deg: float | None
    lon_deg: float | None
    ground_m: float


@router.post("/where", responses=_ERRORS)
def where(body: WhereRequest, settings: SettingsDep) -> list[Where]:
    """Where the editor's cursor is: lat/lon by the same frame the exports and uploads use
    (gpso.terrain.frame.local_frame), and the ground height from the same terrain the planner
    reads."""
    client_terrain(body.terrain)
    xs = np.array([p[0] for p in body.points])
    ys = np.array([p[1] for p in body.points])
    try:
        ground = load_height_grid(body, settings.dem_folders).sample(xs, ys)
        pixels = isinstance(body.terrain, GeoTiffTerrain) and body.terrain.units == "pixels"
        frame = None if pixels else local_frame(body, settings.dem_folders)
    except TerrainError as e:
        raise terrain_refused(e) from None
    lat, lon = frame.geodetic(xs, ys) if frame is not None else (None, None)
    return [
        Where(
            x_m=float(x),
            y_m=float(y),
            ground_m=float(g),
            lat_deg=None if lat is None else float(lat[i]),
            lon_deg=None if lon is None else float(lon[i]),
        )
        for i, (x, y, g) in enumerate(zip(xs, ys, ground, strict=True))
    ]


@router.post("", status_code=201, responses=_ERRORS)
def create_scenario(
    store: StoreDep, settings: SettingsDep, data: Scenario = ScenarioBody
) -> ScenarioPublic:
    scenario = checked(data, settings)
    with store.session() as s:
        base, n = _slug(scenario.name), 1
        sid = base
        while s.get(ScenarioRow, sid) is not None:
            n += 1
            sid = f"{base}-{n}"
        row = ScenarioRow(id=sid, name=scenario.name, data=scenario.model_dump(mode="json"))
        s.add(row)
        s.flush()
        return _public(row)


@router.get("/{scenario_id}", responses=_ERRORS)
def get_scenario(store: StoreDep, scenario_id: str) -> ScenarioPublic:
    with store.session() as s:
        return _public(found(s, ScenarioRow, scenario_id, "scenario"))


@router.put("/{scenario_id}", responses=_ERRORS)
def replace_scenario(
    store: StoreDep, settings: SettingsDep, scenario_id: str, data: Scenario = ScenarioBody
) -> ScenarioPublic:
    scenario = checked(data, settings)  # validated before anything stored is touched
    with store.session() as s:
        row = found(s, ScenarioRow, scenario_id, "scenario")
        row.data, row.name, row.updated_at = scenario.model_dump(mode="json"), scenario.name, now()
        s.flush()
        return _public(row)


@router.delete("/{scenario_id}", status_code=204, responses=_ERRORS)
def delete_scenario(store: StoreDep, scenario_id: str) -> Response:
    with store.session() as s:
        s.delete(found(s, ScenarioRow, scenario_id, "scenario"))
    return Response(status_code=204)
