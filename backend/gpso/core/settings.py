"""The configuration, read from ``GPSO_*`` variables: ``Folders`` (where DEMs, scenarios, the
web client and the data live; the CLI and the planner use it too) and ``Settings`` (the
service's options on top). Nothing else in the package reads ``os.environ`` or builds a folder
from its own location.
"""

from __future__ import annotations

import os
from importlib.resources import files
from pathlib import Path

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

__all__ = ["Folders", "Settings"]

_LOOPBACK = {"127.0.0.1", "localhost", "::1"}
#: The source checkout the package runs from (an installed wheel sets the folders it needs
#: instead, as the Dockerfile does).
_CHECKOUT = Path(__file__).resolve().parents[3]
#: The bundled scenarios and their DEMs: package data (``gpso/scenario/bundled``; the checkout's
#: top-level ``scenarios/`` links to it), found by importlib.resources in a checkout and in a
#: wheel alike.
_BUNDLED = Path(str(files("gpso.scenario") / "bundled"))


class Folders(BaseSettings):
    """Where things are; every field can be set as ``GPSO_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix="GPSO_", extra="ignore")

    data_dir: Path = Field(
        Path("data"), description="The job store, the uploaded DEMs and basemaps."
    )
    dem_dir: Path = Field(
        _CHECKOUT.parent / "shared" / "dem",
        description="Read-only DEMs named by file name (the Christmas Island DEM); default: "
        "../shared/dem beside the checkout.",
    )
    scenario_dir: Path = Field(
        _BUNDLED,
        description="The scenarios served and planned by name, and their DEMs "
        "(default: the bundled ones, package data).",
    )
    frontend_dir: Path = Field(
        _CHECKOUT / "frontend" / "dist", description="The built web client served at /."
    )
    authors_spso_dir: Path = Field(
        _CHECKOUT.parent / "shared" / "reference" / "spso-matlab",
        description="The authors' public SPSO code, run under GNU Octave by `gpso bench` (d); "
        "never copied into the project.",
    )

    @property
    def dem_store(self) -> Path:
        """Uploaded DEMs, stored by content hash."""
        return self.data_dir / "dems"

    @property
    def basemap_store(self) -> Path:
        """Uploaded basemaps (orthophotos, MBTiles), stored by content hash."""
        return self.data_dir / "basemaps"

    @property
    def flight_store(self) -> Path:
        """Each flight's telemetry logs (a .tlog per vehicle) and record, by flight id."""
        return self.data_dir / "flights"

    @property
    def dem_folders(self) -> list[Path]:
        """Where a DEM named by a scenario is looked up, in order: the read-only DEM folder,
        the upload store, the bundled DEMs (``scenario_dir/dem``)."""
        return [self.dem_dir, self.dem_store, self.scenario_dir / "dem"]


class Settings(Folders):
    """``gpso serve`` options; every field can be set as ``GPSO_<NAME>``."""

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    database_url: str | None = Field(
        None, description="Any SQLAlchemy URL; default: a SQLite file in the data dir."
    )
    workers: int = Field(
        default_factory=lambda: os.cpu_count() or 1,
        ge=1,
        le=64,
        description="Worker processes that run plan jobs (default: one per core).",
    )
    dask_scheduler: str | None = Field(
        None, description="Run jobs on this dask.distributed scheduler instead of locally."
    )
    api_token: str | None = Field(
        None, description="Bearer token for every mutating request; required off loopback."
    )
    cors_origins: list[str] = Field(default_factory=list)
    allowed_hosts: list[str] = Field(
        default_factory=list,
        description="Host names the service answers to besides loopback and the bound host "
        "(DNS rebinding protection; binding 0.0.0.0 without any accepts every name).",
    )
    queue_limit: int = Field(100, ge=1, le=100_000, description="Queued jobs before 429.")
    max_job_evaluations: int = Field(
        10_000_000_000,
        ge=1,
        description="A job's work budget in cost evaluations (planner.budget; all trials): about "
        "an hour of field-mode planning on 2 cores. A job estimated beyond it is refused (422).",
    )
    job_timeout_s: float = Field(
        7200.0, gt=0, le=7 * 86400, description="Wall-clock limit of a running job; then it fails."
    )
    max_request_mb: float = Field(200.0, gt=0, description="Largest request body (DEM uploads).")
    seed_demos: bool = Field(True, description="Store the bundled scenarios at first start.")
    viz_port: int = Field(
        0,
        ge=-1,
        le=65535,
        description="Port of the 3-D view's internal viser server (on a private loopback "
        "address; browsers reach it through /api/viz/scene/); 0: any free port; -1: no 3-D view.",
    )

    @model_validator(mode="after")
    def _token_off_loopback(self) -> Settings:
        if self.host not in _LOOPBACK and not self.api_token:
            raise ValueError(
                f"binding to {self.host} exposes the service beyond this machine: set "
                "GPSO_API_TOKEN (every mutating request must then carry it)"
            )
        return self

    @property
    def db_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'gpso.sqlite').resolve()}"
