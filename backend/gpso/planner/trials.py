"""Multi-trial runs (the paper's Fig. 7): one plan per seed, in parallel processes.

Each worker process runs its trials on one core (numba threads = 1), so N trials keep every core
busy without oversubscription. Workers are spawned, not forked: forking a process whose numba
thread pool is running can deadlock.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from contextlib import ExitStack
from typing import NoReturn

from gpso.core.procs import die_with_parent
from gpso.core.types import Algorithm
from gpso.planner.game import Cancelled, OuterProgress, ProgressCallback, StopSignal
from gpso.planner.single import plan_seed
from gpso.scenario import Plan, Scenario, TrialResult
from gpso.terrain import DemFolders

__all__ = ["run_trials"]


def _init_worker() -> None:
    import numba

    die_with_parent()
    numba.set_num_threads(1)


def _one(scenario: Scenario, algorithm: Algorithm, seed: int, base_dir: DemFolders) -> Plan:
    return plan_seed(scenario.model_copy(update={"trials": 1}), algorithm, seed, base_dir=base_dir)


def summarize(p: Plan) -> TrialResult:
    """A trial's final costs and feasibility."""
    return TrialResult(
        seed=p.seed,
        feasible=p.feasible,
        costs={u.id: u.cost for u in p.uavs},
        total_length_m=p.metrics.total_length_m,
    )


def run_trials(
    scenario: Scenario,
    algorithm: Algorithm,
    seed: int,
    progress: ProgressCallback | None,
    *,
    base_dir: DemFolders = None,
    executor: Executor | None = None,
    stop: StopSignal | None = None,
) -> Plan:
    """Plan seeds seed .. seed + trials − 1; the first seed's plan, with all trials attached.

    Trials run on ``executor`` (e.g. a dask cluster's, ``Client.get_executor()``), by default
    on a local pool of one process per core. Raises Cancelled if ``progress`` or ``stop`` asks
    to stop (running trials are ended with their processes).
    """
    seeds = [seed + i for i in range(scenario.trials)]
    with ExitStack() as stack:
        if executor is None:
            workers = min(os.cpu_count() or 1, len(seeds))
            ctx = multiprocessing.get_context("spawn")
            executor = stack.enter_context(
                ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker)
            )
        plans = _collect(executor, scenario, algorithm, seeds, base_dir, progress, stop)
    trials = [summarize(plans[s]) for s in seeds]
    return plans[seed].model_copy(update={"trials": trials})


def _collect(
    executor: Executor,
    scenario: Scenario,
    algorithm: Algorithm,
    seeds: list[int],
    base_dir: DemFolders,
    progress: ProgressCallback | None,
    stop: StopSignal | None,
) -> dict[int, Plan]:
    futures = [executor.submit(_one, scenario, algorithm, s, base_dir) for s in seeds]
    plans: dict[int, Plan] = {}
    pending = set(futures)
    while pending:
        # Trials run in other processes, where the job's StopSignal cannot reach: it is polled
        # here, and a stop ends the running trials with their processes.
        finished, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
        for fut in finished:
            p = fut.result()
            plans[p.seed] = p
            event = OuterProgress(len(plans), len(seeds), p.root.cost, {}, 0)
            if progress is not None and progress(event) is False:
                _abandon(executor, futures)
        if stop is not None and stop.is_set():
            _abandon(executor, futures)
    return plans


def _abandon(executor: Executor, futures: list[Future[Plan]]) -> NoReturn:
    """Cancel what has not started and end the processes running the rest."""
    for f in futures:
        f.cancel()
    # ProcessPoolExecutor has no public way to end running workers before Python 3.14
    # (terminate_workers); a dask executor's tasks are cancelled above.
    for process in getattr(executor, "_processes", {}).values():
        process.terminate()
    raise Cancelled(None)
