"""Comparisons: GPSO, the rigid body and independent SPSO on one scenario, side by side."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends
from pydantic import BaseModel, ConfigDict, Field, model_validator
from sqlalchemy import select

from gpso.api.deps import RunnerDep, SettingsDep, StoreDep, require_token
from gpso.api.errors import ApiError
from gpso.api.routes.jobs import public, queue_jobs, resolve_scenario
from gpso.api.schemas import ErrorBody, JobPublic
from gpso.jobs.store import JobRow, new_id
from gpso.scenario import Algorithm, Plan, PlanSummary, Scenario

router = APIRouter(prefix="/comparisons", tags=["comparisons"])
DEFAULT_ALGORITHMS: tuple[Algorithm, ...] = ("gpso", "rigid", "independent")
_ERRORS: dict[int | str, dict[str, Any]] = {404: {"model": ErrorBody}, 422: {"model": ErrorBody}}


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
    preset: str | None = Field(None, pattern="^(quick|paper)$")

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


@router.post("", status_code=202, responses=_ERRORS, dependencies=[Depends(require_token)])
def compare(
    body: ComparisonCreate, store: StoreDep, runner: RunnerDep, settings: SettingsDep
) -> Comparison:
    """Queue the same scenario and seed with each algorithm (default GPSO, rigid, independent)."""
    scenarios = [resolve_scenario(store, settings, body.scenario_id, body.scenario, a)
                 for a in body.algorithms]  # fmt: skip
    cid = new_id()
    jobs = queue_jobs(store, settings, scenarios[0], body.scenario_id, list(body.algorithms),
                      body.seed, None, body.preset, comparison_id=cid)  # fmt: skip
    runner.notify()
    return Comparison(id=cid, jobs={j.algorithm: j for j in jobs}, rows=[], done=False)


@router.get("/{comparison_id}", responses=_ERRORS)
def get_comparison(comparison_id: str, store: StoreDep) -> Comparison:
    with store.session() as s:
        rows = s.scalars(
            select(JobRow).where(JobRow.comparison_id == comparison_id).order_by(JobRow.number)
        ).all()
        if not rows:
            raise ApiError(404, f"no comparison {comparison_id!r}")
        jobs = {r.algorithm: public(r) for r in rows}
        summaries = [Plan.model_validate_json(r.plan).summary() for r in rows if r.plan]
        finished = all(r.status in ("done", "failed", "cancelled") for r in rows)
    return Comparison(id=comparison_id, jobs=jobs, rows=summaries, done=finished)
