"""The comparison planners, all single-UAV SPSO runs of the same kernels.

- ``spso``: the authors' SPSO for a one-UAV scenario.
- ``independent``: each UAV planned alone, without the formation term (and so without the
  inter-UAV separation check that belongs to it).
- ``rigid``: the formation as a rigid body (section IV.B): a virtual UAV at the centroid is
  planned by SPSO with every obstacle inflated by the formation's radius (the largest horizontal
  offset of a UAV from the centroid of the reference shape); each UAV flies the centroid's path
  at its fixed offset. The virtual UAV's body is the largest UAV body, and J3 adds d_s on top.
- ``stag-hunt``: the paper's distributed comparison of section IV.A (Figs. 5b, 6b), in our
  reading: every UAV, the leader included, is one player of a single simultaneous game (no
  hierarchy), each minimising its own cost (eq. 1 with its role's weights and its own formation
  edges) by its own swarm against the others' current bests. The paper cites the method (its
  refs. 31-32: a stag hunt in which each UAV either cooperates, keeping the formation, or goes
  alone, solved by PSO for the payoff-dominant equilibrium) without giving it; the
  payoff-dominant equilibrium is the one in which every UAV cooperates, which is the game
  played here (docs/interpretation.md, "Stag Hunt").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gpso.planner.game import GameResult, OuterProgress, ProgressCallback, solve_game
from gpso.planner.kernels.costs import BIG
from gpso.planner.kernels.nash import Game, equilibria, nash_batch
from gpso.planner.kernels.rng import stream_seed
from gpso.planner.metrics import last_improvement
from gpso.planner.problem import build_problem, swarm_params
from gpso.scenario import AltitudeBand, Formation, Obstacle, Scenario
from gpso.terrain import HeightGrid

__all__ = ["BaselineResult", "independent", "rigid", "spso", "stag_hunt"]

Array = npt.NDArray[np.float64]


@dataclass
class BaselineResult:
    """Waypoints (S, K+2, 3) and ground (S, K+2) of every UAV, with the runs' histories."""

    pts: Array
    gnd: Array
    runs: dict[str, GameResult]

    @property
    def evaluations(self) -> int:
        return sum(r.evaluations for r in self.runs.values())


def _solo(scenario: Scenario, n: int, *, formation_weight: bool) -> Scenario:
    """UAV n alone, as the top leader of a one-UAV scenario (its weights kept)."""
    uav = scenario.uavs[n]
    w = scenario.weights_of(uav)
    if not formation_weight:
        w = w.model_copy(update={"formation": 0.0})
    solo = uav.model_copy(
        update={"leader": None, "role": "leader", "edge_weights": [], "weights": w}
    )
    return scenario.model_copy(update={"uavs": [solo], "formation": Formation()})


def _run_single(
    scenario: Scenario,
    grid: HeightGrid,
    seed: int,
    progress: ProgressCallback | None,
    stop: npt.NDArray[np.int64] | None,
) -> tuple[GameResult, Array, Array]:
    prob = build_problem(scenario, grid, stop=stop)
    s = scenario.pso.outer
    result = solve_game(prob, s, scenario.pso.inner, seed=seed, progress=progress)
    pts, gnd = prob.decode_all(result.x)
    return result, pts, gnd


def spso(
    scenario: Scenario,
    grid: HeightGrid,
    seed: int,
    progress: ProgressCallback | None = None,
    stop: npt.NDArray[np.int64] | None = None,
) -> BaselineResult:
    """Single-UAV SPSO; the scenario must have exactly one UAV."""
    if len(scenario.uavs) != 1:
        raise ValueError(
            f"algorithm 'spso' plans one UAV; this scenario has {len(scenario.uavs)} "
            "(use 'independent' to plan each UAV alone)"
        )
    result, pts, gnd = _run_single(scenario, grid, seed, progress, stop)
    return BaselineResult(pts, gnd, {scenario.uavs[0].id: result})


def _offset_progress(
    progress: ProgressCallback | None, offset: int, total: int
) -> Callable[[OuterProgress], bool | None] | None:
    if progress is None:
        return None

    def relay(p: OuterProgress) -> bool | None:
        return progress(
            OuterProgress(offset + p.iteration, total, p.leader_cost, {}, p.evaluations)
        )

    return relay


def independent(
    scenario: Scenario,
    grid: HeightGrid,
    seed: int,
    progress: ProgressCallback | None = None,
    stop: npt.NDArray[np.int64] | None = None,
) -> BaselineResult:
    """Each UAV planned alone by SPSO, without the formation term."""
    S, K = len(scenario.uavs), scenario.waypoints
    iters = scenario.pso.outer.iterations + 1
    pts, gnd = np.zeros((S, K + 2, 3)), np.zeros((S, K + 2))
    runs = {}
    for n, uav in enumerate(scenario.uavs):
        relay = _offset_progress(progress, n * iters, S * iters)
        result, p, g = _run_single(
            _solo(scenario, n, formation_weight=False), grid, seed + n, relay, stop
        )
        pts[n], gnd[n] = p[0], g[0]
        runs[uav.id] = result
    return BaselineResult(pts, gnd, runs)


def formation_offsets(scenario: Scenario) -> Array:
    """Each UAV's offset (S, 3) from the centroid of the reference shape."""
    ref = np.array([scenario.reference_of(u) for u in scenario.uavs], dtype=np.float64)
    offsets: Array = ref - ref.mean(axis=0)
    return offsets


def rigid(
    scenario: Scenario,
    grid: HeightGrid,
    seed: int,
    progress: ProgressCallback | None = None,
    stop: npt.NDArray[np.int64] | None = None,
) -> BaselineResult:
    """The formation as a rigid body around a virtual centroid UAV."""
    offsets = formation_offsets(scenario)
    radius = float(np.hypot(offsets[:, 0], offsets[:, 1]).max())
    starts = np.array([u.start for u in scenario.uavs]).mean(axis=0)
    targets = np.array([u.target for u in scenario.uavs]).mean(axis=0)
    band = scenario.altitude
    lo, hi = band.h_min_m - offsets[:, 2].min(), band.h_max_m - offsets[:, 2].max()
    if not hi > lo:
        raise ValueError("the rigid formation's height offsets do not fit in the altitude band")
    root = scenario.root()
    centroid = root.model_copy(
        update={
            "id": "centroid",
            "start": tuple(starts),
            "target": tuple(targets),
            "body_radius_m": max(u.body_radius_m for u in scenario.uavs),
            "weights": scenario.weights_of(root).model_copy(update={"formation": 0.0}),
            "edge_weights": [],
        }
    )
    # model_copy skips validation on purpose: the centroid may well start inside an inflated
    # obstacle, which the cost then reports as infeasible instead of refusing the scenario.
    virtual = scenario.model_copy(
        update={
            "uavs": [centroid],
            "formation": Formation(),
            "altitude": AltitudeBand.model_construct(h_min_m=lo, h_max_m=hi),
            "obstacles": [
                Obstacle.model_construct(name=o.name, x=o.x, y=o.y, radius_m=o.radius_m + radius)
                for o in scenario.obstacles
            ],
        }
    )
    result, cpts, _ = _run_single(virtual, grid, seed, progress, stop)
    S, K = len(scenario.uavs), scenario.waypoints
    pts = np.zeros((S, K + 2, 3))
    for n, uav in enumerate(scenario.uavs):
        pts[n, 0], pts[n, K + 1] = uav.start, uav.target
        pts[n, 1 : K + 1] = cpts[0, 1 : K + 1] + offsets[n]
    gnd = grid.sample(pts[..., 0], pts[..., 1])
    return BaselineResult(pts, gnd, {"centroid": result})


def stag_hunt(
    scenario: Scenario,
    grid: HeightGrid,
    seed: int,
    progress: ProgressCallback | None = None,
    stop: npt.NDArray[np.int64] | None = None,
) -> BaselineResult:
    """Every UAV a player of one simultaneous game (the Nash kernel with no parent), each with
    a swarm of ``pso.outer``'s size and iterations, seeded on nothing but the straight line;
    each UAV's run history is its best cost per iteration."""
    prob = build_problem(scenario, grid, stop=stop)
    S, D = prob.S, prob.straight.shape[1]
    swarm = scenario.pso.outer
    pts, gnd = prob.decode_all(prob.straight)
    game = Game(
        players=np.arange(S, dtype=np.int64),
        parent=-1,
        leaders=prob.leaders,
        base_pts=pts,
        base_gnd=gnd,
        parent_x=np.empty((1, D)),
        warm=np.empty((1, S, D)),
        use_warm=False,
        straight=prob.straight,
        seeds=np.array([stream_seed(seed, 11, 0)], dtype=np.uint64),
    )
    out = equilibria(1, S, D, swarm.iterations)
    nash_batch(prob.arrays, prob.arrays, game, swarm_params(swarm), out)
    x = out.x[0]
    ran = int(out.iterations[0])
    hist = out.history
    costs = np.where(hist[0, :, : ran + 1] >= BIG, np.inf, hist[0, :, : ran + 1])
    if progress is not None:
        root = prob.ids.index(scenario.root().id)
        progress(
            OuterProgress(
                ran, swarm.iterations, float(costs[root, -1]), {}, int(out.evaluations[0])
            )
        )
    each = swarm.particles * (ran + 1)
    runs = {
        uav.id: GameResult(
            x=x,
            leader_history=costs[n].tolist(),
            leader_improved_at=last_improvement([costs[n].tolist()]) or 0,
            evaluations=int(out.evaluations[0]) - each * (S - 1) if n == 0 else each,
        )
        for n, uav in enumerate(scenario.uavs)
    }
    pts, gnd = prob.decode_all(x)
    return BaselineResult(pts, gnd, runs)
