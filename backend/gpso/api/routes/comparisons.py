"""Comparisons: GPSO, the rigid body and independent SPSO on one scenario, side by side."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field, model_validator

from gpso.api.deps import JobsDep
from gpso.api.schemas import ErrorBody, JobPublic
from gpso.core.types import Algorithm, Preset
from gpso.jobs.service import Comparison as Compared
from gpso.scenario import PlanSummary, Scenario

router = APIRouter(prefix="/comparisons", tags=["comparisons"])
DEFAULT_ALGORITHMS: tuple[Algorithm, ...] = ("gpso", "rigid", "independent")
_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody},
    422: {"model": ErrorBody},
    429: {"model": ErrorBody},
}


class ComparisonCreate(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"scenario_id": "diamond-s2", "preset": "quick"}]},
    )

    scenario_id: str | None = Field(None, max_length=64)
    scenario: Scenario | None = None
    algorithms: list[Algorithm] = Field(
        default_factory=lambda: list(DEFAULT_ALGORITHMS), min_length=1, max_length=4
    )
    seed: int | None = Field(None, ge=0, lt=2**63)
    preset: Preset | None = None

    @model_validator(mode="after")
    def _one_scenario(self) -> ComparisonCreate:
        if (self.scenario_id is None) == (self.scenario is None):
            raise ValueError("give exactly one of scenario_id and scenario")
        if len(set(self.algorithms)) != len(self.algorithms):
            raise ValueError("each algorithm once")
        return self


class Comparison(BaseModel):
    """The jobs of a comparison and, for those done, their summary rows."""

    id: str
    jobs: dict[str, JobPublic]
    rows: list[PlanSummary]
    done: bool

    @classmethod
    def of(cls, c: Compared) -> Comparison:
        jobs = {r.algorithm: JobPublic.of(r) for r in c.jobs}
        return cls(id=c.id, jobs=jobs, rows=c.rows, done=c.done)


@router.post("", status_code=202, responses=_ERRORS)
def compare(body: ComparisonCreate, jobs: JobsDep) -> Comparison:
    """Queue the same scenario and seed with each algorithm (default GPSO, rigid, independent)."""
    scenario = jobs.scenario(body.scenario_id, body.scenario)
    rows = jobs.submit(
        scenario, body.scenario_id, body.algorithms, body.seed, None, body.preset, comparison=True
    )
    comparison_id = rows[0].comparison_id
    assert comparison_id is not None
    return Comparison.of(Compared(comparison_id, rows, [], False))


@router.get("/{comparison_id}", responses=_ERRORS)
def get_comparison(comparison_id: str, jobs: JobsDep) -> Comparison:
    return Comparison.of(jobs.comparison(comparison_id))
