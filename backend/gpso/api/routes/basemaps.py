"""Basemap uploads (orthophoto GeoTIFF or MBTiles), their metadata, and the picture of one over
the editor's map window."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Query, Response, UploadFile
from sqlalchemy import select

from gpso.api.deps import SettingsDep, StoreDep, found, received
from gpso.api.errors import (
    RESOURCE_ERRORS,
    RESOURCE_PNG,
    ApiError,
    client_terrain,
    refused,
    terrain_refused,
)
from gpso.api.schemas import PlacedWindow
from gpso.core.errors import Refused
from gpso.scenario import GeoTiffTerrain
from gpso.scenario.problems import Problem
from gpso.store import BasemapRow
from gpso.terrain import TerrainError
from gpso.terrain.basemap_store import BasemapInfo, ingest, window_png
from gpso.terrain.frame import local_frame

router = APIRouter(prefix="/basemaps", tags=["basemaps"])


def _info(store: StoreDep, basemap_id: str) -> BasemapInfo:
    with store.session() as s:
        return BasemapInfo.model_validate(found(s, BasemapRow, basemap_id, "basemap").data)


@router.post("", status_code=201, responses=RESOURCE_ERRORS)
async def upload(
    store: StoreDep, settings: SettingsDep, file: Annotated[UploadFile, File()]
) -> BasemapInfo:
    """Upload an orthophoto GeoTIFF or an MBTiles package (multipart field ``file``); 422 says
    why a file is refused."""
    part = await received(file, settings.basemap_store, settings.max_request_mb, "basemap")
    try:
        info = ingest(part, settings.basemap_store, file.filename or "basemap")
    except Refused as e:
        raise refused(e, "the basemap is refused") from None
    with store.session() as s:
        if s.get(BasemapRow, info.id) is None:
            s.add(BasemapRow(id=info.id, data=info.model_dump(mode="json")))
    return info


@router.get("")
def list_basemaps(store: StoreDep) -> list[BasemapInfo]:
    with store.session() as s:
        rows = s.scalars(select(BasemapRow).order_by(BasemapRow.created_at)).all()
        return [BasemapInfo.model_validate(r.data) for r in rows]


@router.get("/{basemap_id}", responses=RESOURCE_ERRORS)
def get_basemap(store: StoreDep, basemap_id: str) -> BasemapInfo:
    return _info(store, basemap_id)


@router.post("/{basemap_id}/window.png", responses=RESOURCE_PNG)
def basemap_window(
    store: StoreDep,
    settings: SettingsDep,
    basemap_id: str,
    body: PlacedWindow,
    size: Annotated[int, Query(ge=16, le=2048, description="Longer side, pixels")] = 1024,
) -> Response:
    """The basemap warped into exactly the map window, north up, placed by the same local
    frame as the exports and uploads (transparent where it has no imagery)."""
    info = _info(store, basemap_id)
    client_terrain(body.terrain)
    if isinstance(body.terrain, GeoTiffTerrain) and body.terrain.units == "pixels":
        raise ApiError(
            422,
            "the basemap cannot be shown",
            [
                Problem(
                    "terrain.units",
                    "a map in DEM pixels has no place on Earth to put imagery: use units 'crs'",
                )
            ],
        )
    try:
        frame = local_frame(body, settings.dem_folders)
        png = window_png(settings.basemap_store / info.file_name, frame, body.window, size)
    except TerrainError as e:
        raise terrain_refused(e) from None
    except Refused as e:
        raise refused(e, "the basemap cannot be shown") from None
    return Response(png, media_type="image/png")
