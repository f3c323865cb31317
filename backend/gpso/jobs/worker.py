"""What runs inside a worker process: one plan job, start to finish.

The worker opens its own connection to the job store and, through the lifecycle's transitions
(gpso.jobs.service), writes one progress row and one event per outer iteration and stores the
plan or the error. A watcher thread reads the job's cancel flag every WATCH_S and sets the
plan's StopSignal on cancel or at the wall-clock limit: the kernels read it, so a job stops
within about a second and keeps the history of its completed outer iterations. The process
asks the kernel to kill it if the server dies (Linux ``PR_SET_PDEATHSIG``, gpso.core.procs), so that
a job re-queued after a server crash never runs twice.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import Executor
from contextlib import ExitStack
from pathlib import Path
from threading import Event, Thread

from gpso.core.errors import NotFound
from gpso.core.procs import die_with_parent
from gpso.jobs.service import Jobs, Progress
from gpso.planner import Cancelled, OuterProgress, StopSignal, apply_preset, plan
from gpso.scenario import Scenario
from gpso.store import Store

__all__ = ["finite_or_none", "run_job", "run_job_in_child"]


def finite_or_none(v: float) -> float | None:
    """JSON has no infinity: ∞ (infeasible) is sent as null."""
    return v if math.isfinite(v) else None


def run_job_in_child(
    job_id: str, db_url: str, threads: int, dem_folders: list[str], timeout_s: float
) -> None:
    """``run_job`` in a process of the local runner, which dies if the server dies."""
    die_with_parent()
    run_job(job_id, db_url, threads, dem_folders, timeout_s)


def _trial_executor(stack: ExitStack) -> Executor | None:
    """Inside a dask worker, the cluster's executor (a multi-trial job spreads its trials over
    the cluster); elsewhere None (a local process pool)."""
    try:
        from distributed import get_worker, worker_client

        get_worker()
    except (ImportError, ValueError):
        return None
    executor: Executor = stack.enter_context(worker_client()).get_executor()
    return executor


#: How often the watcher reads the job's cancel flag (s).
WATCH_S = 0.5


def _watch(jobs: Jobs, job_id: str, stop: StopSignal, timeout_s: float, done: Event) -> None:
    """Until ``done``: stop the plan when its cancel is requested or its time is up."""
    deadline = time.monotonic() + timeout_s
    while not done.wait(WATCH_S):
        if jobs.cancel_requested(job_id):
            stop.set("cancelled")
        elif jobs.finish_requested(job_id):
            stop.set("finished early by the operator", keep=True)
        elif time.monotonic() > deadline:
            stop.set(f"exceeded the wall-clock limit of {timeout_s:g} s (GPSO_JOB_TIMEOUT_S)")
        if stop.is_set():
            return


def run_job(
    job_id: str, db_url: str, threads: int, dem_folders: list[str], timeout_s: float
) -> None:
    """Run job ``job_id`` from the store at ``db_url`` with ``threads`` numba threads, finding
    DEMs in ``dem_folders``, for at most ``timeout_s``; progress and the end go through the
    lifecycle's transitions. A watcher thread reads the cancel flag every WATCH_S and sets the
    plan's StopSignal, which the kernels read: a job stops within about a second at any
    budget."""
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    store = Store(db_url)
    jobs = Jobs(store)
    try:
        job = jobs.get(job_id)
    except NotFound:  # deleted before it started
        store.dispose()
        return
    scenario = apply_preset(Scenario.model_validate(job.scenario), job.preset)
    scenario = scenario.model_copy(update={"trials": job.trials})
    leader: list[float | None] = []  # the leader's best cost per iteration

    def progress(p: OuterProgress) -> bool:
        if not p.midway:  # the first iteration's midway look is no iteration of the history
            leader.append(finite_or_none(p.leader_cost))
        costs = {"leader": finite_or_none(p.leader_cost)} | {
            k: finite_or_none(v) for k, v in p.follower_costs.items()
        }
        return jobs.record_progress(
            job_id,
            Progress(p.iteration, p.iterations, costs, leader, p.evaluations, p.paths, p.midway),
        )

    stop, done = StopSignal(), Event()
    watcher = Thread(target=_watch, args=(jobs, job_id, stop, timeout_s, done), daemon=True)
    watcher.start()
    try:
        folders = [Path(f) for f in dem_folders]
        with ExitStack() as stack:
            executor = _trial_executor(stack) if job.trials > 1 else None
            result = plan(
                scenario,
                job.algorithm,
                job.seed,
                progress,
                base_dir=folders,
                executor=executor,
                stop=stop,
            )
    except Cancelled:
        if stop.reason.startswith("exceeded"):
            jobs.finish(job_id, "failed", None, stop.reason)
        else:
            # leader[0] is the initial swarm's; the kernels stop mid-iteration too
            completed = max(len(leader) - 1, 0)
            reason = f"cancelled after {completed} outer iterations"
            if stop.keep:  # finished before any plan existed (or not a GPSO job)
                reason = "finished early before its first outer iteration: no plan to keep"
            jobs.finish(job_id, "cancelled", None, reason)
    except Exception as e:  # the job fails, the worker reports why
        jobs.finish(job_id, "failed", None, f"{type(e).__name__}: {e}")
    else:
        jobs.finish(job_id, "done", result.model_dump_json(), None)
    finally:
        done.set()
        watcher.join()
        store.dispose()
