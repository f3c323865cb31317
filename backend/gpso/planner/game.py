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
from gpso.planner.kernels.nash import Game, equilibria, nash_batch, score_swarm, scratch
from gpso.planner.kernels.rng import stream_seed
from gpso.planner.metrics import reported
from gpso.planner.problem import Problem, initial_profile, swarm_params
from gpso.planner.swarm_state import Swarm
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
    iteration (None otherwise), so that a client can draw the plan as it improves. The first
    iteration is seen twice: once half of its leader candidates are scored (``midway``: the best
    of them, with its paths), and when it ends; a formation of 64 spends about a second on it."""

    iteration: int
    iterations: int
    leader_cost: float
    follower_costs: dict[str, float]
    evaluations: int
    paths: dict[str, list[tuple[float, float, float]]] | None = None
    midway: bool = False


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
    # C-contiguous, as every other game's: a strided view would compile nash_batch again
    # for its layout (a 50 s first plan of a deeper formation on a fresh cache).
    warm_players = (
        np.ascontiguousarray(warm[chosen][:, players]) if warm is not None else np.zeros((n, F, D))
    )
    game = Game(
        players=players,
        parent=leader,
        leaders=prob.leaders,
        base_pts=pts,
        base_gnd=gnd,
        parent_x=candidates[chosen],
        warm=warm_players,
        use_warm=warm is not None,
        straight=prob.straight,
        seeds=seeds,
    )
    out = equilibria(n, F, D, inner.iterations)
    if n:
        nash_batch(prob.arrays, prob.anticipating, game, swarm_params(inner, warm_spread), out)
    profiles = np.repeat(x_ctx[None], B, axis=0)
    profiles[:, leader] = candidates
    profiles[np.ix_(chosen, players)] = out.x
    costs, leader_cost = np.full((B, F), np.nan), np.full(B, np.nan)
    hist = np.full((B, F, inner.iterations + 1), np.nan)
    costs[chosen], leader_cost[chosen], hist[chosen] = out.cost, out.parent_cost, out.history
    return _Batch(profiles, costs, leader_cost, hist, int(out.evaluations.sum()))


def _merged(first: _Batch, second: _Batch, mask: npt.NDArray[np.bool_]) -> _Batch:
    """One batch of two played on complementary candidates (``mask``: the first's)."""
    return _Batch(
        np.where(mask[:, None, None], first.x, second.x),
        np.where(mask[:, None], first.costs, second.costs),
        np.where(mask, first.leader_cost, second.leader_cost),
        np.where(mask[:, None, None], first.hist, second.hist),
        first.evaluations + second.evaluations,
    )


#: What ``_TopLevel.run`` shows midway through its first iteration: the best leader candidate
#: scored so far (its cost, its followers' costs, its profile) and the evaluations so far; False
#: stops the game.
Glimpse = Callable[[float, Array, Array, int], bool | None]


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


@dataclass
class _Player:
    """A top-level player: its swarm and, for a player with followers, their equilibrium
    profile behind each particle (``sub``) and behind each personal best (``sub_best``), their
    costs and histories there, and the warm starts of their next games."""

    u: int
    swarm: Swarm
    sub: Array  # (N, S, D)
    sub_best: Array  # (N, S, D)
    sub_costs: Array  # (N, F')
    sub_hist: Array | None = None
    last_warm: Array | None = None


class _TopLevel:
    """The top level's game, played in Python: each player's swarm, a player with followers
    scoring each particle by the game below it (``_followers_game``); ``run``'s observer sees
    every iteration and may stop the game.

    ``followers_from`` (S, D): a profile (an earlier plan's) that every followers' game starts
    from until, with ``warm_start``, each starts from its own previous equilibrium; a
    warm-started game searches within ``warm_spread`` of its start (``_followers_game``)."""

    def __init__(
        self,
        prob: Problem,
        players: npt.NDArray[np.int64],
        x_ctx: Array,
        swarm: SwarmSettings,
        inner: SwarmSettings,
        warm_profile: Array | None,
        seed: int,
        *,
        warm_start: bool = False,
        followers_from: Array | None = None,
        warm_spread: float | None = None,
    ) -> None:
        self.prob, self.swarm_settings, self.inner = prob, swarm, inner
        self.warm_start, self.warm_spread = warm_start, warm_spread
        N, lo, hi = swarm.particles, prob.arrays.lo, prob.arrays.hi
        seeded = None if followers_from is None else np.repeat(followers_from[None], N, axis=0)
        self.players = [
            _Player(
                u=int(u),
                swarm=Swarm.empty(lo[u], hi[u], N, swarm.velocity_limit),
                sub=np.repeat(x_ctx[None], N, axis=0),
                sub_best=np.repeat(x_ctx[None], N, axis=0),
                sub_costs=np.full((N, len(prob.below(int(u)))), np.inf),
                last_warm=seeded,
            )
            for u in players
        ]
        #: The profile of everyone's best strategies (the players' and their followers').
        self.ref = x_ctx.copy() if warm_profile is None else warm_profile.copy()
        for u in players:
            if warm_profile is None:
                self.ref[u] = prob.straight[u]
        F = len(self.players)
        self.out = _Outcome(self.ref, np.empty(F), np.empty((F, swarm.iterations + 1)), 0)
        # Separate key spaces: player f's swarm draws from swarm_keys[f] (one key per
        # iteration), the followers' games it starts from game_keys[f] (one seed per iteration).
        self.swarm_keys = [stream_seed(seed, 1, f) for f in range(F)]
        self.game_keys = [stream_seed(seed, 2, f) for f in range(F)]
        self.cost = np.empty(N)  # the scores of the swarm scored last
        self.unbounded = np.full(N, np.inf)
        self.work = scratch(prob.arrays, N)

    def score(self, f: int, t: int, glimpse: Glimpse | None = None) -> None:
        """Player f's particles at iteration t into ``cost``; a stop request ends the game with
        what it has (``_Stop``). ``glimpse`` (first iteration only) sees the best of the first
        half of them (``_first_games``)."""
        self._score(f, t, glimpse)
        if self.prob.arrays.stop[0]:
            raise _Stop(self.out)

    def _score(self, f: int, t: int, glimpse: Glimpse | None = None) -> None:
        prob, p, cost, out = self.prob, self.players[f], self.cost, self.out
        s = p.swarm
        N = s.pos.shape[1]
        pts, gnd = prob.decode_all(self.ref)
        if not prob.children(p.u):
            bound = s.pcost if t > 0 else self.unbounded
            score_swarm(prob.arrays, p.u, s.pos, pts, gnd, bound, cost, self.work)
            out.evaluations += N
            return
        # A particle whose own terms alone (``Problem.solo``: a lower bound of its cost whatever
        # its followers fly) cannot beat its personal best would not be kept whatever their
        # game gave: its game is not played. Without warm starts the plan is the same, to the
        # bit; with them, a skipped particle's next game starts from its last played one.
        play = None
        if t > 0:
            score_swarm(prob.solo, p.u, s.pos, pts, gnd, s.pcost, cost, self.work)
            play = cost < s.pcost
            out.evaluations += N

        def games(chosen: npt.NDArray[np.bool_] | None) -> _Batch:
            return _followers_game(
                prob,
                p.u,
                np.ascontiguousarray(s.pos.T),
                self.ref,
                self.inner,
                p.last_warm,
                stream_seed(self.game_keys[f], t, 0),
                self.warm_spread,
                chosen,
            )

        batch = games(play) if glimpse is None else self._first_games(games, N, glimpse)
        cost[:] = batch.leader_cost if play is None else np.where(play, batch.leader_cost, cost)
        p.sub, p.sub_costs, p.sub_hist = batch.x, batch.costs, batch.hist
        if self.warm_start:  # a skipped particle keeps its start (set by the first iteration)
            kept = p.last_warm
            p.last_warm = (
                batch.x
                if play is None or kept is None
                else np.where(play[:, None, None], batch.x, kept)
            )
        out.evaluations += batch.evaluations

    def _first_games(
        self, games: Callable[[npt.NDArray[np.bool_]], _Batch], N: int, glimpse: Glimpse
    ) -> _Batch:
        """The first iteration's games of N candidates in two halves, ``glimpse`` shown the best
        of the first: each candidate's game has its own random stream, so the scores are the
        ones a single batch gives, bit for bit. A stop from then on ends the game with the plan
        it was shown (``_midway``), as a stop after any iteration ends it with the last one."""
        half = np.arange(N) < (N + 1) // 2
        first = games(half)
        if self.prob.arrays.stop[0]:
            raise _Stop(self.out)
        best = int(np.argmin(np.where(half, first.leader_cost, np.inf)))
        seen = glimpse(
            float(first.leader_cost[best]),
            first.costs[best],
            first.x[best],
            self.out.evaluations + first.evaluations,
        )
        if seen is False:
            raise _Stop(self._midway(first, best, first.evaluations))
        second = games(~half)
        if self.prob.arrays.stop[0]:
            raise _Stop(self._midway(first, best, first.evaluations + second.evaluations))
        return _merged(first, second, half)

    def _midway(self, batch: _Batch, best: int, evaluations: int) -> _Outcome:
        """The game's outcome as ``glimpse`` showed it, candidate ``best`` of ``batch``, after
        ``evaluations`` more."""
        out = self.out
        out.x = batch.x[best].copy()
        out.leader_history = [float(batch.leader_cost[best])]
        out.follower_history = [batch.costs[best].copy()]
        out.inner_hist = batch.hist[best].copy()
        out.evaluations += evaluations
        return out

    def adopt(self, f: int, i: int) -> None:
        """Make particle i's personal best player f's best strategy, with its followers."""
        p = self.players[f]
        p.swarm.adopt(i)
        self.ref[p.u] = p.swarm.gbest
        for m in self.prob.below(p.u):
            self.ref[m] = p.sub_best[i, m]

    def observe(self, adopted: int) -> None:
        """Root-level bookkeeping for Fig. 6: player 0's best cost, and its followers' costs
        and inner histories behind particle ``adopted`` if it became the best (−1: none did)."""
        root, out = self.players[0], self.out
        out.leader_history.append(float(root.swarm.gcost))
        if adopted >= 0:
            out.follower_history.append(root.sub_costs[adopted].copy())
            hist = root.sub_hist
            out.inner_hist = hist[adopted].copy() if hist is not None else None
        else:
            out.follower_history.append(out.follower_history[-1].copy())

    def run(
        self,
        warm_profile: Array | None,
        observer: Callable[[int, _Outcome], bool | None],
        glimpse: Glimpse | None = None,
    ) -> _Outcome:
        """Iterate until the budget, ``patience`` or the observer ends the game; ``glimpse``
        sees the first player's first half of candidates, when it leads a game below it."""
        swarm, out, players = self.swarm_settings, self.out, self.players
        for f, p in enumerate(players):
            p.swarm.init(
                stream_seed(self.swarm_keys[f], 0, 0),
                None if warm_profile is None else warm_profile[p.u],
            )
            self.score(f, 0, glimpse if f == 0 else None)
            p.swarm.first_bests(self.cost)
            p.sub_best = p.sub.copy()
        for f, p in enumerate(players):
            self.adopt(f, int(np.argmin(p.swarm.pcost)))
            out.hist[f, 0] = p.swarm.gcost
        self.observe(int(np.argmin(players[0].swarm.pcost)))
        if observer(0, out) is False:
            raise _Stop(out)
        w = swarm.inertia_start
        stale, it = 0, 0
        for it in range(1, swarm.iterations + 1):
            best = np.empty(len(players), dtype=np.int64)
            for f, p in enumerate(players):
                p.swarm.move(stream_seed(self.swarm_keys[f], it, 0), w, swarm)
                self.score(f, it)
                improved_particles = self.cost < p.swarm.pcost
                p.sub_best[improved_particles] = p.sub[improved_particles]
                best[f] = p.swarm.keep(self.cost)
            improved = False
            for f, p in enumerate(players):
                s = p.swarm
                if s.pcost[best[f]] < s.gcost:
                    # A first finite best improves on ∞ (whose tolerance band ∞ · tol is no
                    # number).
                    improved = (
                        improved
                        or not np.isfinite(s.gcost)
                        or s.pcost[best[f]] < s.gcost - swarm.tolerance * abs(s.gcost)
                    )
                    self.adopt(f, int(best[f]))
                    out.improved_at = it
                out.hist[f, it] = s.gcost
            w *= swarm.inertia_damping
            stale = 0 if improved or any(p.swarm.gcost >= BIG for p in players) else stale + 1
            self.observe(int(best[0]) if improved else -1)
            if observer(it, out) is False:
                raise _Stop(out)
            if swarm.patience > 0 and stale >= swarm.patience:
                break
        out.hist[:, it + 1 :] = out.hist[:, it : it + 1]
        out.x = self.ref
        out.costs = np.array([_cost_at(self.prob, p.u, self.ref) for p in players])
        return out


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

    midway: list[float] = []  # the leader's cost in the first iteration's midway look, if shown

    def observer(t: int, out: _Outcome) -> bool | None:
        if progress is None:
            return None
        costs = out.follower_history[-1] if out.follower_history else np.array([])
        h = out.leader_history
        before = h[-2] if len(h) > 1 else (midway[0] if midway else np.inf)
        changed = h[-1] < before or (len(h) == 1 and not midway)  # the paths are news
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

    def glimpse(cost: float, costs: Array, x: Array, evaluations: int) -> bool | None:
        assert progress is not None
        midway.append(cost)
        return progress(
            OuterProgress(
                iteration=0,
                iterations=outer.iterations,
                leader_cost=reported(cost),
                follower_costs={fid: reported(c) for fid, c in zip(followers, costs, strict=True)},
                evaluations=evaluations,
                paths=_waypoints(prob, x),
                midway=True,
            )
        )

    players = np.array([root], dtype=np.int64)
    x0 = prob.straight.copy()
    initial = initial_profile(prob)  # replanning: the earlier plan seeds every swarm
    try:
        top = _TopLevel(
            prob,
            players,
            x0,
            outer,
            inner,
            initial,
            stream_seed(seed, 0, 0),
            warm_start=warm_start,
            followers_from=initial,
            warm_spread=warm_spread,
        )
        out = top.run(initial, observer, None if progress is None else glimpse)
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
    prob: Problem,
    n: int,
    x: Array,
    swarm: SwarmSettings,
    seed: int,
    starts: int = 1,
    warm_spread: float | None = None,
) -> tuple[Array, float, int]:
    """UAV n's best strategy with every other UAV fixed at ``x`` (single-player SPSO), except
    the UAVs under n, which keep their places relative to it (``Problem.anticipating``: a
    sub-leader's response anticipates its followers'; a UAV that leads nobody moves alone).

    ``starts`` independent swarms (in parallel), each with its own random stream and one seeded
    particle: the incumbent ``x[n]`` (start 0 and from 3 on, so the answer is never worse than
    it), n's leader's path shifted by the formation offset (start 1; the straight line for the
    root) and the straight line (start 2); with ``warm_spread``, each swarm's other particles
    are drawn within that fraction of each variable's range around its seeded one (a local
    search). Returns the profile with n's best strategy (and the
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
    game = Game(
        players=np.array([n], dtype=np.int64),
        parent=-1,
        leaders=prob.leaders,
        base_pts=pts,
        base_gnd=gnd,
        parent_x=np.empty((starts, D)),
        warm=seeds,
        use_warm=True,
        straight=prob.straight,
        seeds=np.array([stream_seed(seed, 3 + j, n) for j in range(starts)], dtype=np.uint64),
    )
    out = equilibria(starts, 1, D, swarm.iterations)
    nash_batch(prob.arrays, prob.anticipating, game, swarm_params(swarm, warm_spread), out)
    # The starts by their own scores (with n's subtree carried); the first whose carried
    # followers, on their exact moved paths, stay feasible wins, else n keeps its strategy.
    profile = x
    for j in np.argsort(out.history[:, 0, -1], kind="stable"):
        moved = carried(prob, n, x, out.x[j, 0])
        if _carried_stay_feasible(prob, n, x, moved):
            profile = moved
            break
    return profile, _cost_at(prob, n, profile), int(out.evaluations.sum())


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
