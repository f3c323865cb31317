"""Plan jobs: submit, list, inspect, cancel, finish early, delete, fetch the plan, follow
progress (SSE).

Every route parses, calls the lifecycle (gpso.jobs.service.Jobs) and shapes the answer."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Any

from anyio import to_thread
from fastapi import APIRouter, Query, Request, Response
from pydantic import BaseModel, Field
from sse_starlette.sse import EventSourceResponse

from gpso.api.deps import JobsDep, SettingsDep
from gpso.api.schemas import ErrorBody, JobCreate, JobList, JobPublic
from gpso.core.types import FINISHED, JobStatus
from gpso.scenario import Plan, Scenario
from gpso.terrain.fingerprint import plan_differences

router = APIRouter(prefix="/jobs", tags=["jobs"])
_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody},
    409: {"model": ErrorBody},
    422: {"model": ErrorBody},
    429: {"model": ErrorBody},
}


@router.post("", status_code=202, responses=_ERRORS)
def submit(body: JobCreate, jobs: JobsDep) -> JobPublic:
    """Queue a plan job; the scenario is validated first (422 names every problem)."""
    scenario = jobs.warm_started(
        jobs.scenario(body.scenario_id, body.scenario), body.warm_start_from
    )
    (job,) = jobs.submit(
        scenario, body.scenario_id, [body.algorithm], body.seed, body.trials, body.preset
    )
    return JobPublic.of(job)


@router.get("")
def list_jobs(
    jobs: JobsDep,
    status: JobStatus | None = None,
    limit: int = Query(50, ge=1, le=500),
    offset: int = Query(0, ge=0, le=1_000_000_000),
) -> JobList:
    """Jobs, newest first, optionally of one status."""
    rows, total = jobs.page(status, limit, offset)
    return JobList(items=[JobPublic.of(r) for r in rows], total=total)


@router.get("/{job_id}", responses=_ERRORS)
def get_job(job_id: str, jobs: JobsDep) -> JobPublic:
    return JobPublic.of(jobs.get(job_id))


@router.post("/{job_id}/cancel", responses=_ERRORS)
def cancel(job_id: str, jobs: JobsDep) -> JobPublic:
    """A queued job is cancelled at once; a running one stops within about a second."""
    return JobPublic.of(jobs.cancel(job_id))


@router.post("/{job_id}/finish", responses=_ERRORS)
def finish_now(job_id: str, jobs: JobsDep) -> JobPublic:
    """Stop a running GPSO job within about a second and keep its best plan so far ("good
    enough"): the job ends done, its plan certified like any other, with
    ``metrics.stopped_early_at``. 409 for a job that is not running or keeps no partial plan
    (baselines, multi-trial jobs: cancel those)."""
    return JobPublic.of(jobs.finish_now(job_id))


@router.delete("/{job_id}", status_code=204, responses=_ERRORS)
def delete(job_id: str, jobs: JobsDep) -> Response:
    """Delete a job; a running one is cancelled first (it stops within about a second) and
    deleted once stopped (409 if it has not stopped within 5 s: try again)."""
    jobs.delete(job_id)
    return Response(status_code=204)


@router.get(
    "/{job_id}/plan",
    responses={**_ERRORS, 200: {"model": Plan, "description": "plan.json (docs/plan-json.md)"}},
)
def get_plan(job_id: str, jobs: JobsDep) -> Response:
    """The plan.json of a finished job (the CLI's ``--out`` file, byte for byte)."""
    return Response(jobs.plan_json(job_id), media_type="application/json")


class DifferencesRequest(BaseModel):
    scenario: Scenario = Field(description="The working scenario, to compare with the plan's.")


class Differences(BaseModel):
    current: bool = Field(description="The plan is still one for this scenario and its terrain.")
    differences: list[str] = Field(
        description="How it is not, in the operator's words (gpso.terrain.fingerprint)."
    )


@router.post("/{job_id}/differences", responses=_ERRORS)
def plan_differences_route(
    job_id: str, body: DifferencesRequest, jobs: JobsDep, settings: SettingsDep
) -> Differences:
    """How the job's plan differs from ``scenario`` (what the web client names when its plan
    on show is out of date); an upload made for ``scenario`` is refused for the same reasons."""
    found = plan_differences(jobs.plan(job_id), body.scenario, settings.dem_folders)
    return Differences(current=not found, differences=found)


@router.get("/{job_id}/events", responses=_ERRORS)
async def events(job_id: str, request: Request, jobs: JobsDep) -> EventSourceResponse:
    """Server-sent events: ``progress`` after every outer iteration, then one of ``done``,
    ``failed`` or ``cancelled``; ``requeued`` if a server restart interrupted the job."""
    await to_thread.run_sync(jobs.get, job_id)
    given = request.headers.get("last-event-id", "")
    # Not a plain event id (a number of at most 18 digits): start from the beginning.
    last = int(given) if given.isdigit() and len(given) <= 18 else 0

    async def stream() -> AsyncIterator[dict[str, str]]:
        nonlocal last
        while True:
            rows, status = await to_thread.run_sync(jobs.events_after, job_id, last)
            for r in rows:
                last = r.id
                yield {"event": r.kind, "id": str(r.id), "data": json.dumps(r.data)}
                if r.kind in FINISHED:
                    return
            if status is None or (status in FINISHED and not rows):
                return
            await asyncio.sleep(0.2)

    return EventSourceResponse(stream())
