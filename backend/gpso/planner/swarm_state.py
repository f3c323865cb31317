"""One swarm's state at the top level of the game, held together: its particles, their personal
bests and the swarm's best, laid out as the kernels read them (coordinate d of particle i at
``[d, i]``), with the three moves the outer loop makes on them.

- ``init``: particles drawn uniformly over the bounds (one of them a warm start, if given);
- ``move``: one PSO step (eq. 20-21), or a fresh draw while no particle is feasible;
- ``keep``: each particle's personal best after it is scored; the index of the swarm's best.

The arithmetic is the kernels' (``kernels.swarm``); this object only keeps the arrays in one
place instead of loose in the caller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gpso.planner.kernels.swarm import swarm_init, swarm_step, update_personal
from gpso.scenario import SwarmSettings

__all__ = ["Swarm"]

Array = npt.NDArray[np.float64]


@dataclass
class Swarm:
    """N particles of one player with D decision coordinates in the bounds ``lo``, ``hi``."""

    #: (D, N) positions, velocities, personal bests; (N,) the personal bests' costs.
    pos: Array
    vel: Array
    pbest: Array
    pcost: Array
    #: (D,) the swarm's best strategy and its cost (∞ until one particle is feasible).
    gbest: Array
    gcost: np.float64
    #: (D,) bounds and the velocity limit per coordinate.
    lo: Array
    hi: Array
    vmax: Array

    @classmethod
    def empty(cls, lo: Array, hi: Array, particles: int, velocity_limit: float) -> Swarm:
        D = lo.shape[0]
        return cls(
            pos=np.empty((D, particles)),
            vel=np.empty((D, particles)),
            pbest=np.empty((D, particles)),
            pcost=np.empty(particles),
            gbest=np.empty(D),
            gcost=np.float64(np.inf),
            lo=lo,
            hi=hi,
            vmax=velocity_limit * (hi - lo),
        )

    def init(self, key: int, warm: Array | None = None) -> None:
        """Uniform positions and zero velocities (``key``: the random stream); particle 0 on
        ``warm`` if given."""
        swarm_init(self.pos, self.vel, self.lo, self.hi, key)
        if warm is not None:
            self.pos[:, 0] = warm

    def first_bests(self, cost: Array) -> None:
        """The particles as scored at the start are their own personal bests."""
        self.pbest[...] = self.pos
        self.pcost[...] = cost

    def move(self, key: int, w: float, s: SwarmSettings) -> None:
        """One PSO step with inertia ``w`` toward the personal and the swarm's bests; while no
        particle is feasible (no attractor) the swarm is drawn afresh instead."""
        if np.isinf(self.gcost):
            swarm_init(self.pos, self.vel, self.lo, self.hi, key)
        else:
            swarm_step(
                self.pos,
                self.vel,
                self.pbest,
                self.gbest,
                self.lo,
                self.hi,
                self.vmax,
                w,
                s.c1,
                s.c2,
                key,
            )

    def keep(self, cost: Array) -> int:
        """Keep each particle's better of its personal best and where it is now (``cost``); the
        index of the swarm's best particle."""
        return int(update_personal(self.pos, cost, self.pbest, self.pcost))

    def adopt(self, i: int) -> None:
        """Particle i's personal best becomes the swarm's best."""
        self.gcost = self.pcost[i]
        self.gbest[...] = self.pbest[:, i]
