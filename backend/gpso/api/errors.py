"""Error answers: every 4xx is JSON with a message and, for validation, the field paths.

No traceback ever reaches a client: an unexpected error is logged and answered with a 500 whose
body says only that (and the test suite's fuzzing asserts it never happens).
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from gpso.api.schemas import ErrorBody, FieldProblem
from gpso.core.errors import Conflict, NotFound, QueueFull, Refused, ServiceError
from gpso.scenario import FlatTerrain, GeoTiffTerrain
from gpso.scenario.problems import Problem, ScenarioError, client_dem_problem, format_loc
from gpso.scenario.wording import in_words
from gpso.terrain import TerrainError
from gpso.vehicle.release import ArmedVehicles, FleetMismatch, NotCertified, OutOfDate

__all__ = [
    "RESOURCE_ERRORS",
    "RESOURCE_PNG",
    "ApiError",
    "client_terrain",
    "install_error_handlers",
    "problems_response",
    "refused",
    "terrain_refused",
]

log = logging.getLogger("gpso.api")


class ApiError(Exception):
    """A 4xx with a message and optional field problems."""

    def __init__(self, status: int, message: str, problems: list[Problem] | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.message = message
        self.problems = problems or []


#: The answers a stored resource's routes (DEMs, basemaps) document besides their own.
RESOURCE_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody},
    413: {"model": ErrorBody},
    422: {"model": ErrorBody},
}
#: The same for a route that answers a PNG.
RESOURCE_PNG: dict[int | str, dict[str, Any]] = {
    **RESOURCE_ERRORS,
    200: {"content": {"image/png": {}}},
}


def refused(e: Refused, message: str) -> ApiError:
    """A 422 with ``message``, naming the field the resource refused and why."""
    return ApiError(422, message, [Problem(e.loc, str(e))])


def terrain_refused(e: TerrainError) -> ApiError:
    """A 422 for a terrain that cannot be read or does not cover the window, naming the field."""
    return ApiError(422, "the terrain cannot be shown", [Problem(format_loc(e.loc), e.message)])


def client_terrain(terrain: FlatTerrain | GeoTiffTerrain) -> None:
    """A 422 on ``terrain.path`` unless a client's terrain names its DEM by a plain file name
    (catalog.client_dem_problem), before any file is touched."""
    if refused := client_dem_problem(terrain):
        raise ApiError(422, "the terrain cannot be shown", [refused])


def _body(message: str, problems: list[Problem]) -> dict[str, object]:
    return ErrorBody(
        message=message, errors=[FieldProblem(loc=p.loc, message=p.message) for p in problems]
    ).model_dump()


def problems_response(
    status: int, message: str, problems: list[Problem], headers: dict[str, str] | None = None
) -> JSONResponse:
    return JSONResponse(_body(message, problems), status_code=status, headers=headers)


#: The HTTP status of each refusal of the services.
_SERVICE_STATUS: dict[type[ServiceError], int] = {NotFound: 404, Conflict: 409, QueueFull: 429}


def _strip_body(loc: tuple[object, ...]) -> tuple[object, ...]:
    return loc[1:] if loc and loc[0] in ("body", "query", "path") else loc


def install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(ApiError)
    async def _api_error(_: Request, exc: ApiError) -> JSONResponse:
        return problems_response(exc.status, exc.message, exc.problems)

    @app.exception_handler(ServiceError)
    async def _refused(_: Request, exc: ServiceError) -> JSONResponse:
        headers = {"Retry-After": str(exc.retry_after_s)} if isinstance(exc, QueueFull) else None
        return problems_response(_SERVICE_STATUS[type(exc)], exc.message, [], headers)

    @app.exception_handler(ScenarioError)
    async def _invalid_scenario(_: Request, exc: ScenarioError) -> JSONResponse:
        return problems_response(422, "the scenario is invalid", exc.problems)

    @app.exception_handler(FleetMismatch)
    async def _fleet_mismatch(_: Request, exc: FleetMismatch) -> JSONResponse:
        return problems_response(422, "refused: " + "; ".join(exc.problems), [])

    @app.exception_handler(ArmedVehicles)
    async def _armed(_: Request, exc: ArmedVehicles) -> JSONResponse:
        problems = [Problem(f"vehicles.{uav}", "armed") for uav in exc.uavs]
        return problems_response(409, f"refused: {exc} (armed_override 2)", problems)

    @app.exception_handler(NotCertified)
    async def _not_certified(_: Request, exc: NotCertified) -> JSONResponse:
        """The release rule's 409: every failing constraint and where it fails; a client that
        accepts the risk gets the reasons back as warnings instead."""
        message = (
            "refused: the plan is not certified field-safe: "
            + str(exc)
            + " (accept_risk overrides)"
        )
        problems = [Problem(f"certificate.{r.what}", r.message) for r in exc.refusals]
        return problems_response(409, message, problems)

    @app.exception_handler(OutOfDate)
    async def _out_of_date(_: Request, exc: OutOfDate) -> JSONResponse:
        """The plan is for an earlier scenario or terrain: each difference named; a client that
        overrides (accept_outdated) gets them back as warnings."""
        problems = [Problem("scenario", d) for d in exc.differences]
        return problems_response(409, f"refused: {exc} (accept_outdated overrides)", problems)

    @app.exception_handler(RequestValidationError)
    async def _invalid(_: Request, exc: RequestValidationError) -> JSONResponse:
        problems = []
        for e in exc.errors():
            err = {**e, "loc": _strip_body(tuple(e["loc"]))}
            problems.append(Problem(format_loc(err["loc"]), in_words(err, exc.body)))  # type: ignore[arg-type]
        return problems_response(422, "the request is invalid", problems)

    @app.exception_handler(StarletteHTTPException)
    async def _http(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        return problems_response(exc.status_code, str(exc.detail), [])

    @app.exception_handler(Exception)
    async def _unexpected(_: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error", exc_info=exc)
        return problems_response(500, "internal error (logged on the server)", [])
