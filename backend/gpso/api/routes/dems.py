"""DEM uploads (GeoTIFF), their metadata, a hillshade preview and height grids."""

from __future__ import annotations

import math
from typing import Annotated, Any

from fastapi import APIRouter, File, Query, Response, UploadFile
from sqlalchemy import select

from gpso.api.deps import SettingsDep, StoreDep, found, received
from gpso.api.errors import RESOURCE_ERRORS, RESOURCE_PNG, ApiError, refused
from gpso.core.errors import Refused
from gpso.core.settings import Settings
from gpso.scenario.problems import Problem
from gpso.store import DemRow
from gpso.terrain.dem_store import DemInfo, HeightsGrid, heights, ingest, preview_png

router = APIRouter(prefix="/dems", tags=["dems"])


def _info(store: StoreDep, dem_id: str) -> DemInfo:
    with store.session() as s:
        return DemInfo.model_validate(found(s, DemRow, dem_id, "DEM").data)


@router.post("", status_code=201, responses=RESOURCE_ERRORS)
async def upload(
    store: StoreDep, settings: SettingsDep, file: Annotated[UploadFile, File()]
) -> DemInfo:
    """Upload a GeoTIFF DEM (multipart field ``file``); 422 says why a file is refused."""
    part = await received(file, settings.dem_store, settings.max_request_mb, "DEM")
    try:
        info = ingest(part, settings.dem_store, file.filename or "upload.tif")
    except Refused as e:
        raise refused(e, "the DEM is refused") from None
    with store.session() as s:
        if s.get(DemRow, info.id) is None:
            s.add(DemRow(id=info.id, data=info.model_dump(mode="json")))
    return info


@router.get("")
def list_dems(store: StoreDep) -> list[DemInfo]:
    with store.session() as s:
        return [DemInfo.model_validate(r.data) for r in s.scalars(select(DemRow)).all()]


@router.get("/{dem_id}", responses=RESOURCE_ERRORS)
def get_dem(store: StoreDep, dem_id: str) -> DemInfo:
    return _info(store, dem_id)


def _path(settings: Settings, info: DemInfo) -> Any:
    return settings.dem_store / info.file_name


@router.get("/{dem_id}/preview.png", responses=RESOURCE_PNG)
def preview(store: StoreDep, settings: SettingsDep, dem_id: str) -> Response:
    """A hillshade of the DEM."""
    return Response(preview_png(_path(settings, _info(store, dem_id))), media_type="image/png")


@router.get("/{dem_id}/heights", responses=RESOURCE_ERRORS)
def dem_heights(
    store: StoreDep,
    settings: SettingsDep,
    dem_id: str,
    bbox: Annotated[str | None, Query(description="left,bottom,right,top in the DEM CRS")] = None,
    step: Annotated[float, Query(gt=0, le=10_000, description="Sample spacing, metres")] = 25.0,
) -> HeightsGrid:
    """Ground heights on a grid (for the 3-D view and the editor)."""
    info = _info(store, dem_id)
    box = None
    if bbox is not None:
        try:
            parts = tuple(float(v) for v in bbox.split(","))
        except ValueError:
            parts = ()
        if len(parts) != 4 or not all(math.isfinite(v) for v in parts):
            raise ApiError(
                422,
                "the request is invalid",
                [Problem("bbox", "must be four finite numbers: left,bottom,right,top")],
            )
        box = (parts[0], parts[1], parts[2], parts[3])
    try:
        return heights(_path(settings, info), box, step)
    except Refused as e:
        raise refused(e, "the request is invalid") from None
