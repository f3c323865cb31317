"""The FastAPI application: ``create_app(settings)`` builds it, ``gpso serve`` runs it."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from gpso import __version__
from gpso.api.errors import install_error_handlers
from gpso.api.guard import GUARD_RESPONSES, Guard
from gpso.api.routes import (
    basemaps,
    comparisons,
    dems,
    flights,
    jobs,
    meta,
    missions,
    scenarios,
    viz,
)
from gpso.core.settings import Settings
from gpso.jobs.runner import DaskRunner, LocalRunner, Runner
from gpso.jobs.service import Jobs
from gpso.scenario.catalog import bundled_scenarios
from gpso.store import ScenarioRow, Store
from gpso.terrain.validation import load_scenario
from gpso.vehicle.fleet import Uploads
from gpso.vehicle.flights import Flights

__all__ = ["create_app"]


def _seed_demos(store: Store) -> None:
    """The bundled scenarios, under their file names, unless already stored."""
    with store.session() as s:
        for name in bundled_scenarios():
            if s.get(ScenarioRow, name) is not None:
                continue
            try:
                scenario, _ = load_scenario(name)
            except ValueError:  # e.g. the Christmas Island DEM is absent on this machine
                continue
            s.add(ScenarioRow(id=name, name=scenario.name, data=scenario.model_dump(mode="json")))


def create_app(settings: Settings | None = None, *, run_jobs: bool = True) -> FastAPI:
    """The app, its store, its services and its runner (started and stopped with the app).

    ``run_jobs=False``: no runner at all, so submitted jobs stay queued and nothing starts a
    thread or a process; the routes' own behaviour (validation, refusals, stored resources, the
    guard) is then tested in-process in milliseconds (tests/api, the fast tier)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        store = Store(settings.db_url)
        if settings.seed_demos:
            _seed_demos(store)
        jobs = Jobs(
            store,
            dem_folders=settings.dem_folders,
            queue_limit=settings.queue_limit,
            max_evaluations=settings.max_job_evaluations,
        )
        uploads = Uploads(store)
        uploads.recover()
        flying = Flights(store, settings.flight_store, settings.dem_folders)
        flying.recover()
        runner: Runner | None
        if not run_jobs:
            runner = None
        elif settings.dask_scheduler:
            runner = DaskRunner(
                jobs,
                settings.dask_scheduler,
                settings.dem_folders,
                timeout_s=settings.job_timeout_s,
            )
        else:
            runner = LocalRunner(
                jobs, settings.workers, settings.dem_folders, timeout_s=settings.job_timeout_s
            )
        app.state.settings, app.state.store, app.state.runner = settings, store, runner
        app.state.jobs, app.state.uploads, app.state.flights = jobs, uploads, flying
        app.state.scene = None
        if settings.viz_port >= 0:
            from gpso.viz.scene import Scene3D  # viser starts its own server thread

            # Internal, on a private loopback address whatever the API binds: viser has no token
            # of its own, so browsers reach it only through /api/viz/scene (api.viz_relay).
            app.state.scene = Scene3D(port=settings.viz_port, base_dir=settings.dem_folders)
            flying.on_live = app.state.scene.show_flight  # the formation flying, in 3-D too
        if runner is not None:
            runner.start()
        try:
            yield
        finally:
            if runner is not None:
                runner.stop()
            if app.state.scene is not None:
                app.state.scene.close()
            store.dispose()

    app = FastAPI(
        title="gpso-gcs",
        version=__version__,
        description="Cooperative formation path planning (GPSO) and ground control.",
        lifespan=lifespan,
    )
    install_error_handlers(app)
    app.add_middleware(Guard, settings=settings)
    if settings.cors_origins:  # outside the guard: a preflight is answered before it
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["*"],
            allow_headers=["*"],
        )

    routers = (
        meta.router,
        scenarios.router,
        dems.router,
        basemaps.router,
        jobs.router,
        comparisons.router,
        missions.router,
        flights.router,
        viz.router,
    )
    for router in routers:
        app.include_router(router, prefix="/api", responses=GUARD_RESPONSES)
    _serve_frontend(app, settings)
    return app


def _serve_frontend(app: FastAPI, settings: Settings) -> None:
    """The operator's web client at ``/`` (all assets local), or a page saying how to build it."""
    dist = settings.frontend_dir
    if (dist / "index.html").is_file():
        app.mount("/", StaticFiles(directory=dist, html=True), name="frontend")
        return

    @app.get("/", include_in_schema=False)
    def not_built() -> HTMLResponse:
        return HTMLResponse(
            "<!doctype html><title>gpso-gcs</title><h1>gpso-gcs</h1><p>The web client is not "
            f"built in <code>{dist}</code>: run <code>make frontend</code> (or <code>make "
            "run</code>, which builds it). The REST API is at <a href='/docs'>/docs</a>.</p>",
            status_code=503,
        )
