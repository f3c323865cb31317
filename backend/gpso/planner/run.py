"""The planner's entry point: ``plan(scenario, algorithm, seed, progress) -> Plan``.

Pure computation, no I/O except reading the scenario's DEM. ``progress`` is called after every
outer iteration (never inside a kernel) with an ``OuterProgress``; returning False cancels, and
``Cancelled`` is raised with the partial result. A scenario with ``trials > 1`` plans its seeds
in parallel (``gpso.planner.trials``); one seed's plan is ``gpso.planner.single.plan_seed``.
"""

from __future__ import annotations

from concurrent.futures import Executor

from gpso.core.types import Algorithm
from gpso.planner.game import ProgressCallback, StopSignal
from gpso.planner.single import plan_seed
from gpso.planner.trials import run_trials
from gpso.scenario import Plan, Scenario
from gpso.terrain import DemFolders

__all__ = ["plan"]


def plan(
    scenario: Scenario,
    algorithm: Algorithm = "gpso",
    seed: int | None = None,
    progress: ProgressCallback | None = None,
    *,
    base_dir: DemFolders = None,
    executor: Executor | None = None,
    stop: StopSignal | None = None,
) -> Plan:
    """Plan ``scenario`` with ``algorithm`` (seed: the scenario's unless given).

    With ``scenario.trials > 1`` the seeds seed, seed+1, ... run in parallel, in local processes
    or on ``executor``; the plan returned is the first seed's, with every trial's final costs
    attached. Raises Cancelled when ``progress`` returns False or ``stop`` is set (from another
    thread: the kernels read it, so the plan stops within about one inner iteration).
    """
    seed = scenario.seed if seed is None else seed
    if scenario.trials > 1:
        return run_trials(
            scenario, algorithm, seed, progress, base_dir=base_dir, executor=executor, stop=stop
        )
    return plan_seed(scenario, algorithm, seed, progress, base_dir=base_dir, stop=stop)
