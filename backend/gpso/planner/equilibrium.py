"""The followers' equilibrium at the plan: refined by best-response rounds, then measured.

Refinement (``refine``): the inner games of the outer loop run with the preset's small budget
and score each swarm's bests against opponents that have since moved, so the followers of the
leader's best path can be far from an equilibrium. After the outer loop, with the leader's path
fixed, every follower in turn plays a strong best response against the others' current paths,
round after round until none improves (``pso.equilibrium_rounds``; 0 keeps the paper's
Algorithm 1 output as is). A profile no follower can improve on is what a Nash equilibrium is.

A strong best response (``strong_response``) is two searches: one over the whole strategy
space (its starts seeded with the incumbent, the formation offset path, the straight line) and
one local, its swarms within ±``LOCAL_SPREAD`` of each variable's range around the incumbent.
A swarm over the whole bounds with one seeded particle finds a better route but polishes a
strategy slowly: in a grid of 32 the followers blocked by an obstacle from their offset path
gained 2–12 % in every one of 12 global rounds, and the local search found 39 % at once where
the global one found 8 % (docs/interpretation.md, "Equilibrium refinement").

A follower plays again only when its problem has changed: once its response found nothing
(gained less than ``REFINE_TOLERANCE``), it sits out the rounds until a UAV it is coupled to
moves (``_disturbed``): one of its formation partners (the edges its cost weighs), the leader it
keeps its slot from, itself (carried by a sub-leader), or a UAV whose path before or after the
move passed within ``NEAR_FACTOR`` × their separation need of its path or its formation slot.
Its cost depends on the others only through those terms, so the search it would play is the
one it has just lost. In the V of 64 of bench (f) a dozen followers still gain in each late
round; the other fifty sat through all of them.

Two rules keep the refinement's profile what the plan needs:
- a follower that switches route late (a gain ≥ ``SWITCH_GAIN`` in a round) gets its polishing
  rounds: the rounds are counted from the last such round, at most twice
  ``pso.equilibrium_rounds`` in all (``refine_rounds_bound``, which the work estimate counts);
- a round never turns a field-safe profile into one that is not: polished strategies hug the
  separation the optimiser checks, and the corners the autopilot cuts can then take the flown
  separation under it (the small triangle, seed 0: 1.97 m flown where 2.00 m was needed). The
  refinement asks the certificate's verdict after each round (``keeps_safe``) and ends with
  the last profile it called field-safe.

Measurement (``follower_gaps``): the ε of the ε-Nash gap.

For each follower, a best-response search with everyone else fixed at the plan looks for a
cheaper strategy; the gap is how much cheaper it found (≥ 0). The search has a fixed budget of
its own, the same whatever preset planned the plan (with the inner loop's budget a quick plan
would be measured by a search as weak as the one that made it, and its gap would read 0), so
the number means the same for every plan.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from gpso.planner.game import best_response
from gpso.planner.kernels.costs import uav_cost
from gpso.planner.kernels.rng import stream_seed
from gpso.planner.metrics import reported
from gpso.planner.problem import Problem
from gpso.safety.geometry import closest_approach
from gpso.scenario import Equilibrium, SwarmSettings

__all__ = [
    "GAP_METHOD",
    "GAP_SEARCH",
    "GAP_STARTS",
    "LOCAL_SPREAD",
    "NEAR_FACTOR",
    "REFINE_TOLERANCE",
    "RESPONSE_STARTS",
    "SWITCH_GAIN",
    "follower_gaps",
    "refine",
    "refine_rounds_bound",
    "strong_response",
]

#: One start of the search: the paper's inner budget (150 particles × 100 iterations).
GAP_SEARCH = SwarmSettings(particles=150, iterations=100)
#: Independent starts per follower and per search (run in parallel): 4× the paper's inner
#: budget over the whole bounds, as many again near the incumbent.
GAP_STARTS = 4
#: The local search's swarms: within ± this fraction of each variable's range around the
#: incumbent (``SwarmParams.spread``).
LOCAL_SPREAD = 0.05
GAP_METHOD = (
    f"best response of each follower with every other UAV fixed at the plan: single-player "
    f"SPSO, {GAP_STARTS} starts × {GAP_SEARCH.particles} particles × {GAP_SEARCH.iterations} "
    "iterations over the whole bounds, each start seeded with one of: the plan's strategy, the "
    "leader's path shifted by the formation offset, the straight line, and as many within "
    f"±{LOCAL_SPREAD:.0%} of each variable's range around the plan's strategy, whatever the "
    "preset; a sub-leader's followers keep their places relative to it; gap = cost at the "
    "plan − the best cost found"
)

#: Starts of one strong response (the refinement's and the measure's): both searches.
RESPONSE_STARTS = 2 * GAP_STARTS
#: A follower's best response replaces its strategy only if it is cheaper by this fraction (0.01 %).
REFINE_TOLERANCE = 1e-4
#: A gain of this fraction (1 %) in one response is a route switch: its polishing rounds follow.
SWITCH_GAIN = 0.01
#: A settled follower plays again once a UAV that moved passed within this many times their
#: separation need of its path or its slot (``_disturbed``): the reach of a move's effect on
#: its separation term, and as far again for where a freed follower would move to.
NEAR_FACTOR = 2.0


def strong_response(
    prob: Problem, n: int, x: npt.NDArray[np.float64], seed: int
) -> tuple[npt.NDArray[np.float64], float, int]:
    """UAV n's best response at ``x`` from the global and the local search (see the module's
    docstring), whichever is cheaper: the profile, n's cost there, the evaluations used."""
    wide = best_response(prob, n, x, GAP_SEARCH, seed, starts=GAP_STARTS)
    local_seed = int(stream_seed(seed, 11, n)) % 2**62  # streams of their own
    near = best_response(
        prob, n, x, GAP_SEARCH, local_seed, starts=GAP_STARTS, warm_spread=LOCAL_SPREAD
    )
    best = wide if wide[1] <= near[1] else near
    return best[0], best[1], wide[2] + near[2]


def refine_rounds_bound(rounds: int) -> int:
    """The most rounds ``refine`` plays for ``pso.equilibrium_rounds`` = ``rounds``."""
    return 2 * rounds


def refine(
    prob: Problem,
    x: npt.NDArray[np.float64],
    rounds: int,
    seed: int,
    keeps_safe: Callable[[npt.NDArray[np.float64]], bool] | None = None,
) -> tuple[npt.NDArray[np.float64], int]:
    """The profile ``x`` (S, 3K) after rounds of strong best responses of every UAV but the
    root (Gauss–Seidel: each plays against the others' newest paths), and the evaluations
    used. A follower whose last response found nothing sits out until it is disturbed (see
    the module's docstring). A round in which nobody improves ends it; so does the
    ``rounds``-th round after the last one with a route switch, or
    ``refine_rounds_bound(rounds)`` in all. Each response is never worse than the strategy it
    replaces, so constraints the plan kept stay kept; with
    ``keeps_safe`` (the certificate's verdict on a profile), a round that turns a field-safe
    profile into one that is not is undone, and the refinement ends there."""
    x = x.copy()
    root = prob.ids.index(prob.scenario.root().id)
    safe = keeps_safe is not None and keeps_safe(x)
    partners = _partners(prob)
    seen: dict[int, npt.NDArray[np.float64]] = {}  # the paths at a settled follower's last try
    evaluations = 0
    end = rounds
    r = 0
    while r < min(end, refine_rounds_bound(rounds)):
        before = x
        improved = False
        key = int(stream_seed(seed, 7, r)) % 2**62
        for n in range(prob.S):
            if n == root:
                continue
            pts, gnd = prob.decode_all(x)
            paths = _true_paths(pts, gnd)
            if n in seen and not _disturbed(prob, n, seen[n], paths, partners[n]):
                continue
            current = float(uav_cost(prob.arrays, n, pts, gnd))
            moved, best, ev = strong_response(prob, n, x, key)
            evaluations += ev
            seen.pop(n, None)
            if best < current - REFINE_TOLERANCE * abs(current):
                x = moved
                improved = True
                if best < current - SWITCH_GAIN * abs(current):
                    end = max(end, r + 1 + rounds)
            else:
                seen[n] = paths
        if not improved:
            break
        if safe and keeps_safe is not None and not keeps_safe(x):
            return before, evaluations
        r += 1
    return x, evaluations


def _partners(prob: Problem) -> list[frozenset[int]]:
    """Per UAV n, the UAVs its formation term couples it to: the other end of every edge that
    n's cost weighs (``mu[n, e]`` ≠ 0), and its own leader (whose path its slot follows)."""
    P = prob.arrays
    out = []
    for n, uav in enumerate(prob.scenario.uavs):
        ends = {int(o) for e, (a, b) in enumerate(P.edges) if P.mu[n, e] != 0.0 for o in (a, b)}
        if uav.leader is not None:
            ends.add(prob.ids.index(uav.leader))
        out.append(frozenset(ends - {n}))
    return out


def _true_paths(
    pts: npt.NDArray[np.float64], gnd: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """(S, K+2, 3): every UAV's waypoints at true altitude (ground + z_agl)."""
    out = pts.copy()
    out[:, :, 2] += gnd
    return out


def _disturbed(
    prob: Problem,
    n: int,
    seen: npt.NDArray[np.float64],
    now: npt.NDArray[np.float64],
    partners: frozenset[int],
) -> bool:
    """Whether follower n's problem may have changed between the true paths ``seen`` (S, K+2, 3)
    at its last response and ``now``: it moved itself, a partner moved, or a UAV that moved
    passed, before or after, within ``NEAR_FACTOR`` × their separation need of n's path or of
    n's formation slot (its leader's path shifted by the formation offset)."""
    moved = np.flatnonzero((seen != now).any(axis=(1, 2)))
    if moved.size == 0:
        return False
    if n in moved or partners.intersection(moved.tolist()):
        return True
    reach = NEAR_FACTOR * prob.arrays.separation[n, moved]
    mine = [now[n]]
    leader = prob.scenario.uavs[n].leader
    if leader is not None:
        m = prob.ids.index(leader)
        mine.append(now[m] + (prob.arrays.ref[n] - prob.arrays.ref[m]))
    return any(
        bool((closest_approach(own, paths[moved])[0].min(axis=1) < reach).any())
        for own in mine
        for paths in (seen, now)
    )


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
        _, br_cost, ev = strong_response(prob, n, x, seed)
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
