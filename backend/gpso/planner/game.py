"""The Stackelberg–Nash hierarchy (Algorithms 1-3): the top leader's swarm over the game below it.

A *game* is played by UAVs with everyone else fixed: each player runs a swarm, and at iteration
t its particles are scored with the other players fixed at their best strategies of iteration
t − 1 (the Nash game of Algorithm 2). The top leader scores a candidate path X by first solving
the game of every UAV under it for X and then taking its cost given their equilibrium,
J(X, X_f*(X)): the Stackelberg step of Algorithm 3, its outer loop a one-player game here.

The game below the leader runs in one numba kernel for a whole batch of leader candidates
(``kernels.nash.nash_batch``, parallel over candidates). In a deeper hierarchy the sub-leaders
play in that same game, each anticipating that its own followers keep their places relative
to it (``Problem.anticipating``; docs/interpretation.md, "Deep hierarchies"), so that no
nested game is solved per candidate of a sub-leader. Everything is seeded by counter-based
streams, so a plan depends only on the scenario and the seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from gpso.planner.kernels.costs import BIG, uav_cost
from gpso.planner.kernels.geometry import formation_seed, through
from gpso.planner.kernels.nash import nash_batch, score_swarm, scratch
from gpso.planner.kernels.rng import stream_seed
from gpso.planner.kernels.swarm import swarm_init, swarm_step, update_personal
from gpso.planner.metrics import reported
from gpso.planner.problem import Problem, initial_profile, swarm_settings_array
from gpso.scenario import SwarmSettings

__all__ = [
    "Cancelled",
    "GameResult",
    "OuterProgress",
    "StopSignal",
    "best_response",
    "solve_game",
]

Array = npt.NDArray[np.float64]


class Cancelled(Exception):
    """Raised when the progress callback or a StopSignal asks to stop; carries the partial
    result (None for a multi-trial run, or a stop after the outer loop)."""

    def __init__(self, partial: GameResult | None) -> None:
        super().__init__("planning cancelled")
        self.partial = partial


class StopSignal:
    """A request to stop a plan, set from another thread (a job's cancel watcher, its wall-clock
    limit, the operator's "finish now"). The kernels read ``flag`` once per leader candidate and
    once per inner iteration, so a plan at any budget stops within about one inner iteration;
    ``reason`` says why, and ``keep`` asks for the best plan found so far instead of none."""

    def __init__(self) -> None:
        self.flag = np.zeros(1, dtype=np.int64)
        self.reason = ""
        self.keep = False

    def set(self, reason: str, keep: bool = False) -> None:
        self.reason, self.keep = reason, keep
        self.flag[0] = 1

    def is_set(self) -> bool:
        return bool(self.flag[0])


@dataclass(frozen=True)
class OuterProgress:
    """What the progress callback sees after each outer iteration: the best costs, and the
    best profile's waypoints (UAV id → (x, y, z_agl) per waypoint) when it changed in this
    iteration (None otherwise), so that a client can draw the plan as it improves."""

    iteration: int
    iterations: int
    leader_cost: float
    follower_costs: dict[str, float]
    evaluations: int
    paths: dict[str, list[tuple[float, float, float]]] | None = None


ProgressCallback = Callable[[OuterProgress], bool | None]


@dataclass
class GameResult:
    """The root game's outcome: strategies of every UAV and the histories of Fig. 6."""

    x: Array  # (S, 3K) decision vectors at the equilibrium
    leader_history: list[float] = field(default_factory=list)
    follower_history: dict[str, list[float]] = field(default_factory=dict)
    inner_history: dict[str, list[float]] = field(default_factory=dict)
    leader_improved_at: int = 0
    evaluations: int = 0


@dataclass(frozen=True)
class _Batch:
    """Equilibria of one sibling game for a batch of B leader candidates (NaN costs for a
    candidate whose game was not played)."""

    x: Array  # (B, S, D) full strategy profiles
    costs: Array  # (B, F) each player's cost
    leader_cost: Array  # (B,)
    hist: Array  # (B, F, iterations + 1)
    evaluations: int


def _followers_game(
    prob: Problem,
    leader: int,
    candidates: Array,
    x_ctx: Array,
    inner: SwarmSettings,
    warm: Array | None,
    seed: int,
    warm_spread: float | None = None,
    play: npt.NDArray[np.bool_] | None = None,
) -> _Batch:
    """The game below ``leader`` for each of its candidate paths, in one parallel kernel.

    Every UAV under the leader plays (its followers, and at a deeper hierarchy theirs too),
    each scored as if its own followers kept their places relative to it
    (``Problem.anticipating``), so that a hierarchy of any depth costs one game per candidate,
    like a flat formation of the same size (docs/interpretation.md, "Deep hierarchies"); the
    leader's payoff is taken at that game's equilibrium. The iterations are ``inner``'s for a
    game of that many players (``SwarmSettings.for_players``). ``warm`` (B, S, D), if given,
    holds each candidate's previous equilibrium profile: the players start from it (warm start)
    instead of from straight lines, the rest of their swarms within ``warm_spread`` of it
    (``PsoSettings.warm_spread``; None: over the whole bounds). ``play`` (B,), if given: only
    the candidates it marks are played, each with the random stream it has in the whole batch
    (so a played game is the same whatever else is played); the others keep the profile
    ``x_ctx`` below the leader and NaN costs.
    """
    players = np.array(prob.below(leader), dtype=np.int64)
    B, F, D = candidates.shape[0], players.shape[0], candidates.shape[1]
    inner = inner.for_players(F)
    chosen = np.arange(B) if play is None else np.flatnonzero(play)
    seeds = np.array([stream_seed(seed, int(b), 0) for b in chosen], dtype=np.uint64)
    n = chosen.size
    pts, gnd = prob.decode_all(x_ctx)
    warm_players = warm[chosen][:, players] if warm is not None else np.zeros((n, F, D))
    out_x = np.empty((n, F, D))
    out_cost = np.empty((n, F))
    out_leader = np.empty(n)
    out_iters = np.empty(n, dtype=np.int64)
    out_evals = np.empty(n, dtype=np.int64)
    out_hist = np.empty((n, F, inner.iterations + 1))
    if n:
        nash_batch(
            prob.arrays,
            prob.anticipating,
            players,
            leader,
            prob.leaders,
            pts,
            gnd,
            candidates[chosen],
            warm_players,
            warm is not None,
            prob.straight,
            seeds,
            swarm_settings_array(inner, warm_spread),
            out_x,
            out_cost,
            out_leader,
            out_iters,
            out_evals,
            out_hist,
        )
    profiles = np.repeat(x_ctx[None], B, axis=0)
    profiles[:, leader] = candidates
    profiles[np.ix_(chosen, players)] = out_x
    costs, leader_cost = np.full((B, F), np.nan), np.full(B, np.nan)
    hist = np.full((B, F, inner.iterations + 1), np.nan)
    costs[chosen], leader_cost[chosen], hist[chosen] = out_cost, out_leader, out_hist
    return _Batch(profiles, costs, leader_cost, hist, int(out_evals.sum()))


def _cost_at(prob: Problem, n: int, x: Array) -> float:
    pts, gnd = prob.decode_all(x)
    return float(uav_cost(prob.arrays, n, pts, gnd))


@dataclass
class _Outcome:
    x: Array  # (S, D) profile at the end of the game
    costs: Array  # (F,)
    hist: Array  # (F, iterations + 1)
    evaluations: int
    leader_history: list[float] = field(default_factory=list)
    follower_history: list[Array] = field(default_factory=list)
    inner_hist: Array | None = None
    improved_at: int = 0


def _play(
    prob: Problem,
    players: npt.NDArray[np.int64],
    x_ctx: Array,
    swarm: SwarmSettings,
    inner: SwarmSettings,
    warm_profile: Array | None,
    seed: int,
    observer: Callable[[int, _Outcome], bool | None],
    warm_start: bool = False,
    followers_from: Array | None = None,
    warm_spread: float | None = None,
) -> _Outcome:
    """The top level's game, played in Python: each player's swarm, a player with followers
    scoring each particle by the game below it (``_followers_game``); ``observer`` sees every
    iteration and may stop the game.

    ``followers_from`` (S, D): a profile (an earlier plan's) that every followers' game starts
    from until, with ``warm_start``, each starts from its own previous equilibrium; a
    warm-started game searches within ``warm_spread`` of its start (``_followers_game``)."""
    F, D = players.shape[0], prob.arrays.lo.shape[1]
    N = swarm.particles
    pos, vel = np.empty((F, D, N)), np.empty((F, D, N))  # structure of arrays, as the kernels
    pbest, pcost = np.empty((F, D, N)), np.empty((F, N))
    gbest, gcost = np.empty((F, D)), np.empty(F)
    vmax = np.empty((F, D))
    # For a player with followers: the followers' equilibrium profile behind each particle
    # (and behind its personal best), so the profile of the best strategy is known.
    sub = [np.repeat(x_ctx[None], N, axis=0) for _ in range(F)]
    sub_best = [s.copy() for s in sub]
    sub_costs = [np.full((N, len(prob.below(int(p)))), np.inf) for p in players]
    sub_hist: list[Array | None] = [None] * F
    ref = x_ctx.copy() if warm_profile is None else warm_profile.copy()
    for f, u in enumerate(players):
        if warm_profile is None:
            ref[u] = prob.straight[u]
        vmax[f] = swarm.velocity_limit * (prob.arrays.hi[u] - prob.arrays.lo[u])
    out = _Outcome(ref, np.empty(F), np.empty((F, swarm.iterations + 1)), 0)
    # Separate key spaces: player f's swarm draws from swarm_keys[f] (one key per iteration),
    # the followers' games it starts from game_keys[f] (one seed per iteration).
    swarm_keys = [stream_seed(seed, 1, f) for f in range(F)]
    game_keys = [stream_seed(seed, 2, f) for f in range(F)]
    cost = np.empty(N)
    unbounded = np.full(N, np.inf)
    work = scratch(prob.arrays, N)
    seeded = None if followers_from is None else np.repeat(followers_from[None], N, axis=0)
    last_warm: list[Array | None] = [seeded] * F

    def score(f: int, t: int) -> None:
        u = int(players[f])
        pts, gnd = prob.decode_all(ref)
        if not prob.children(u):
            bound = pcost[f] if t > 0 else unbounded
            score_swarm(prob.arrays, u, pos[f], pts, gnd, bound, cost, work)
            out.evaluations += N
            return
        # A particle whose own terms alone (``Problem.solo``: a lower bound of its cost whatever
        # its followers fly) cannot beat its personal best would not be kept whatever their
        # game gave: its game is not played. Without warm starts the plan is the same, to the
        # bit; with them, a skipped particle's next game starts from its last played one.
        play = None
        if t > 0:
            score_swarm(prob.solo, u, pos[f], pts, gnd, pcost[f], cost, work)
            play = cost < pcost[f]
            out.evaluations += N
        candidates = np.ascontiguousarray(pos[f].T)
        batch = _followers_game(
            prob,
            u,
            candidates,
            ref,
            inner,
            last_warm[f],
            stream_seed(game_keys[f], t, 0),
            warm_spread,
            play,
        )
        cost[:] = batch.leader_cost if play is None else np.where(play, batch.leader_cost, cost)
        sub[f], sub_costs[f], sub_hist[f] = batch.x, batch.costs, batch.hist
        if warm_start:  # a skipped particle keeps its start (set by the first iteration)
            kept = last_warm[f]
            last_warm[f] = (
                batch.x
                if play is None or kept is None
                else np.where(play[:, None, None], batch.x, kept)
            )
        out.evaluations += batch.evaluations

    def scored(f: int, t: int) -> None:
        """``score``, then honour a stop request: the game ends with what it has (``_Stop``)."""
        score(f, t)
        if prob.arrays.stop[0]:
            raise _Stop(out)

    def adopt(f: int, i: int) -> None:
        """Make particle i's personal best player f's best strategy, with its followers."""
        u = int(players[f])
        gcost[f], gbest[f] = pcost[f, i], pbest[f, :, i]
        ref[u] = gbest[f]
        for m in prob.below(u):
            ref[m] = sub_best[f][i, m]

    lo, hi = prob.arrays.lo, prob.arrays.hi
    for f, u in enumerate(players):
        swarm_init(pos[f], vel[f], lo[u], hi[u], stream_seed(swarm_keys[f], 0, 0))
        if warm_profile is not None:
            pos[f, :, 0] = warm_profile[u]
        scored(f, 0)
        pbest[f], pcost[f], sub_best[f] = pos[f], cost, sub[f].copy()
    for f in range(F):
        adopt(f, int(np.argmin(pcost[f])))
        out.hist[f, 0] = gcost[f]
    _observe(out, sub_costs, sub_hist, int(np.argmin(pcost[0])), gcost[0])
    if observer(0, out) is False:
        raise _Stop(out)
    w = swarm.inertia_start
    stale, it = 0, 0
    for it in range(1, swarm.iterations + 1):
        best = np.empty(F, dtype=np.int64)
        for f, u in enumerate(players):
            key = stream_seed(swarm_keys[f], it, 0)
            if np.isinf(gcost[f]):  # no feasible strategy yet: draw the swarm afresh
                swarm_init(pos[f], vel[f], lo[u], hi[u], key)
            else:
                swarm_step(
                    pos[f],
                    vel[f],
                    pbest[f],
                    gbest[f],
                    lo[u],
                    hi[u],
                    vmax[f],
                    w,
                    swarm.c1,
                    swarm.c2,
                    key,
                )
            scored(f, it)
            improved_particles = cost < pcost[f]
            sub_best[f][improved_particles] = sub[f][improved_particles]
            best[f] = update_personal(pos[f], cost, pbest[f], pcost[f])
        improved = False
        for f in range(F):
            if pcost[f, best[f]] < gcost[f]:
                # A first finite best improves on ∞ (whose tolerance band ∞ · tol is no number).
                improved = (
                    improved
                    or not np.isfinite(gcost[f])
                    or pcost[f, best[f]] < gcost[f] - swarm.tolerance * abs(gcost[f])
                )
                adopt(f, int(best[f]))
                out.improved_at = it
            out.hist[f, it] = gcost[f]
        w *= swarm.inertia_damping
        stale = 0 if improved or (gcost >= BIG).any() else stale + 1
        _observe(out, sub_costs, sub_hist, int(best[0]) if improved else -1, gcost[0])
        if observer(it, out) is False:
            raise _Stop(out)
        if swarm.patience > 0 and stale >= swarm.patience:
            break
    out.hist[:, it + 1 :] = out.hist[:, it : it + 1]
    out.x = ref
    out.costs = np.array([_cost_at(prob, int(u), ref) for u in players])
    return out


def _observe(
    out: _Outcome, sub_costs: list[Array], sub_hist: list[Array | None], adopted: int, cost: float
) -> None:
    """Root-level bookkeeping for Fig. 6: the leader's best cost and its followers' costs."""
    out.leader_history.append(float(cost))
    if adopted >= 0:
        out.follower_history.append(sub_costs[0][adopted].copy())
        hist = sub_hist[0]
        out.inner_hist = hist[adopted].copy() if hist is not None else None
    else:
        out.follower_history.append(out.follower_history[-1].copy())


class _Stop(Exception):
    def __init__(self, outcome: _Outcome) -> None:
        self.outcome = outcome


def solve_game(
    prob: Problem,
    outer: SwarmSettings,
    inner: SwarmSettings,
    *,
    seed: int,
    warm_start: bool = False,
    warm_spread: float | None = None,
    progress: ProgressCallback | None = None,
) -> GameResult:
    """Play the whole hierarchy from the top leader down; raises Cancelled on request.
    ``warm_start`` and ``warm_spread``: as ``PsoSettings``'s."""
    root = prob.ids.index(prob.scenario.root().id)
    followers = [prob.ids[c] for c in prob.below(root)]

    def observer(t: int, out: _Outcome) -> bool | None:
        if progress is None:
            return None
        costs = out.follower_history[-1] if out.follower_history else np.array([])
        h = out.leader_history
        changed = len(h) == 1 or h[-1] < h[-2]
        return progress(
            OuterProgress(
                iteration=t,
                iterations=outer.iterations,
                leader_cost=reported(h[-1]),
                follower_costs={fid: reported(c) for fid, c in zip(followers, costs, strict=False)},
                evaluations=out.evaluations,
                paths=_waypoints(prob, out.x) if changed else None,
            )
        )

    players = np.array([root], dtype=np.int64)
    x0 = prob.straight.copy()
    initial = initial_profile(prob)  # replanning: the earlier plan seeds every swarm
    try:
        out = _play(
            prob,
            players,
            x0,
            outer,
            inner,
            initial,
            stream_seed(seed, 0, 0),
            observer,
            warm_start,
            initial,
            warm_spread,
        )
    except _Stop as stop:  # stopped before its first outer iteration: no partial result
        partial = _result(prob, stop.outcome, followers) if stop.outcome.leader_history else None
        raise Cancelled(partial) from None
    return _result(prob, out, followers)


def _waypoints(prob: Problem, x: Array) -> dict[str, list[tuple[float, float, float]]]:
    """The profile's waypoints per UAV id, to the centimetre (what a progress event carries)."""
    pts, _ = prob.decode_all(x)
    return {
        uid: [(round(a, 2), round(b, 2), round(c, 2)) for a, b, c in pts[n].tolist()]
        for n, uid in enumerate(prob.ids)
    }


def _result(prob: Problem, out: _Outcome, followers: list[str]) -> GameResult:
    """The outcome with its costs as plans report them (infeasible: ∞)."""
    hist = np.array(out.follower_history) if out.follower_history else np.empty((0, 0))
    hist = np.where(hist >= BIG, np.inf, hist)
    inner = out.inner_hist
    inner = None if inner is None else np.where(inner >= BIG, np.inf, inner)
    return GameResult(
        x=out.x,
        leader_history=[reported(c) for c in out.leader_history],
        follower_history={f: hist[:, j].tolist() for j, f in enumerate(followers)},
        inner_history={f: inner[j].tolist() for j, f in enumerate(followers)}
        if inner is not None
        else {},
        leader_improved_at=out.improved_at,
        evaluations=out.evaluations,
    )


def best_response(
    prob: Problem, n: int, x: Array, swarm: SwarmSettings, seed: int, starts: int = 1
) -> tuple[Array, float, int]:
    """UAV n's best strategy with every other UAV fixed at ``x`` (single-player SPSO), except
    the UAVs under n, which keep their places relative to it (``Problem.anticipating``: a
    sub-leader's response anticipates its followers'; a UAV that leads nobody moves alone).

    ``starts`` independent swarms (in parallel), each with its own random stream and one seeded
    particle: the incumbent ``x[n]`` (start 0 and from 3 on, so the answer is never worse than
    it), n's leader's path shifted by the formation offset (start 1; the straight line for the
    root) and the straight line (start 2). Returns the profile with n's best strategy (and the
    UAVs under n moved with it), n's cost there and the evaluations used. For a sub-leader the
    best strategy is the best-scored start whose moved UAVs all stay feasible on their exact
    paths (the kernel's score checks them on the unclamped moves); if none does, ``x[n]``.
    """
    D = x.shape[1]
    pts, gnd = prob.decode_all(x)
    leader = prob.scenario.uavs[n].leader
    seeds = np.empty((starts, 1, D))
    for j in range(starts):
        seeds[j, 0] = x[n]
        if j == 1 and leader is not None:
            formation_seed(prob.arrays, n, prob.ids.index(leader), pts, seeds[j, 0])
        elif j in (1, 2):
            seeds[j, 0] = prob.straight[n]
    out_x = np.empty((starts, 1, D))
    out_evals = np.empty(starts, dtype=np.int64)
    hist = np.empty((starts, 1, swarm.iterations + 1))
    nash_batch(
        prob.arrays,
        prob.anticipating,
        np.array([n], dtype=np.int64),
        -1,
        prob.leaders,
        pts,
        gnd,
        np.empty((starts, D)),
        seeds,
        True,
        prob.straight,
        np.array([stream_seed(seed, 3 + j, n) for j in range(starts)], dtype=np.uint64),
        swarm_settings_array(swarm),
        out_x,
        np.empty((starts, 1)),
        np.empty(starts),
        np.empty(starts, dtype=np.int64),
        out_evals,
        hist,
    )
    # The starts by their own scores (with n's subtree carried); the first whose carried
    # followers, on their exact moved paths, stay feasible wins, else n keeps its strategy.
    profile = x
    for j in np.argsort(hist[:, 0, -1], kind="stable"):
        moved = carried(prob, n, x, out_x[j, 0])
        if _carried_stay_feasible(prob, n, x, moved):
            profile = moved
            break
    return profile, _cost_at(prob, n, profile), int(out_evals.sum())


def _carried_stay_feasible(prob: Problem, n: int, before: Array, after: Array) -> bool:
    """No UAV under n that was feasible in ``before`` is infeasible in ``after``."""
    below = prob.below(n)
    if not below:
        return True
    was, now = prob.decode_all(before), prob.decode_all(after)
    return all(
        uav_cost(prob.arrays, m, *now) < BIG or uav_cost(prob.arrays, m, *was) >= BIG for m in below
    )


def carried(prob: Problem, n: int, x: Array, x_n: Array) -> Array:
    """The profile ``x`` with UAV n flying ``x_n`` and every UAV under it moved with it: each
    of their waypoints moved by n's move there (``kernels.geometry.through`` those points)."""
    out = x.copy()
    out[n] = x_n
    below = prob.below(n)
    if below:
        before, _ = prob.decode_all(x)
        after, _ = prob.decode_all(out)
        for m in below:
            through(prob.arrays, m, before[m] + after[n] - before[n], out[m])
    return out
