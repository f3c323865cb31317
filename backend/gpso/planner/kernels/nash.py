"""The followers' Nash game (Algorithm 2) for a batch of leader candidates, in parallel.

For each candidate b (a path of the ``parent`` UAV), the ``players`` (every UAV under the
parent) each run a swarm; at iteration t every player's particles are scored with the other
players fixed at their best strategies of iteration t − 1 and everyone else fixed in
``base_pts``. Scores use the arrays ``Q``: for a player that leads UAVs of its own, the
anticipating arrays (``Problem.anticipating``), in which its followers move with it; costs at
the equilibrium use the plain arrays ``P``. The game ends at the iteration cap or after
``patience`` iterations in which no player improved. Candidates are independent, so
``prange`` spreads them over the cores; each has its own random stream (``seeds[b]``), so the
result does not depend on the threads.

The same kernel, with one player and ``parent = -1``, is single-UAV SPSO: the best-response
search of the ε-Nash gap uses it.
"""

from typing import NamedTuple

import numpy as np
from numba import prange

from gpso.core.jit import kernel, parallel_kernel
from gpso.planner.kernels.costs import BIG, cost_batch, solo_violation, uav_cost, work_size
from gpso.planner.kernels.geometry import decode, decode_batch, formation_seed
from gpso.planner.kernels.rng import derive_seed
from gpso.planner.kernels.swarm import swarm_init, swarm_init_near, swarm_step, update_personal

INF = np.inf


class Game(NamedTuple):
    """One sibling game's inputs, for a batch of B candidate paths of its parent (F players,
    S UAVs, D = 3K decision coordinates per UAV)."""

    #: (F,) int64: the UAVs that play.
    players: np.ndarray
    #: Their leader's index; −1: no leader (the Stag Hunt, or one UAV's SPSO).
    parent: int
    #: (S,) int64: each UAV's own leader (−1 for the root), for ``formation_seed``.
    leaders: np.ndarray
    #: (S, K+2, 3), (S, K+2): every UAV's path and ground before the game.
    base_pts: np.ndarray
    base_gnd: np.ndarray
    #: (B, D): the parent's candidate strategies (unused without a parent).
    parent_x: np.ndarray
    #: (B, F, D): each candidate's warm start of the players, used if ``use_warm``.
    warm: np.ndarray
    use_warm: bool
    #: (S, D): every UAV's straight-line strategy (the start without a warm start).
    straight: np.ndarray
    #: (B,) uint64: each candidate's random stream.
    seeds: np.ndarray


class Equilibria(NamedTuple):
    """What ``nash_batch`` writes for each candidate b of a ``Game``."""

    #: (B, F, D): the players' equilibrium strategies.
    x: np.ndarray
    #: (B, F): each player's cost at the equilibrium profile.
    cost: np.ndarray
    #: (B,): the parent's cost given that equilibrium, J_l(X_l, X_f*(X_l)) (∞ without one).
    parent_cost: np.ndarray
    #: (B,) int64: iterations run, and cost evaluations made.
    iterations: np.ndarray
    evaluations: np.ndarray
    #: (B, F, iterations + 1): each player's best cost per iteration.
    history: np.ndarray


def equilibria(B: int, F: int, D: int, iterations: int) -> Equilibria:
    """Room for the equilibria of B candidates of a game of F players."""
    return Equilibria(
        np.empty((B, F, D)),
        np.empty((B, F)),
        np.empty(B),
        np.empty(B, dtype=np.int64),
        np.empty(B, dtype=np.int64),
        np.empty((B, F, iterations + 1)),
    )


@kernel
def scratch(P, N):
    """The scratch ``score_swarm`` needs for N particles (allocated once per game)."""
    K = P.lo.shape[1] // 3
    return np.empty(4 * (K + 2) * N + work_size(K, N))


@kernel
def score_swarm(P, u, pos, pts, gnd, bound, cost, work):
    """Cost of UAV u at each particle of ``pos`` (3K, N), everyone else as in ``pts``;
    ``work`` from ``scratch`` (the hot loop allocates nothing). ``bound`` (N,): the particles'
    personal best costs (see ``cost_batch``; ∞ for exact costs).

    Parameters: ``P`` the ``ProblemArrays`` scored with; ``u`` the UAV; ``pos`` (3K, N) its
    particles' strategies; ``pts`` (S, K+2, 3), ``gnd`` (S, K+2) everyone's paths; ``bound`` (N,);
    ``cost`` (N,) out; ``work`` from ``scratch(P, N)``.
    """
    K2 = pos.shape[0] // 3 + 2
    N = pos.shape[1]
    cand = work[: 4 * K2 * N].reshape((4, K2, N))
    decode_batch(P, u, pos, cand)
    cost_batch(P, u, cand, pts, gnd, bound, cost, work[4 * K2 * N :])


@kernel
def _play(P, Q, game, b, pts, gnd, settings, out):
    """Candidate b's game; returns (iterations run, evaluations). Leaves ``pts`` and ``gnd`` at
    the equilibrium and writes ``out.x[b]`` and ``out.history[b]``.

    Parameters: ``P``, ``Q`` the plain and the anticipating ``ProblemArrays``; ``game`` a
    ``Game``; ``pts`` (S, K+2, 3), ``gnd`` (S, K+2) the profile the players are scored in (the
    parent on candidate b); ``settings`` a ``SwarmParams``; ``out`` an ``Equilibria``.

    Each player's initial swarm holds its warm start (if any) and, below a parent (≥ 0), one
    particle flying its own leader's path (``game.leaders``) in ``pts`` shifted by the
    formation offset (``formation_seed``); the rest are drawn uniformly over the bounds, or with
    a warm start and a spread (``settings.spread`` > 0) near the warm start.

    Swarm f's random stream at iteration t is keyed by (seed, t, f). Stagnation (``patience``)
    counts only iterations in which every player has a feasible best (∞, or ≥ BIG in field
    mode, is not) and none improved its best by more than ``settings.tolerance`` of it.
    """
    players, parent, leaders, straight = game.players, game.parent, game.leaders, game.straight
    warm, use_warm, seed = game.warm[b], game.use_warm, game.seeds[b]
    hist, out_x = out.history[b], out.x[b]
    F = players.shape[0]
    D = P.lo.shape[1]
    n_part = settings.particles
    n_iter = settings.iterations
    c1 = settings.c1
    c2 = settings.c2
    w = settings.inertia
    damping = settings.damping
    vlim = settings.velocity_limit
    patience = settings.patience
    tolerance = settings.tolerance
    spread = settings.spread
    pos = np.empty((F, D, n_part))
    vel = np.empty((F, D, n_part))
    pbest = np.empty((F, D, n_part))
    pcost = np.empty((F, n_part))
    cost = np.empty(n_part)
    gbest = np.empty((F, D))
    gcost = np.empty(F)
    vmax = np.empty((F, D))
    work = scratch(P, n_part)
    unbounded = np.full(n_part, INF)
    evals = 0
    for f in range(F):
        u = players[f]
        gbest[f] = warm[f] if use_warm else straight[u]
        decode(P, u, gbest[f], pts, gnd)
        for d in range(D):
            vmax[f, d] = vlim * (P.hi[u, d] - P.lo[u, d])
    for f in range(F):
        u = players[f]
        if use_warm and spread > 0.0:
            swarm_init_near(
                pos[f], vel[f], P.lo[u], P.hi[u], warm[f], spread, derive_seed(seed, 0, f)
            )
        else:
            swarm_init(pos[f], vel[f], P.lo[u], P.hi[u], derive_seed(seed, 0, f))
        if use_warm:
            pos[f, :, 0] = warm[f]
        if parent >= 0 and n_part > 1:
            formation_seed(P, u, leaders[u], pts, pos[f, :, 1 if use_warm else 0])
        score_swarm(Q, u, pos[f], pts, gnd, unbounded, cost, work)
        pbest[f] = pos[f]
        pcost[f] = cost
    evals += F * n_part
    for f in range(F):
        best = np.argmin(pcost[f])
        gcost[f] = pcost[f, best]
        gbest[f] = pbest[f, :, best]
        hist[f, 0] = gcost[f]
    for f in range(F):
        decode(P, players[f], gbest[f], pts, gnd)
    stale = 0
    it = 0
    new_best = np.empty(F, dtype=np.int64)
    for it in range(1, n_iter + 1):
        if P.stop[0] != 0:  # stopped from outside (game.StopSignal): the caller discards this
            break
        for f in range(F):
            u = players[f]
            key = derive_seed(seed, it, f)
            if gcost[f] == INF:
                swarm_init(pos[f], vel[f], P.lo[u], P.hi[u], key)
            else:
                swarm_step(
                    pos[f], vel[f], pbest[f], gbest[f], P.lo[u], P.hi[u], vmax[f], w, c1, c2, key
                )
            score_swarm(Q, u, pos[f], pts, gnd, pcost[f], cost, work)
            new_best[f] = update_personal(pos[f], cost, pbest[f], pcost[f])
        evals += F * n_part
        improved = False
        for f in range(F):
            if pcost[f, new_best[f]] < gcost[f]:
                # A first finite best improves on ∞ (whose tolerance band ∞ · tol is no number).
                improved = (
                    improved
                    or gcost[f] == INF
                    or pcost[f, new_best[f]] < gcost[f] - tolerance * abs(gcost[f])
                )
                gcost[f] = pcost[f, new_best[f]]
                gbest[f] = pbest[f, :, new_best[f]]
                decode(P, players[f], gbest[f], pts, gnd)
            hist[f, it] = gcost[f]
        w *= damping
        stale = 0 if improved or gcost.max() >= BIG else stale + 1
        if patience > 0 and stale >= patience:
            break
    for f in range(F):
        out_x[f] = gbest[f]
        for t in range(it + 1, n_iter + 1):
            hist[f, t] = gcost[f]
    return it, evals


@parallel_kernel
def nash_batch(P, Q, game, settings, out):
    """Solve the players' game for each parent candidate ``game.parent_x[b]``, in parallel.

    Parameters: ``P``, ``Q`` the plain and the anticipating ``ProblemArrays`` (``Q`` scores a
    player that leads UAVs of its own); ``game`` a ``Game`` of B candidates; ``settings`` the
    players' ``SwarmParams``; ``out`` an ``Equilibria`` (``equilibria``), written per candidate:
    the equilibrium strategies, each player's and the parent's cost there (the leader's payoff
    J_l(X_l, X_f*(X_l))), iterations, evaluations and the players' best cost per iteration.
    """
    # The arrays out of the tuples before the parallel loop: numba's parfors do not write
    # through an array that is a member of a tuple argument (the writes are lost).
    players, parent, warm, straight = game.players, game.parent, game.warm, game.straight
    base_pts, base_gnd, parent_x, use_warm = (
        game.base_pts,
        game.base_gnd,
        game.parent_x,
        game.use_warm,
    )
    out_x, out_cost, out_parent_cost = out.x, out.cost, out.parent_cost
    out_iters, out_evals, out_hist = out.iterations, out.evaluations, out.history
    B = game.seeds.shape[0]
    for b in prange(B):
        if P.stop[0] != 0:  # stopped from outside: the caller discards the whole batch
            out_iters[b] = 0
            out_evals[b] = 0
            continue
        pts = base_pts.copy()
        gnd = base_gnd.copy()
        if parent >= 0:
            decode(P, parent, parent_x[b], pts, gnd)
        if parent >= 0 and P.params[3] != 0.0 and solo_violation(P, parent, pts, gnd) > 0.0:
            # Field mode: a parent path that hits an obstacle or the terrain on its own is
            # infeasible whatever its followers do, so their game is not played: they keep their
            # starting strategies and the parent is graded against them.
            it, ev = 0, 0
            for f in range(players.shape[0]):
                u = players[f]
                out_x[b, f] = warm[b, f] if use_warm else straight[u]
                decode(P, u, out_x[b, f], pts, gnd)
            for f in range(players.shape[0]):
                out_hist[b, f, :] = uav_cost(P, players[f], pts, gnd)
        else:
            it, ev = _play(P, Q, game, b, pts, gnd, settings, out)
        for f in range(players.shape[0]):
            out_cost[b, f] = uav_cost(P, players[f], pts, gnd)
        out_parent_cost[b] = uav_cost(P, parent, pts, gnd) if parent >= 0 else INF
        out_iters[b] = it
        out_evals[b] = ev + players.shape[0] + (1 if parent >= 0 else 0)
