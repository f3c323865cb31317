"""Plan jobs: submit, list, inspect, cancel, delete, fetch the plan, follow progress (SSE)."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Any, Literal

from anyio import to_thread
from fastapi import APIRouter, Depends, Query, Request, Response
from sqlalchemy import func, select
from sse_starlette.sse import EventSourceResponse

from gpso.api.deps import RunnerDep, SettingsDep, StoreDep, found, require_token
from gpso.api.errors import ApiError
from gpso.api.routes.scenarios import checked, get_row
from gpso.api.schemas import ErrorBody, JobCreate, JobList, JobPublic
from gpso.jobs.store import FINISHED, EventRow, JobRow, Store
from gpso.scenario import Plan, Scenario
from gpso.settings import Settings

router = APIRouter(prefix="/jobs", tags=["jobs"])
_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody},
    409: {"model": ErrorBody},
    422: {"model": ErrorBody},
    429: {"model": ErrorBody},
}


def public(row: JobRow) -> JobPublic:
    return JobPublic(
        id=row.id, status=row.status, algorithm=row.algorithm, seed=row.seed,
        trials=row.trials, preset=row.preset, scenario_id=row.scenario_id,
        comparison_id=row.comparison_id,
        scenario_name=row.scenario.get("name", ""), progress=row.progress,
        iteration=row.iteration, iterations=row.iterations, best_costs=row.best_costs or {},
        history=row.history or {}, error=row.error, attempts=row.attempts,
        created_at=row.created_at, started_at=row.started_at, finished_at=row.finished_at,
    )  # fmt: skip


def _job(store: Store, job_id: str) -> JobRow:
    with store.session() as s:
        row = found(s, JobRow, job_id, "job")
        s.expunge(row)
        return row


def resolve_scenario(
    store: Store,
    settings: Settings,
    scenario_id: str | None,
    data: Scenario | None,
    algorithm: str,
) -> Scenario:
    """The job's scenario, stored or inline, validated (422) and checked for the algorithm."""
    if scenario_id is not None:
        return _for_algorithm(checked(get_row(store, scenario_id), settings), algorithm)
    assert data is not None  # JobCreate guarantees one of the two
    return _for_algorithm(checked(data, settings), algorithm)


def _for_algorithm(scenario: Scenario, algorithm: str) -> Scenario:
    """Refuse an algorithm the scenario cannot be planned with."""
    if algorithm == "spso" and len(scenario.uavs) != 1:
        raise ApiError(422, f"algorithm 'spso' plans one UAV; this scenario has "
                       f"{len(scenario.uavs)} (use 'independent')")  # fmt: skip
    return scenario


def queue_jobs(
    store: Store,
    settings: Settings,
    scenario: Scenario,
    scenario_id: str | None,
    algorithms: list[str],
    seed: int | None,
    trials: int | None,
    preset: str | None,
    comparison_id: str | None = None,
) -> list[JobPublic]:
    """Queue one job per algorithm (FIFO), or none with a 429 past the queue limit."""
    with store.session() as s:
        queued = s.scalar(select(func.count()).where(JobRow.status == "queued")) or 0
        if queued + len(algorithms) > settings.queue_limit:
            limit = settings.queue_limit
            raise ApiError(429, f"{queued} jobs are queued (limit {limit}): retry later")
        rows = []
        for algorithm in algorithms:
            row = JobRow(
                number=store.next_number(s), scenario=scenario.model_dump(mode="json"),
                scenario_id=scenario_id, comparison_id=comparison_id, algorithm=algorithm,
                seed=scenario.seed if seed is None else seed, trials=trials or scenario.trials,
                preset=preset, best_costs={}, history={},
            )  # fmt: skip
            s.add(row)
            s.flush()
            rows.append(public(row))
        return rows


@router.post("", status_code=202, responses=_ERRORS, dependencies=[Depends(require_token)])
def submit(body: JobCreate, store: StoreDep, runner: RunnerDep, settings: SettingsDep) -> JobPublic:
    """Queue a plan job; the scenario is validated first (422 names every problem)."""
    scenario = resolve_scenario(store, settings, body.scenario_id, body.scenario, body.algorithm)
    (job,) = queue_jobs(store, settings, scenario, body.scenario_id, [body.algorithm], body.seed,
                        body.trials, body.preset)  # fmt: skip
    runner.notify()
    return job


@router.get("")
def list_jobs(
    store: StoreDep,
    status: Literal["queued", "running", "done", "failed", "cancelled"] | None = None,
    limit: int = Query(50, ge=1, le=500),
    offset: int = Query(0, ge=0, le=1_000_000_000),
) -> JobList:
    """Jobs, newest first, optionally of one status."""
    with store.session() as s:
        q = select(JobRow)
        count = select(func.count()).select_from(JobRow)
        if status is not None:
            q, count = q.where(JobRow.status == status), count.where(JobRow.status == status)
        rows = s.scalars(q.order_by(JobRow.number.desc()).limit(limit).offset(offset)).all()
        return JobList(items=[public(r) for r in rows], total=int(s.scalar(count) or 0))


@router.get("/{job_id}", responses=_ERRORS)
def get_job(job_id: str, store: StoreDep) -> JobPublic:
    return public(_job(store, job_id))


@router.post("/{job_id}/cancel", responses=_ERRORS, dependencies=[Depends(require_token)])
def cancel(job_id: str, store: StoreDep, runner: RunnerDep) -> JobPublic:
    """A queued job is cancelled at once; a running one stops at its next outer iteration."""
    job = _job(store, job_id)
    if job.status in FINISHED:
        raise ApiError(409, f"job {job_id} is already {job.status}")
    runner.cancel(job_id)
    return public(_job(store, job_id))


@router.delete("/{job_id}", status_code=204, responses=_ERRORS,
               dependencies=[Depends(require_token)])  # fmt: skip
def delete(job_id: str, store: StoreDep) -> Response:
    """Delete a job that is not running (cancel it first)."""
    with store.session() as s:
        row = found(s, JobRow, job_id, "job")
        if row.status == "running":
            raise ApiError(409, f"job {job_id} is running: cancel it first")
        s.delete(row)
    return Response(status_code=204)


@router.get(
    "/{job_id}/plan",
    responses={**_ERRORS, 200: {"model": Plan, "description": "plan.json (docs/plan-json.md)"}},
)
def get_plan(job_id: str, store: StoreDep) -> Response:
    """The plan.json of a finished job (the CLI's ``--out`` file, byte for byte)."""
    job = _job(store, job_id)
    if job.status != "done" or job.plan is None:
        raise ApiError(409, f"job {job_id} is {job.status}: no plan"
                       + (f" ({job.error})" if job.error else ""))  # fmt: skip
    return Response(job.plan, media_type="application/json")


def _events_after(store: Store, job_id: str, after: int) -> tuple[list[EventRow], str | None]:
    with store.session() as s:
        rows = s.scalars(
            select(EventRow).where(EventRow.job_id == job_id, EventRow.id > after)
            .order_by(EventRow.id)
        ).all()  # fmt: skip
        job = s.get(JobRow, job_id)
        for r in rows:
            s.expunge(r)
        return list(rows), (job.status if job is not None else None)


@router.get("/{job_id}/events", responses=_ERRORS)
async def events(job_id: str, request: Request, store: StoreDep) -> EventSourceResponse:
    """Server-sent events: ``progress`` after every outer iteration, then one of ``done``,
    ``failed`` or ``cancelled``; ``requeued`` if a server restart interrupted the job."""
    await to_thread.run_sync(_job, store, job_id)
    last = int(request.headers.get("last-event-id", "0") or 0)

    async def stream() -> AsyncIterator[dict[str, str]]:
        nonlocal last
        while True:
            rows, status = await to_thread.run_sync(_events_after, store, job_id, last)
            for r in rows:
                last = r.id
                yield {"event": r.kind, "id": str(r.id), "data": json.dumps(r.data)}
                if r.kind in FINISHED:
                    return
            if status is None or (status in FINISHED and not rows):
                return
            await asyncio.sleep(0.2)

    return EventSourceResponse(stream())
