"""PSO (eq. 20-21) on one swarm: initialisation, the velocity/position update, best tracking.

Arrays: pos, vel, pbest (N, D); pbest_cost (N,); gbest (D,); lo, hi, vmax (D,). The update is
synchronous: all particles move, then all are scored, then the bests are updated, so a swarm's
result does not depend on the order its particles are scored in.
"""

from numba import njit

from gpso.planner.kernels.geometry import clamp
from gpso.planner.kernels.rng import next_uniform

#: When every particle of a fresh swarm is infeasible, it is drawn again up to this many times.
#: The authors' SPSO code redraws until one particle is feasible, which may never end; a bound
#: keeps every run finite.
INIT_ROUNDS = 10


@njit(cache=True, nogil=True)
def swarm_init(pos, vel, lo, hi, state):
    """Uniform positions inside the bounds, zero velocities."""
    for i in range(pos.shape[0]):
        for d in range(pos.shape[1]):
            pos[i, d] = lo[d] + next_uniform(state) * (hi[d] - lo[d])
            vel[i, d] = 0.0


@njit(cache=True, nogil=True)
def swarm_step(pos, vel, pbest, gbest, lo, hi, vmax, w, c1, c2, state):
    """V ← wV + c1 r1 (Q_i − X) + c2 r2 (Q_g − X), |V| ≤ vmax; X ← X + V.

    A coordinate that leaves its bounds is clamped and its velocity reversed (the authors'
    "mirroring"), so the particle heads back inside on the next step.
    """
    for i in range(pos.shape[0]):
        for d in range(pos.shape[1]):
            x = pos[i, d]
            v = (
                w * vel[i, d]
                + c1 * next_uniform(state) * (pbest[i, d] - x)
                + c2 * next_uniform(state) * (gbest[d] - x)
            )
            v = clamp(v, -vmax[d], vmax[d])
            x += v
            if x < lo[d] or x > hi[d]:
                v = -v
                x = clamp(x, lo[d], hi[d])
            pos[i, d] = x
            vel[i, d] = v


@njit(cache=True, nogil=True)
def update_personal(pos, cost, pbest, pbest_cost):
    """Keep each particle's best position; returns the index of the swarm's best particle."""
    best = 0
    for i in range(pos.shape[0]):
        if cost[i] < pbest_cost[i]:
            pbest_cost[i] = cost[i]
            for d in range(pos.shape[1]):
                pbest[i, d] = pos[i, d]
        if pbest_cost[i] < pbest_cost[best]:
            best = i
    return best
