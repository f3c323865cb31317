"""The 3-D view (gpso.viz.scene): what it shows, and showing a job's plan or an edited scenario."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Request, WebSocket
from fastapi.responses import FileResponse
from pydantic import BaseModel, ConfigDict, Field, model_validator

from gpso.api.deps import JobsDep
from gpso.api.errors import ApiError, client_terrain, terrain_refused
from gpso.api.schemas import ErrorBody
from gpso.api.viz_relay import VIEWER_PAGE, relay
from gpso.scenario import Scenario
from gpso.terrain import TerrainError
from gpso.viz.scene import Scene3D, VizState

router = APIRouter(prefix="/viz", tags=["3-D view"])
_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody},
    409: {"model": ErrorBody},
    422: {"model": ErrorBody},
    503: {"model": ErrorBody},
}


def _scene(request: Request) -> Scene3D:
    scene: Scene3D | None = request.app.state.scene
    if scene is None:
        raise ApiError(503, "the 3-D view is off on this server (GPSO_VIZ_PORT=-1)")
    return scene


SceneDep = Annotated[Scene3D, Depends(_scene)]


class VizShow(BaseModel):
    """Show a finished job's plan (``job_id``) or a scenario without paths (``scenario``)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"job_id": "3f2a"}]})

    job_id: str | None = Field(None, max_length=64)
    scenario: Scenario | None = None

    @model_validator(mode="after")
    def _one(self) -> VizShow:
        if (self.job_id is None) == (self.scenario is None):
            raise ValueError("give exactly one of job_id and scenario")
        return self


@router.get("", responses=_ERRORS)
def viz_state(scene: SceneDep) -> VizState:
    """The viewer's page, the scene's node names, and obstacles as dragged there."""
    return scene.state()


@router.get("/scene/", response_class=FileResponse, responses={503: {"model": ErrorBody}})
def viz_page(scene: SceneDep) -> FileResponse:
    """The 3-D viewer (viser's browser client), for an iframe of this server's own pages; its
    websocket opens at ``/api/viz/scene`` (the relay)."""
    return FileResponse(
        VIEWER_PAGE,
        media_type="text/html",
        headers={"X-Frame-Options": "SAMEORIGIN", "Cache-Control": "no-store"},
    )


@router.websocket("/scene")
async def viz_socket(websocket: WebSocket) -> None:
    """The viewer's websocket, relayed to the internal viser server (behind the guard)."""
    scene: Scene3D | None = websocket.app.state.scene
    if scene is None:
        await websocket.close(1011, "the 3-D view is off on this server")
        return
    await relay(websocket, scene.internal_url)


@router.post("/show", responses=_ERRORS)
def viz_show(body: VizShow, scene: SceneDep, jobs: JobsDep) -> VizState:
    """Replace the 3-D scene; a plan gets its paths, bodies and the time slider."""
    try:
        if body.job_id is not None:
            plan = jobs.plan(body.job_id)
            scene.show(plan.scenario, plan, body.job_id)
        else:
            assert body.scenario is not None
            client_terrain(body.scenario.terrain)
            scene.show(body.scenario)
    except TerrainError as e:
        raise terrain_refused(e) from None
    return scene.state()
