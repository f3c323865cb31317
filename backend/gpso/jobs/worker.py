"""What runs inside a worker process: one plan job, start to finish.

The worker opens its own connection to the job store, writes one progress row and one event per
outer iteration, polls the job's cancel flag at the same moments (a cancelled job stops at its
next outer iteration and keeps its partial history), and stores the plan or the error. It asks
the kernel to kill it if the server dies (Linux ``PR_SET_PDEATHSIG``), so that a job re-queued
after a server crash never runs twice.
"""

from __future__ import annotations

import ctypes
import math
import signal
import sys
from concurrent.futures import Executor
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from gpso.jobs.store import JobRow, Store, now
from gpso.planner import Cancelled, OuterProgress, apply_preset, plan
from gpso.scenario import Scenario

__all__ = ["finite_or_none", "run_job", "run_job_in_child"]


def finite_or_none(v: float) -> float | None:
    """JSON has no infinity: ∞ (infeasible) is sent as null."""
    return v if math.isfinite(v) else None


def _die_with_parent() -> None:
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def run_job_in_child(job_id: str, db_url: str, threads: int, dem_folders: list[str]) -> None:
    """``run_job`` in a process of the local runner, which dies if the server dies."""
    _die_with_parent()
    run_job(job_id, db_url, threads, dem_folders)


def _trial_executor(stack: ExitStack) -> Executor | None:
    """Inside a dask worker, the cluster's executor (a multi-trial job spreads its trials over
    the cluster); elsewhere None (a local process pool)."""
    try:
        from distributed import get_worker, worker_client

        get_worker()
    except (ImportError, ValueError):
        return None
    return stack.enter_context(worker_client()).get_executor()


def run_job(job_id: str, db_url: str, threads: int, dem_folders: list[str]) -> None:
    """Run job ``job_id`` from the store at ``db_url`` with ``threads`` numba threads, finding
    DEMs in ``dem_folders``."""
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    store = Store(db_url)
    with store.session() as s:
        job = s.get(JobRow, job_id)
        if job is None:
            return
        scenario = Scenario.model_validate(job.scenario)
        algorithm, seed, trials, preset = job.algorithm, job.seed, job.trials, job.preset
    scenario = apply_preset(scenario, preset)  # type: ignore[arg-type]
    scenario = scenario.model_copy(update={"trials": trials})
    leader: list[float | None] = []

    def progress(p: OuterProgress) -> bool:
        leader.append(finite_or_none(p.leader_cost))
        costs = {"leader": finite_or_none(p.leader_cost)} | {
            k: finite_or_none(v) for k, v in p.follower_costs.items()
        }
        data: dict[str, Any] = {
            "iteration": p.iteration,
            "iterations": p.iterations,
            "best_costs": costs,
            "evaluations": p.evaluations,
        }
        with store.session() as s:
            row = s.get(JobRow, job_id)
            if row is None:  # deleted meanwhile
                return False
            row.iteration, row.iterations = p.iteration, p.iterations
            row.progress = min(1.0, (p.iteration + 1) / (p.iterations + 1))
            row.best_costs = costs
            row.history = {"leader": list(leader)}
            store.add_event(s, job_id, "progress", data)
            return not row.cancel_requested

    try:
        folders = [Path(f) for f in dem_folders]
        with ExitStack() as stack:
            executor = _trial_executor(stack) if trials > 1 else None
            result = plan(scenario, algorithm, seed, progress, base_dir=folders, executor=executor)  # type: ignore[arg-type]
    except Cancelled:
        _finish(store, job_id, "cancelled", None, f"cancelled at iteration {len(leader) - 1}")
    except Exception as e:  # the job fails, the worker reports why
        _finish(store, job_id, "failed", None, f"{type(e).__name__}: {e}")
    else:
        _finish(store, job_id, "done", result.model_dump_json(), None)
    finally:
        store.dispose()


def _finish(
    store: Store, job_id: str, status: str, plan_json: str | None, error: str | None
) -> None:
    with store.session() as s:
        row = s.get(JobRow, job_id)
        if row is None:
            return
        row.status, row.plan, row.error, row.finished_at = status, plan_json, error, now()
        if status == "done":
            row.progress = 1.0
        store.add_event(s, job_id, status, {"status": status, "error": error})
