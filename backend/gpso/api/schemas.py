"""Request and response models of the REST API (pydantic, with examples for the OpenAPI page)."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from gpso.core.types import Algorithm, JobStatus, Preset
from gpso.scenario import LIMITS, GeoOrigin, MapWindow, Scenario, Terrain
from gpso.scenario.models import Coordinate
from gpso.scenario.plan import Fingerprint
from gpso.store import JobRow

__all__ = [
    "ErrorBody",
    "FieldProblem",
    "Health",
    "JobCreate",
    "JobList",
    "JobPublic",
    "ScenarioPublic",
    "ScenarioSummary",
    "ValidationReport",
    "Version",
]


class FieldProblem(BaseModel):
    """One problem with a request: the field's path and the reason."""

    loc: str = Field(examples=["uavs[2].start"])
    message: str = Field(examples=["inside obstacle 'c1' (1.00 m from its centre, ...)"])


class ErrorBody(BaseModel):
    """Every 4xx answer: a message, and for validation errors the problems by field."""

    message: str
    errors: list[FieldProblem] = Field(default_factory=list)


class TerrainRequest(BaseModel):
    """The part of a scenario the editor's backdrop needs (the rest may be mid-edit)."""

    model_config = ConfigDict(extra="forbid")

    terrain: Terrain
    window: MapWindow


class ReliefRequest(TerrainRequest):
    """The editor's terrain backdrop: the terrain under the window, tinted by height, with
    contour lines every ``contour_m`` metres if asked."""

    contour_m: float | None = Field(
        None, gt=0.0, le=1000.0, description="Contour interval in metres (None: no contours)."
    )


class PlacedWindow(TerrainRequest):
    """The map window with what places the local frame on Earth (the DEM's CRS, or the
    geographic origin of a flat map): for lat/lon readouts and basemaps."""

    geo_origin: GeoOrigin = GeoOrigin()


class WhereRequest(PlacedWindow):
    """Local points of the editor's map (the cursor), with what places the frame on Earth."""

    points: list[tuple[Coordinate, Coordinate]] = Field(min_length=1, max_length=64)


class ScenarioSummary(BaseModel):
    id: str = Field(examples=["triangle"])
    name: str = Field(examples=["triangle"])
    description: str = Field(examples=["Section IV.A of the paper: three UAVs ..."])
    uavs: int = Field(examples=[3])
    updated_at: datetime


class ScenarioPublic(BaseModel):
    id: str
    scenario: Scenario
    created_at: datetime
    updated_at: datetime


class ValidationReport(BaseModel):
    valid: bool
    problems: list[FieldProblem]
    fingerprint: Fingerprint | None = Field(
        None,
        description="A valid scenario's fingerprint, as a plan of it would carry: a plan whose "
        "own differs is out of date for this scenario (gpso.terrain.fingerprint).",
    )


class JobCreate(BaseModel):
    """A plan job: a stored scenario (``scenario_id``) or one given inline (``scenario``)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"scenario_id": "triangle", "preset": "quick"}]},
    )

    scenario_id: str | None = Field(None, max_length=64)
    scenario: Scenario | None = Field(None, description="A Scenario, validated on submit.")
    algorithm: Algorithm = "gpso"
    seed: int | None = Field(None, ge=0, lt=2**63, description="Default: the scenario's.")
    trials: int | None = Field(None, ge=1, le=LIMITS["trials"])
    preset: Preset | None = Field(
        None, description="Budget preset; absent: the scenario's own PSO settings."
    )
    warm_start_from: str | None = Field(
        None,
        max_length=32,
        description="Replan from a finished job's plan: its paths (for the UAVs this scenario "
        "shares with it) become the scenario's initial_paths, which seed the swarms.",
    )

    @model_validator(mode="after")
    def _one_scenario(self) -> JobCreate:
        if (self.scenario_id is None) == (self.scenario is None):
            raise ValueError("give exactly one of scenario_id and scenario")
        return self


class JobPublic(BaseModel):
    """A job's state; ``best_costs`` are null where a cost is infinite (no feasible path yet)."""

    model_config = ConfigDict(
        from_attributes=True,
        json_schema_extra={
            "examples": [
                {
                    "id": "3f2a9c1e5b7d4a60",
                    "status": "running",
                    "algorithm": "gpso",
                    "seed": 0,
                    "trials": 1,
                    "preset": "quick",
                    "scenario_id": "triangle",
                    "scenario_name": "triangle",
                    "progress": 0.42,
                    "iteration": 41,
                    "iterations": 100,
                    "best_costs": {"leader": 8975.3, "f1": 80.1, "f2": 574.9},
                    "history": {"leader": [9012.4, 8990.0]},
                    "error": None,
                    "attempts": 1,
                    "created_at": "2026-12-13T08:00:00Z",
                    "started_at": "2026-12-13T08:00:01Z",
                    "finished_at": None,
                }
            ]
        },
    )

    id: str
    status: JobStatus
    algorithm: Algorithm
    seed: int
    trials: int
    preset: Preset | None
    scenario_id: str | None
    comparison_id: str | None = Field(None, description="The comparison this job belongs to.")
    scenario_name: str
    progress: float = Field(ge=0.0, le=1.0)
    iteration: int
    iterations: int
    best_costs: dict[str, float | None]
    history: dict[str, list[float | None]]
    error: str | None
    attempts: int
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    field_safe: bool | None = Field(
        None,
        description="A done job's plan is certified field-safe in field mode (false: it is "
        "not, or was planned in paper mode; null: not done, or done before verdicts were kept).",
    )

    @classmethod
    def of(cls, row: JobRow) -> JobPublic:
        return cls(
            id=row.id,
            status=row.status,
            algorithm=row.algorithm,
            seed=row.seed,
            trials=row.trials,
            preset=row.preset,
            scenario_id=row.scenario_id,
            comparison_id=row.comparison_id,
            scenario_name=row.scenario.get("name", ""),
            progress=row.progress,
            iteration=row.iteration,
            iterations=row.iterations,
            best_costs=row.best_costs or {},
            history=row.history or {},
            error=row.error,
            attempts=row.attempts,
            created_at=row.created_at,
            started_at=row.started_at,
            finished_at=row.finished_at,
            field_safe=None
            if row.verdict is None
            else row.verdict.field_safe and row.verdict.mode == "field",
        )


class JobList(BaseModel):
    items: list[JobPublic]
    total: int


class Health(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"status": "ok", "workers": 2, "running": 1, "queued": 3}]}
    )

    status: Literal["ok"]
    workers: int
    running: int
    queued: int


class Version(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [{"version": "0.1.0", "python": "3.11", "numpy": "2.4", "numba": "0.68"}]
        }
    )

    version: str
    python: str
    numpy: str
    numba: str
