"""Multi-trial runs (the paper's Fig. 7): one plan per seed, in parallel processes.

Each worker process runs its trials on one core (numba threads = 1), so N trials keep every core
busy without oversubscription. Workers are spawned, not forked: forking a process whose numba
thread pool is running can deadlock.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

from gpso.planner.game import OuterProgress, ProgressCallback
from gpso.scenario import Algorithm, Plan, Scenario, TrialResult
from gpso.terrain import DemFolders

__all__ = ["run_trials"]


def _init_worker() -> None:
    import numba

    numba.set_num_threads(1)


def _one(scenario: Scenario, algorithm: Algorithm, seed: int, base_dir: DemFolders) -> Plan:
    from gpso.planner import plan

    return plan(scenario.model_copy(update={"trials": 1}), algorithm, seed, base_dir=base_dir)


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
    workers: int | None = None,
) -> Plan:
    """Plan seeds seed .. seed + trials − 1; the first seed's plan, with all trials attached."""
    seeds = [seed + i for i in range(scenario.trials)]
    workers = min(workers or os.cpu_count() or 1, len(seeds))
    plans: dict[int, Plan] = {}
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker) as pool:
        futures = [pool.submit(_one, scenario, algorithm, s, base_dir) for s in seeds]
        for done, fut in enumerate(as_completed(futures), start=1):
            p = fut.result()
            plans[p.seed] = p
            if progress is not None:
                event = OuterProgress(done, len(seeds), p.uavs[0].cost, {}, 0)
                if progress(event) is False:
                    for f in futures:
                        f.cancel()
                    break
    first = plans.get(seed) or _one(scenario, algorithm, seed, base_dir)
    trials = [summarize(plans[s]) for s in seeds if s in plans]
    return first.model_copy(update={"trials": trials})
