"""One seed's plan: the Stackelberg–Nash game (or a baseline), then Algorithm 4's speeds, the
safety certificate and the metrics, assembled into a ``Plan``."""

from __future__ import annotations

import time
from itertools import pairwise

import numpy as np
import numpy.typing as npt

from gpso.core.types import Algorithm
from gpso.planner.baselines import BaselineResult, independent, rigid, spso, stag_hunt
from gpso.planner.equilibrium import follower_gaps, refine
from gpso.planner.game import Cancelled, ProgressCallback, StopSignal, solve_game
from gpso.planner.kernels.costs import cost_terms, uav_cost
from gpso.planner.metrics import ffi, last_improvement, reported, settled_iteration
from gpso.planner.problem import Problem, build_problem
from gpso.planner.speeds import segment_lengths, speed_profiles
from gpso.safety import TimedPaths, certify, field_safe
from gpso.scenario import Equilibrium, History, Metrics, Plan, Scenario, UavPlan
from gpso.terrain import DemFolders, load_height_grid
from gpso.terrain.fingerprint import fingerprint

__all__ = ["plan_seed"]

Array = npt.NDArray[np.float64]


def plan_seed(
    scenario: Scenario,
    algorithm: Algorithm,
    seed: int,
    progress: ProgressCallback | None = None,
    *,
    base_dir: DemFolders = None,
    stop: StopSignal | None = None,
) -> Plan:
    """One seed's plan of ``scenario`` (its ``trials`` not read): the game or a baseline, then
    the speeds, the certificate and the metrics assembled into a Plan."""
    grid = load_height_grid(scenario, base_dir)
    started = time.perf_counter()
    flag = None if stop is None else stop.flag
    prob = build_problem(scenario, grid, stop=flag)
    if algorithm == "gpso":
        return _plan_gpso(prob, seed, progress, started, stop)
    runner = {"rigid": rigid, "independent": independent, "stag-hunt": stag_hunt, "spso": spso}[
        algorithm
    ]
    result = runner(scenario, grid, seed, progress, flag)
    return _plan_baseline(prob, algorithm, seed, result, started)


def _plan_gpso(
    prob: Problem,
    seed: int,
    progress: ProgressCallback | None,
    started: float,
    stop: StopSignal | None,
) -> Plan:
    """GPSO's plan. Finished early with ``stop.keep`` (the operator's "finish now"): the best
    profile so far, certified like any plan, without the refinement rounds and the gap search
    (they would take the seconds the operator just declined to wait)."""
    sc = prob.scenario
    try:
        game = solve_game(
            prob,
            sc.pso.outer,
            sc.pso.inner,
            seed=seed,
            warm_start=sc.pso.warm_start,
            warm_spread=sc.pso.warm_spread,
            progress=progress,
        )
    except Cancelled as cancelled:
        if not (stop is not None and stop.keep) or cancelled.partial is None:
            raise
        game = cancelled.partial
    if not prob.arrays.stop[0]:
        x, refining = refine(
            prob, game.x, sc.pso.equilibrium_rounds, seed, keeps_safe=lambda x: _safe(prob, x)
        )
    if not prob.arrays.stop[0]:
        equilibrium, _ = follower_gaps(prob, x, seed)
    if prob.arrays.stop[0]:  # stopped in the game or after it: what the game found, as it is
        if not (stop is not None and stop.keep):
            raise Cancelled(None)
        x, refining = game.x, 0
        equilibrium = Equilibrium(
            follower_gaps={}, leader_profit=[], method="not measured: the job was finished early"
        )
    pts, gnd = prob.decode_all(x)
    history = History(
        leader=game.leader_history,
        followers=game.follower_history,
        inner=game.inner_history,
    )
    h = game.leader_history
    leader_profit = [0.0] + [a - b if b < a else 0.0 for a, b in pairwise(h)]
    inner_iter = last_improvement(list(game.inner_history.values()))
    result = _assemble(
        prob,
        "gpso",
        seed,
        pts,
        gnd,
        history,
        equilibrium.model_copy(update={"leader_profit": leader_profit}),
        game.evaluations + refining,
        started,
        game.leader_improved_at,
        inner_iter,
    )
    if prob.arrays.stop[0]:
        result.metrics.stopped_early_at = max(len(h) - 1, 0)
    return result


def _safe(prob: Problem, x: Array) -> bool:
    """What the plan's certificate would call the profile ``x`` flown at Algorithm 4's leg
    times: field-safe or not."""
    pts, gnd = prob.decode_all(x)
    times, _ = speed_profiles(segment_lengths(pts, gnd), prob.scenario.nu_ref_mps)
    return field_safe(prob.scenario, TimedPaths(prob.ids, pts, gnd, times), prob.grid)


def _plan_baseline(
    prob: Problem, algorithm: Algorithm, seed: int, result: BaselineResult, started: float
) -> Plan:
    runs = result.runs
    first = next(iter(runs.values()))
    history = History(
        leader=first.leader_history,
        followers={k: r.leader_history for k, r in runs.items()} if len(runs) > 1 else {},
        inner={},
    )
    return _assemble(
        prob,
        algorithm,
        seed,
        result.pts,
        result.gnd,
        history,
        Equilibrium(follower_gaps={}, leader_profit=[]),
        result.evaluations,
        started,
        max(r.leader_improved_at for r in runs.values()),
        None,
    )


def _assemble(
    prob: Problem,
    algorithm: Algorithm,
    seed: int,
    pts: Array,
    gnd: Array,
    history: History,
    equilibrium: Equilibrium,
    evaluations: int,
    started: float,
    leader_iter: int | None,
    inner_iter: int | None,
) -> Plan:
    sc = prob.scenario
    lengths = segment_lengths(pts, gnd)
    times, speeds = speed_profiles(lengths, sc.nu_ref_mps)
    certificate = certify(sc, TimedPaths(prob.ids, pts, gnd, times), prob.grid)
    checks = {c.constraint: c for c in certificate.checks}
    ffis = ffi(sc, pts)
    terms = np.empty(5)
    uavs = []
    for n, u in enumerate(sc.uavs):
        cost = reported(uav_cost(prob.arrays, n, pts, gnd))
        cost_terms(prob.arrays, n, pts, gnd, terms)
        uavs.append(
            UavPlan(
                id=u.id,
                role=u.role,
                leader=u.leader,
                waypoints=[tuple(p) for p in pts[n].tolist()],
                ground=gnd[n].tolist(),
                segment_speeds=speeds[n].tolist(),
                length_m=float(lengths[n].sum()),
                cost=cost,
                cost_terms=tuple(terms.tolist()),
                feasible=bool(np.isfinite(cost)),
                ffi=ffis[u.id],
            )
        )
    gaps = equilibrium.follower_gaps
    metrics = Metrics(
        total_length_m=float(lengths.sum()),
        min_obstacle_clearance_m=checks["obstacle_clearance"].value_m,
        min_separation_m=checks["separation"].value_m,
        min_agl_m=float(checks["terrain_clearance"].value_m or 0.0),
        max_ffi=max((max(v) for v in ffis.values()), default=0.0),
        ffi=ffis,
        nash_gap=max(gaps.values()) if gaps else None,
        nash_gap_relative=max(equilibrium.relative_gaps.values(), default=None),
        evaluations=evaluations,
        wall_s=time.perf_counter() - started,
        leader_convergence_iteration=leader_iter,
        follower_convergence_iteration=inner_iter,
        leader_settled_iteration=settled_iteration(history.leader),
        follower_settled_iteration=max(
            (t for h in history.inner.values() if (t := settled_iteration(h)) is not None),
            default=None,
        ),
    )
    optimised = all(u.feasible for u in uavs)
    return Plan(
        scenario=sc,
        algorithm=algorithm,
        seed=seed,
        feasible=optimised and (sc.safety.mode == "paper" or certificate.field_safe),
        certificate=certificate,
        uavs=uavs,
        segment_times=times.tolist(),
        metrics=metrics,
        history=history,
        equilibrium=equilibrium,
        fingerprint=fingerprint(sc, prob.grid),
    )
