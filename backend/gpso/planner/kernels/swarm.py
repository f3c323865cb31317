"""PSO (eq. 20-21) on one swarm, in structure-of-arrays layout so the loops vectorise.

Arrays: pos, vel, pbest (D, N) — coordinate d of particle i at [d, i]; pbest_cost (N,);
gbest, lo, hi, vmax (D,). The update is synchronous: all particles move, then all are scored,
then the bests are updated, so a swarm's result does not depend on the order its particles are
scored in. Random numbers are counter-based (``rng.uniform``): ``key`` names the swarm and the
iteration, the counter the coordinate.

A swarm whose every particle is infeasible has no attractor (∞ never improves), so instead of
stepping it is drawn afresh (``swarm_init``) until one particle is feasible; the authors' SPSO
code does the same at start-up. Each redraw uses one iteration of the budget.
"""

from typing import NamedTuple

import numpy as np

from gpso.core.jit import kernel
from gpso.planner.kernels.geometry import clamp
from gpso.planner.kernels.rng import STEP, counter, pair_at, uniform


class SwarmParams(NamedTuple):
    """One swarm's settings as the kernels read them: ``SwarmSettings``
    (``problem.swarm_params``) and the warm start's spread."""

    particles: int
    iterations: int
    c1: float
    c2: float
    #: w at the first iteration; multiplied by ``damping`` after each.
    inertia: float
    damping: float
    #: |V| ≤ velocity_limit × the bounds' range, per coordinate.
    velocity_limit: float
    #: Iterations without improvement (by more than ``tolerance`` of the best) that end the
    #: game; 0: never.
    patience: int
    tolerance: float
    #: A warm-started swarm's other particles within ± spread × the range of its start (0: the
    #: whole bounds; ``PsoSettings.warm_spread``).
    spread: float


@kernel
def swarm_init(pos, vel, lo, hi, key):
    """Uniform positions inside the bounds, zero velocities."""
    D, N = pos.shape
    for d in range(D):
        base = np.uint64(d * N)
        for i in range(N):
            pos[d, i] = lo[d] + uniform(key, base + np.uint64(i)) * (hi[d] - lo[d])
            vel[d, i] = 0.0


@kernel
def swarm_init_near(pos, vel, lo, hi, centre, spread, key):
    """Positions uniform inside the box of ± ``spread`` × the range around ``centre``, clipped
    to the bounds, zero velocities: a warm-started swarm that searches near its last answer.
    The same random numbers as ``swarm_init`` with the same key.

    Parameters: ``pos``, ``vel`` (D, N) out; ``lo``, ``hi``, ``centre`` (D,); ``spread`` a fraction
    of each coordinate's range; ``key`` the random stream.
    """
    D, N = pos.shape
    for d in range(D):
        base = np.uint64(d * N)
        half = spread * (hi[d] - lo[d])
        a = max(lo[d], centre[d] - half)
        b = min(hi[d], centre[d] + half)
        for i in range(N):
            pos[d, i] = a + uniform(key, base + np.uint64(i)) * (b - a)
            vel[d, i] = 0.0


@kernel
def swarm_step(pos, vel, pbest, gbest, lo, hi, vmax, w, c1, c2, key):
    """V ← wV + c1 r1 (Q_i − X) + c2 r2 (Q_g − X), |V| ≤ vmax; X ← X + V.

    A coordinate that leaves its bounds is clamped and its velocity reversed (the authors'
    "mirroring"), so the particle heads back inside on the next step.

    Parameters: ``pos``, ``vel`` (D, N) in and out; ``pbest`` (D, N) the personal bests Q_i;
    ``gbest`` (D,) the swarm's best Q_g; ``lo``, ``hi``, ``vmax`` (D,); ``w`` the inertia; ``c1``,
    ``c2`` the acceleration coefficients; ``key`` the random stream of this swarm and iteration.
    """
    D, N = pos.shape
    for d in range(D):
        c = counter(key, np.uint64(d * N))  # draw d·N + i is c + i·STEP: added, not multiplied
        lo_d = lo[d]
        hi_d = hi[d]
        vm = vmax[d]
        g = gbest[d]
        for i in range(N):
            x = pos[d, i]
            r1, r2 = pair_at(c)
            c += STEP
            v = w * vel[d, i] + c1 * r1 * (pbest[d, i] - x) + c2 * r2 * (g - x)
            v = clamp(v, -vm, vm)
            x += v
            out = (x < lo_d) | (x > hi_d)
            vel[d, i] = -v if out else v
            pos[d, i] = clamp(x, lo_d, hi_d)


@kernel
def update_personal(pos, cost, pbest, pbest_cost):
    """Keep each particle's best position; returns the index of the swarm's best particle."""
    D, N = pos.shape
    for i in range(N):
        if cost[i] < pbest_cost[i]:
            pbest_cost[i] = cost[i]
            for d in range(D):
                pbest[d, i] = pos[d, i]
    return np.argmin(pbest_cost)
