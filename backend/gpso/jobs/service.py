"""The job lifecycle: the one place that submits, starts, cancels, requeues, fails and finishes
plan jobs and comparisons. Routes, the runner and the worker call these transitions; nothing
else writes a job's status.

    submit            → queued                        (within the queue limit and work budget)
    claim             queued → running                (the runner's dispatcher, FIFO)
    cancel            queued → cancelled              (at once)
                      running: cancel flag            (the worker's watcher stops the kernels)
    finish_now        running: finish request         (a GPSO job stops and is done with its
                                                       best plan so far)
    delete            a running job is cancelled first, then deleted once it has stopped
    finish            running → done | failed | cancelled   (the worker, with plan or reason)
    ended             running → queued once if its process was killed by a signal; else and
                      then → failed                   (its process or task ended unfinished)
    recover           running → cancelled if a cancel was requested; else → queued once, then
                      → failed                        (a server died while it ran)

Every transition that reads a job's status, decides and writes runs under the store's queue
lock (``Store.locked``): job numbers are distinct and in order, the queue limit holds exactly
under concurrent submissions, the dispatcher starts jobs in the order they were numbered, and a
cancel racing a claim is never lost (PostgreSQL's READ COMMITTED would let one overwrite the
other).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session

from gpso.core.errors import Conflict, NotFound, QueueFull
from gpso.core.types import FINISHED, Algorithm, JobStatus, Preset
from gpso.planner.budget import evaluations_estimate
from gpso.planner.presets import apply_preset
from gpso.scenario import Plan, PlanSummary, Scenario
from gpso.scenario.problems import Problem, ScenarioError
from gpso.store import EventRow, FinishRow, JobRow, ScenarioRow, Store, VerdictRow, new_id, now
from gpso.terrain import DemFolders
from gpso.terrain.validation import require_valid

__all__ = ["MAX_ATTEMPTS", "Comparison", "Jobs", "Progress"]

#: A job interrupted by server restarts this many times is failed instead of run again.
MAX_ATTEMPTS = 2


@dataclass(frozen=True)
class Progress:
    """One outer iteration of a running job, as the worker reports it."""

    iteration: int
    iterations: int
    best_costs: dict[str, float | None]
    leader_history: list[float | None]
    evaluations: int
    #: The best plan's waypoints per UAV when they changed in this iteration (anytime plans).
    paths: dict[str, list[tuple[float, float, float]]] | None = None
    #: Reported halfway through the first iteration (``OuterProgress.midway``).
    midway: bool = False


@dataclass(frozen=True)
class Comparison:
    """The jobs of one comparison in submission order, the summaries of those done, and whether
    all have finished."""

    id: str
    jobs: list[JobRow]
    rows: list[PlanSummary]
    done: bool


def _detached(s: Session, row: JobRow) -> JobRow:
    s.flush()
    s.expunge(row)
    return row


class Jobs:
    """The lifecycle of plan jobs in ``store``. ``dem_folders``, ``queue_limit`` and
    ``max_evaluations`` (the work budget per job, planner.budget) matter only for submissions (a
    worker process builds one without them)."""

    def __init__(
        self,
        store: Store,
        *,
        dem_folders: DemFolders = None,
        queue_limit: int = 100,
        max_evaluations: int | None = None,
    ) -> None:
        self.store = store
        self.dem_folders = dem_folders
        self.queue_limit = queue_limit
        self.max_evaluations = max_evaluations
        self._listeners: list[Callable[[], None]] = []

    def on_change(self, listener: Callable[[], None]) -> None:
        """Call ``listener`` after a job is queued or cancelled (the runner wakes on it)."""
        self._listeners.append(listener)

    def _changed(self) -> None:
        for listener in self._listeners:
            listener()

    # ------------------------------------------------------------------ reading
    def get(self, job_id: str) -> JobRow:
        with self.store.session() as s:
            row = s.get(JobRow, job_id)
            if row is None:
                raise NotFound("job", job_id)
            return _detached(s, row)

    def page(self, status: JobStatus | None, limit: int, offset: int) -> tuple[list[JobRow], int]:
        """Jobs newest first, optionally of one status, and how many there are in all."""
        with self.store.session() as s:
            q = select(JobRow)
            count = select(func.count()).select_from(JobRow)
            if status is not None:
                q, count = q.where(JobRow.status == status), count.where(JobRow.status == status)
            rows = s.scalars(q.order_by(JobRow.number.desc()).limit(limit).offset(offset)).all()
            for r in rows:
                s.expunge(r)
            return list(rows), int(s.scalar(count) or 0)

    def count(self, status: JobStatus) -> int:
        with self.store.session() as s:
            return int(s.scalar(select(func.count()).where(JobRow.status == status)) or 0)

    def plan_json(self, job_id: str) -> str:
        """The plan.json of a finished job, or a Conflict saying why there is none."""
        job = self.get(job_id)
        if job.status != "done" or job.plan is None:
            why = f" ({job.error})" if job.error else ""
            raise Conflict(f"job {job_id} is {job.status}: no plan{why}")
        return job.plan

    def plan(self, job_id: str) -> Plan:
        return Plan.model_validate_json(self.plan_json(job_id))

    def events_after(self, job_id: str, after: int) -> tuple[list[EventRow], JobStatus | None]:
        """The job's events after id ``after``, and its status (None once deleted)."""
        with self.store.session() as s:
            rows = s.scalars(
                select(EventRow)
                .where(EventRow.job_id == job_id, EventRow.id > after)
                .order_by(EventRow.id)
            ).all()
            job = s.get(JobRow, job_id)
            for r in rows:
                s.expunge(r)
            return list(rows), (job.status if job is not None else None)

    def comparison(self, comparison_id: str) -> Comparison:
        with self.store.session() as s:
            rows = list(
                s.scalars(
                    select(JobRow)
                    .where(JobRow.comparison_id == comparison_id)
                    .order_by(JobRow.number)
                ).all()
            )
            for r in rows:
                s.expunge(r)
        if not rows:
            raise NotFound("comparison", comparison_id)
        summaries = [Plan.model_validate_json(r.plan).summary() for r in rows if r.plan]
        done = all(r.status in FINISHED for r in rows)
        return Comparison(comparison_id, rows, summaries, done)

    # ------------------------------------------------------------------ submitting
    def scenario(self, scenario_id: str | None, data: Scenario | None) -> Scenario:
        """The job's scenario, stored (by id) or given, validated as a network client's
        (catalog.require_valid: ScenarioError names every problem)."""
        if scenario_id is not None:
            with self.store.session() as s:
                row = s.get(ScenarioRow, scenario_id)
                if row is None:
                    raise NotFound("scenario", scenario_id)
                raw: dict[str, Any] = dict(row.data)
            return require_valid(raw, self.dem_folders, trusted=False)
        assert data is not None  # the request models guarantee one of the two
        return require_valid(data.model_dump(mode="json"), self.dem_folders, trusted=False)

    def warm_started(self, scenario: Scenario, job_id: str | None) -> Scenario:
        """The scenario seeded with finished job ``job_id``'s plan: its paths for the UAVs the
        two share (at this scenario's number of waypoints) as ``initial_paths``, in place of
        any the scenario had. ScenarioError on ``warm_start_from`` when that job has no such
        plan."""
        if job_id is None:
            return scenario

        def refused(reason: str) -> ScenarioError:
            return ScenarioError([Problem("warm_start_from", reason)])

        with self.store.session() as s:
            row = s.get(JobRow, job_id)
            if row is None:
                raise refused(f"no job {job_id!r}")
            if row.status != "done" or row.plan is None:
                raise refused(f"job {job_id} is {row.status}: only a finished plan seeds a replan")
            uavs = json.loads(row.plan)["uavs"]
        seeded = scenario.seeded_with({u["id"]: u["waypoints"] for u in uavs})
        if seeded is None:
            raise refused(
                f"job {job_id}'s plan shares no UAV with this scenario at "
                f"{scenario.waypoints} waypoints"
            )
        return seeded

    def submit(
        self,
        scenario: Scenario,
        scenario_id: str | None,
        algorithms: Sequence[Algorithm],
        seed: int | None = None,
        trials: int | None = None,
        preset: Preset | None = None,
        comparison: bool = False,
    ) -> list[JobRow]:
        """Queue one job per algorithm, all or none: QueueFull past the queue limit. With
        ``comparison`` the jobs share a new comparison id."""
        if "spso" in algorithms and len(scenario.uavs) != 1:
            reason = (
                f"'spso' plans one UAV; this scenario has {len(scenario.uavs)} (use 'independent')"
            )
            raise ScenarioError([Problem("algorithm", reason)])
        self._within_budget(scenario, algorithms, trials, preset)
        cid = new_id() if comparison else None
        with self.store.locked() as s:
            queued = int(s.scalar(select(func.count()).where(JobRow.status == "queued")) or 0)
            if queued + len(algorithms) > self.queue_limit:
                raise QueueFull(
                    f"{queued} jobs are queued (limit {self.queue_limit}): retry later",
                    retry_after_s=10,
                )
            rows = [
                self._new_row(s, scenario, scenario_id, cid, a, seed, trials, preset)
                for a in algorithms
            ]
            s.add_all(rows)
            s.flush()
            for r in rows:
                s.expunge(r)
        self._changed()
        return rows

    def _within_budget(
        self,
        scenario: Scenario,
        algorithms: Sequence[Algorithm],
        trials: int | None,
        preset: Preset | None,
    ) -> None:
        """ScenarioError naming ``pso`` if a job would exceed the work budget."""
        if self.max_evaluations is None:
            return
        sized = apply_preset(scenario, preset).model_copy(
            update={"trials": trials or scenario.trials}
        )
        for a in algorithms:
            estimate = evaluations_estimate(sized, a)
            if estimate > self.max_evaluations:
                reason = (
                    f"{a} would take up to {estimate:,} cost evaluations (particles × "
                    "iterations of every swarm, nested games and trials included); this "
                    f"server's budget per job is {self.max_evaluations:,} "
                    "(GPSO_MAX_JOB_EVALUATIONS): lower the particles, iterations, trials or use "
                    "the quick preset"
                )
                raise ScenarioError([Problem("pso", reason)])

    def _new_row(
        self,
        s: Session,
        scenario: Scenario,
        scenario_id: str | None,
        comparison_id: str | None,
        algorithm: Algorithm,
        seed: int | None,
        trials: int | None,
        preset: Preset | None,
    ) -> JobRow:
        return JobRow(
            number=self.store.next_number(s),
            scenario=scenario.model_dump(mode="json"),
            scenario_id=scenario_id,
            comparison_id=comparison_id,
            algorithm=algorithm,
            seed=scenario.seed if seed is None else seed,
            trials=trials or scenario.trials,
            preset=preset,
            status="queued",
            best_costs={},
            history={},
            verdict=None,  # a new job has none (and the row is read after its session)
        )

    # ------------------------------------------------------------------ operator's control
    def cancel(self, job_id: str) -> JobRow:
        """A queued job is cancelled at once; a running one is flagged and its worker stops at
        its next check. Conflict if it has already finished."""
        with self.store.locked() as s:
            job = s.get(JobRow, job_id)
            if job is None:
                raise NotFound("job", job_id)
            if job.status in FINISHED:
                raise Conflict(f"job {job_id} is already {job.status}")
            if job.status == "queued":
                job.status, job.finished_at = "cancelled", now()
                self.store.add_event(s, job_id, "cancelled", {"status": "cancelled"})
            else:
                job.cancel_requested = True
            row = _detached(s, job)
        self._changed()
        return row

    def finish_now(self, job_id: str) -> JobRow:
        """Ask a running single-trial GPSO job to stop and end done with its best plan so far
        (the operator's "good enough"); Conflict for any other job, which has no such plan."""
        with self.store.locked() as s:
            job = s.get(JobRow, job_id)
            if job is None:
                raise NotFound("job", job_id)
            if job.status != "running":
                raise Conflict(
                    f"job {job_id} is {job.status}: only a running job can be finished early"
                )
            if job.algorithm != "gpso" or job.trials > 1:
                raise Conflict(
                    f"job {job_id} ({job.algorithm}, {job.trials} trial(s)) keeps no "
                    "partial plan: only a single-trial GPSO job can be finished "
                    "early; cancel it instead"
                )
            if s.get(FinishRow, job_id) is None:
                s.add(FinishRow(job_id=job_id))
            row = _detached(s, job)
        self._changed()
        return row

    def finish_requested(self, job_id: str) -> bool:
        """Whether the job's worker should stop and keep its best plan so far."""
        with self.store.session() as s:
            return s.get(FinishRow, job_id) is not None

    def cancel_requested(self, job_id: str) -> bool:
        """Whether the job's worker should stop (cancel requested, or the job deleted)."""
        with self.store.session() as s:
            row = s.get(JobRow, job_id)
            return row is None or row.cancel_requested

    def delete(self, job_id: str, wait_s: float = 5.0) -> None:
        """Delete a job; a running one is cancelled first and deleted once it has stopped
        (within ``wait_s``: its kernels stop within about a second; Conflict if not yet)."""
        deadline = time.monotonic() + wait_s
        while True:
            with self.store.locked() as s:
                row = s.get(JobRow, job_id)
                if row is None:
                    raise NotFound("job", job_id)
                if row.status != "running":
                    s.delete(row)
                    return
                row.cancel_requested = True
            if time.monotonic() > deadline:
                raise Conflict(f"job {job_id} is still stopping: delete it again in a moment")
            time.sleep(0.1)

    # ------------------------------------------------------------------ the runner's
    def claim_next(self) -> str | None:
        """The first queued job by number, now running (None if none is queued)."""
        with self.store.locked() as s:
            job = s.scalars(
                select(JobRow).where(JobRow.status == "queued").order_by(JobRow.number).limit(1)
            ).first()
            if job is None:
                return None
            job.status, job.started_at, job.attempts = "running", now(), job.attempts + 1
            # A finish asked of an earlier attempt (before a restart) is not this run's.
            s.execute(delete(FinishRow).where(FinishRow.job_id == job.id))
            return job.id

    def ended(self, job_id: str, reason: str, *, killed: bool = False) -> None:
        """A job whose process or task ended while it was still running: queued again once if a
        signal killed its process (e.g. the machine ran out of memory) and no cancel was asked,
        else failed with ``reason``. One that finished meanwhile keeps its state."""
        with self.store.locked() as s:
            job = s.get(JobRow, job_id)
            if job is None or job.status != "running":
                return
            if killed and job.attempts < MAX_ATTEMPTS and not job.cancel_requested:
                job.status, job.progress, job.iteration = "queued", 0.0, 0
                self.store.add_event(
                    s, job_id, "requeued", {"attempts": job.attempts, "reason": reason}
                )
                return
            job.status, job.error, job.finished_at = "failed", reason, now()
            self.store.add_event(s, job_id, "failed", {"error": reason})

    def recover(self) -> None:
        """Jobs left running by a server that died: queued again once, then failed."""
        with self.store.locked() as s:
            for job in s.scalars(select(JobRow).where(JobRow.status == "running")):
                if job.cancel_requested:  # asked before the server died: never run again
                    job.status, job.finished_at = "cancelled", now()
                    job.error = "cancelled (the server stopped before the job did)"
                    self.store.add_event(s, job.id, "cancelled", {"status": "cancelled"})
                elif job.attempts < MAX_ATTEMPTS:
                    job.status, job.progress, job.iteration = "queued", 0.0, 0
                    self.store.add_event(s, job.id, "requeued", {"attempts": job.attempts})
                else:
                    job.status, job.finished_at = "failed", now()
                    job.error = f"interrupted {job.attempts} times by server restarts"
                    self.store.add_event(s, job.id, "failed", {"error": job.error})

    # ------------------------------------------------------------------ the worker's
    def record_progress(self, job_id: str, p: Progress) -> bool:
        """Store one outer iteration (or the first one's midway look) and its event; False if
        the job should stop (cancel requested, or the job deleted meanwhile)."""
        with self.store.session() as s:
            row = s.get(JobRow, job_id)
            if row is None:
                return False
            row.iteration, row.iterations = p.iteration, p.iterations
            done = p.iteration + (0.5 if p.midway else 1.0)
            row.progress = min(1.0, done / (p.iterations + 1))
            row.best_costs = p.best_costs
            row.history = {"leader": list(p.leader_history)}
            data: dict[str, Any] = {
                "iteration": p.iteration,
                "iterations": p.iterations,
                "best_costs": p.best_costs,
                "evaluations": p.evaluations,
            }
            if p.paths is not None:
                data["paths"] = p.paths
            if p.midway:
                data["midway"] = True
            self.store.add_event(s, job_id, "progress", data)
            return not row.cancel_requested

    def finish(
        self, job_id: str, status: JobStatus, plan_json: str | None, error: str | None
    ) -> None:
        """The worker's end of a job: done with its plan, failed or cancelled with the reason."""
        assert status in FINISHED
        with self.store.locked() as s:
            row = s.get(JobRow, job_id)
            if row is None:
                return
            row.status, row.plan, row.error, row.finished_at = status, plan_json, error, now()
            if status == "done":
                row.progress = 1.0
                if plan_json is not None:
                    row.verdict = _verdict(job_id, plan_json)
            self.store.add_event(s, job_id, status, {"status": status, "error": error})


def _verdict(job_id: str, plan_json: str) -> VerdictRow | None:
    """What the plan's certificate says (None for a plan without one)."""
    cert = json.loads(plan_json).get("certificate")
    if not cert:
        return None
    return VerdictRow(job_id=job_id, field_safe=bool(cert["field_safe"]), mode=str(cert["mode"]))
