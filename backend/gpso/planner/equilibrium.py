"""The followers' equilibrium at the plan: refined by best-response rounds, then measured.

Refinement (``refine``): the inner games of the outer loop run with the preset's small budget
and score each swarm's bests against opponents that have since moved, so the followers of the
leader's best path can be far from an equilibrium. After the outer loop, with the leader's path
fixed, every follower in turn plays a strong best response against the others' current paths,
round after round until none improves (``pso.equilibrium_rounds``; 0 keeps the paper's
Algorithm 1 output as is). A profile no follower can improve on is what a Nash equilibrium is.

Measurement (``follower_gaps``): the ε of the ε-Nash gap.

For each follower, a best-response search with everyone else fixed at the plan looks for a
cheaper strategy; the gap is how much cheaper it found (≥ 0). The search has a fixed budget of
its own, the same whatever preset planned the plan (with the inner loop's budget a quick plan
would be measured by a search as weak as the one that made it, and its gap would read 0), so
the number means the same for every plan.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from gpso.planner.game import best_response
from gpso.planner.kernels.costs import uav_cost
from gpso.planner.kernels.rng import stream_seed
from gpso.planner.metrics import reported
from gpso.planner.problem import Problem
from gpso.scenario import Equilibrium, SwarmSettings

__all__ = [
    "GAP_METHOD",
    "GAP_SEARCH",
    "GAP_STARTS",
    "REFINE_STARTS",
    "REFINE_TOLERANCE",
    "follower_gaps",
    "refine",
]

#: One start of the search: the paper's inner budget (150 particles × 100 iterations).
GAP_SEARCH = SwarmSettings(particles=150, iterations=100)
#: Independent starts per follower (run in parallel): 4× the paper's inner budget in all.
GAP_STARTS = 4
GAP_METHOD = (
    f"best response of each follower with every other UAV fixed at the plan: single-player "
    f"SPSO, {GAP_STARTS} starts × {GAP_SEARCH.particles} particles × {GAP_SEARCH.iterations} "
    "iterations whatever the preset, each start seeded with one of: the plan's strategy, the "
    "leader's path shifted by the formation offset, the straight line; a sub-leader's followers "
    "keep their places relative to it; gap = cost at the plan − the best cost found"
)


#: Starts of each refining best response: as many as the measuring search, on other streams.
REFINE_STARTS = GAP_STARTS
#: A follower's best response replaces its strategy only if it is cheaper by this fraction (0.01 %).
REFINE_TOLERANCE = 1e-4


def refine(
    prob: Problem, x: npt.NDArray[np.float64], rounds: int, seed: int
) -> tuple[npt.NDArray[np.float64], int]:
    """The profile ``x`` (S, 3K) after up to ``rounds`` rounds of best responses of every UAV
    but the root (Gauss–Seidel: each plays against the others' newest paths), and the
    evaluations used. A round in which nobody improves ends it; each response is never worse
    than the strategy it replaces, so constraints the plan kept stay kept."""
    x = x.copy()
    root = prob.ids.index(prob.scenario.root().id)
    evaluations = 0
    for r in range(rounds):
        improved = False
        key = int(stream_seed(seed, 7, r)) % 2**62
        for n in range(prob.S):
            if n == root:
                continue
            pts, gnd = prob.decode_all(x)
            current = float(uav_cost(prob.arrays, n, pts, gnd))
            moved, best, ev = best_response(prob, n, x, GAP_SEARCH, key, starts=REFINE_STARTS)
            evaluations += ev
            if best < current - REFINE_TOLERANCE * abs(current):
                x = moved
                improved = True
        if not improved:
            break
    return x, evaluations


def follower_gaps(prob: Problem, x: npt.NDArray[np.float64], seed: int) -> tuple[Equilibrium, int]:
    """Every follower's gap at the profile ``x`` (S, 3K) and the evaluations it took; the
    leader's profit is left empty for the caller."""
    pts, gnd = prob.decode_all(x)
    root = prob.ids.index(prob.scenario.root().id)
    gaps: dict[str, float] = {}
    relative: dict[str, float] = {}
    evaluations = 0
    for n in range(prob.S):
        if n == root:
            continue
        _, br_cost, ev = best_response(prob, n, x, GAP_SEARCH, seed, starts=GAP_STARTS)
        evaluations += ev
        incumbent, best = reported(uav_cost(prob.arrays, n, pts, gnd)), reported(br_cost)
        gap = max(0.0, incumbent - best) if best < math.inf else 0.0
        gaps[prob.ids[n]] = gap
        relative[prob.ids[n]] = gap / incumbent if 0.0 < incumbent < math.inf else 0.0
    layers: dict[int, float] = {}
    for uid, share in relative.items():
        layer = prob.scenario.layer(uid)
        layers[layer] = max(layers.get(layer, 0.0), share)
    return Equilibrium(
        follower_gaps=gaps,
        relative_gaps=relative,
        layer_gaps=dict(sorted(layers.items())),
        method=GAP_METHOD,
        leader_profit=[],
    ), evaluations
