"""From a validated Scenario to the arrays the kernels read (``ProblemArrays``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

from gpso.planner.kernels.geometry import ProblemArrays, decode, through
from gpso.planner.kernels.swarm import SwarmParams
from gpso.scenario import Scenario, SwarmSettings
from gpso.terrain import HeightGrid

Array = npt.NDArray[np.float64]

__all__ = [
    "ANGLE_RANGE",
    "Problem",
    "build_problem",
    "ceiling_bounds",
    "initial_profile",
    "swarm_params",
    "terrain_bounds",
]

#: ψ ∈ [−π/4, π/4] and φ ∈ [φ0 − π/4, φ0 + π/4], as the authors' SPSO code.
ANGLE_RANGE = math.pi / 4
#: The terrain check solves pieces of a segment this many cells long exactly (kernels.field).
EXACT_PIECE_CELLS = 2.0


@dataclass(frozen=True)
class Problem:
    """A scenario's arrays, plus the Python-side facts the game needs (ids, hierarchy)."""

    scenario: Scenario
    arrays: ProblemArrays
    ids: list[str]
    grid: HeightGrid
    straight: npt.NDArray[np.float64]  # (S, 3K): the straight line start → target, clamped
    #: The arrays a game below the top leader scores its players with: each sub-leader's own
    #: followers (and theirs) move with it, as a rigid subtree, so their formation edges and
    #: their separation from it are not its concern (docs/interpretation.md, "Deep
    #: hierarchies"); for a UAV that leads nobody the same as ``arrays``.
    anticipating: ProblemArrays

    @property
    def K(self) -> int:
        return self.scenario.waypoints

    @property
    def S(self) -> int:
        return len(self.ids)

    def children(self, n: int) -> list[int]:
        return [self.ids.index(c) for c in self.scenario.children(self.ids[n])]

    def below(self, n: int) -> list[int]:
        """Every UAV under n (its followers, theirs, ...), layer by layer."""
        return [self.ids.index(c) for c in self.scenario.below(self.ids[n])]

    @cached_property
    def leaders(self) -> npt.NDArray[np.int64]:
        """Each UAV's leader (−1 for the top leader)."""
        lead = [u.leader for u in self.scenario.uavs]
        return np.array([-1 if a is None else self.ids.index(a) for a in lead], dtype=np.int64)

    @cached_property
    def solo(self) -> ProblemArrays:
        """``arrays`` without the terms that involve another UAV: the formation term J1 (and
        with it the paper model's waypoint separation check) and field mode's separation. Every
        term is ≥ 0 and the rest are computed as in ``arrays``, and rounding is monotone, so a
        UAV's cost in these arrays is a lower bound of its cost in ``arrays`` whatever the others
        fly: the top leader's swarm uses it to skip the followers' games of particles that
        cannot beat their personal best (``game._TopLevel``)."""
        weights = self.arrays.weights.copy()
        weights[:, 0] = 0.0
        return self.arrays._replace(
            weights=weights, separation=np.zeros_like(self.arrays.separation)
        )

    def decode_all(self, x: npt.NDArray[np.float64]) -> tuple[np.ndarray, np.ndarray]:
        """Waypoints (S, K+2, 3) and ground (S, K+2) for decision vectors x (S, 3K)."""
        pts = np.zeros((self.S, self.K + 2, 3))
        gnd = np.zeros((self.S, self.K + 2))
        for n in range(self.S):
            decode(self.arrays, n, x[n], pts, gnd)
        return pts, gnd


def initial_profile(prob: Problem) -> Array | None:
    """Decision vectors (S, 3K) flying the scenario's ``initial_paths`` (a UAV without one: its
    straight line); None when it has none."""
    paths = prob.scenario.initial_paths
    if not paths:
        return None
    x = prob.straight.copy()
    for n, uid in enumerate(prob.ids):
        if uid in paths:
            through(prob.arrays, n, np.asarray(paths[uid], dtype=np.float64), x[n])
    return x


def _fan_centre(phi0: float, authors: bool) -> float:
    """The centre of a UAV's azimuth bounds (east-based, as ``decode_batch`` reads them) for a
    straight line of heading ``phi0``: the line itself; with the authors' cost (``authors``),
    where their program puts it. Their SphericalToCart.m reads the azimuth from north
    (x += r cos ψ sin φ, y += r cos ψ cos φ) around a centre taken from the east
    (atan2(Δy, Δx)), so their fan of headings is centred on 90° − phi0 in the east-based
    frame; the authors' problem is their cost over their search space (docs/interpretation.md,
    "The authors' cost")."""
    return math.pi / 2 - phi0 if authors else phi0


def build_problem(
    scenario: Scenario,
    grid: HeightGrid,
    *,
    weights: npt.NDArray[np.float64] | None = None,
    stop: npt.NDArray[np.int64] | None = None,
) -> Problem:
    """Pack ``scenario`` for the kernels; ``weights`` (S, 5) overrides every UAV's ω; ``stop``
    (a ``game.StopSignal``'s flag) lets another thread end its game early."""
    K = scenario.waypoints
    S = len(scenario.uavs)
    start = np.array([u.start for u in scenario.uavs], dtype=np.float64)
    target = np.array([u.target for u in scenario.uavs], dtype=np.float64)
    ref = np.array([scenario.reference_of(u) for u in scenario.uavs], dtype=np.float64)
    lo = np.empty((S, 3 * K))
    hi = np.empty((S, 3 * K))
    straight = np.empty((S, 3 * K))
    for n in range(S):
        delta = target[n] - start[n]
        dist = float(np.linalg.norm(delta))
        phi0 = math.atan2(delta[1], delta[0])
        fan = _fan_centre(phi0, scenario.cost_model == "authors")
        lo[n, 0::3], hi[n, 0::3] = 0.0, 2.0 * dist / K
        lo[n, 1::3], hi[n, 1::3] = -ANGLE_RANGE, ANGLE_RANGE
        lo[n, 2::3], hi[n, 2::3] = fan - ANGLE_RANGE, fan + ANGLE_RANGE
        psi = math.asin(delta[2] / dist) if dist > 0 else 0.0
        straight[n, 0::3] = dist / (K + 1)
        straight[n, 1::3] = min(max(psi, -ANGLE_RANGE), ANGLE_RANGE)
        # the straight heading among its 2π turns nearest the fan's centre, inside the fan
        turned = phi0 + 2.0 * math.pi * round((fan - phi0) / (2.0 * math.pi))
        straight[n, 2::3] = min(max(turned, fan - ANGLE_RANGE), fan + ANGLE_RANGE)
    w = scenario.window
    band = scenario.altitude
    ids = [u.id for u in scenario.uavs]
    edges = np.array(
        [(ids.index(a), ids.index(b)) for a, b in scenario.formation.edges], dtype=np.int64
    ).reshape(-1, 2)
    mu = np.array([u.edge_weights for u in scenario.uavs], dtype=np.float64).reshape(
        S, len(scenario.formation.edges)
    )
    if weights is None:
        weights = np.array([scenario.weights_of(u).as_tuple() for u in scenario.uavs])
    # Field mode's separation per pair: bodies, d_s and the buffer for the flight's drift, the
    # buffer no larger than the pair's room at its starts and targets (where nobody drifts).
    rb = np.array([u.body_radius_m for u in scenario.uavs], dtype=np.float64)
    base = rb[:, None] + rb[None, :] + scenario.safety_clearance_m
    room = np.minimum(
        np.linalg.norm(start[:, None] - start[None], axis=2),
        np.linalg.norm(target[:, None] - target[None], axis=2),
    )
    buffer = np.clip(room - base, 0.0, scenario.safety.separation_buffer_m)
    # The largest box the terrain check bounds in one go: the longest free segment's.
    reach = float(hi[:, 0::3].max())
    limits, highest, log2 = terrain_bounds(grid, band.h_min_m, reach)
    ceiling = ceiling_bounds(grid, band.h_max_m, reach)
    arrays = ProblemArrays(
        start=start,
        target=target,
        ref=ref,
        lo=lo,
        hi=hi,
        bounds=np.array([w.x_min_m, w.x_max_m, w.y_min_m, w.y_max_m, band.h_min_m, band.h_max_m]),
        obstacles=np.array(
            [(o.x, o.y, o.radius_m) for o in scenario.obstacles], dtype=np.float64
        ).reshape(-1, 3),
        rbody=rb,
        separation=np.ascontiguousarray(base + buffer),
        carried=np.zeros((S, S)),
        weights=np.ascontiguousarray(weights, dtype=np.float64),
        edges=edges,
        mu=mu,
        params=np.array(
            [
                scenario.safety_clearance_m,
                scenario.smoothness.beta1,
                scenario.smoothness.beta2,
                1.0 if scenario.safety.mode == "field" else 0.0,
                1.0 if grid.heights.min() == grid.heights.max() else 0.0,
                1.0 if scenario.cost_model == "authors" else 0.0,
            ]
        ),
        heights=grid.heights,
        grid=np.array([grid.x0, grid.y0, grid.dx, grid.dy]),
        terrain_limits=limits,
        highest=highest,
        log2=log2,
        ceiling_heights=ceiling[0],
        ceiling_limits=ceiling[1],
        ceiling_highest=ceiling[2],
        stop=np.zeros(1, dtype=np.int64) if stop is None else stop,
    )
    return Problem(scenario, arrays, ids, grid, straight, _anticipating(scenario, ids, arrays))


def _anticipating(scenario: Scenario, ids: list[str], arrays: ProblemArrays) -> ProblemArrays:
    """``arrays`` with each UAV's subtree carried: n's weights on the formation edges inside
    its subtree dropped (they do not change when the subtree moves with it) and its followers
    (and theirs) marked as moving with it."""
    S = len(ids)
    carried = np.zeros((S, S))
    mu = arrays.mu.copy()
    for n, uid in enumerate(ids):
        inside = {uid, *scenario.below(uid)}
        for m, other in enumerate(ids):
            carried[n, m] = 1.0 if other in inside and m != n else 0.0
        for e, (a, b) in enumerate(scenario.formation.edges):
            if a in inside and b in inside:
                mu[n, e] = 0.0
    return arrays._replace(mu=mu, carried=carried)


def terrain_bounds(
    grid: HeightGrid, h_min_m: float, reach_m: float
) -> tuple[Array, Array, npt.NDArray[np.int64]]:
    """What the field-mode terrain check (``kernels.field.terrain_violations``) reads:

    - limits: h_min, the longest piece solved exactly (two cells), 1/dx, 1/dy;
    - ``highest`` (L, ny, nx): a square sparse table of the grid nodes, level l at (iy, ix) the
      highest node of iy .. iy + 2^l − 1 × ix .. ix + 2^l − 1 (clipped at the edge); levels go
      up to boxes of ``reach_m`` (larger boxes are halved first), at most 10;
    - ``log2`` (n,): ⌊log2 m⌋ for m = 1 .. max(ny, nx) + 1 (entry 0 unused).
    """
    h = grid.heights
    side = min(max(h.shape), max(2, math.ceil(reach_m / grid.cell_m) + 2))
    levels = min(10, int(math.log2(side)) + 1)
    highest = np.empty((levels, *h.shape))
    highest[0] = h
    for level in range(1, levels):
        span, prev = 2 ** (level - 1), highest[level - 1]
        rows = prev.copy()
        rows[:-span] = np.maximum(prev[:-span], prev[span:])
        highest[level] = rows
        highest[level][:, :-span] = np.maximum(rows[:, :-span], rows[:, span:])
    log2 = np.zeros(max(h.shape) + 2, dtype=np.int64)
    log2[1:] = np.floor(np.log2(np.arange(1, log2.size))).astype(np.int64)
    limits = np.array([h_min_m, EXACT_PIECE_CELLS * grid.cell_m, 1.0 / grid.dx, 1.0 / grid.dy])
    return limits, highest, log2


def ceiling_bounds(grid: HeightGrid, h_max_m: float, reach_m: float) -> tuple[Array, Array, Array]:
    """What the field-mode ceiling check reads (``kernels.field.terrain_violations`` with sign
    −1): the terrain turned upside down, −heights, with its ``terrain_bounds`` for the floor
    −h_max (its sparse table holds the lowest nodes, negated)."""
    mirrored = HeightGrid(np.ascontiguousarray(-grid.heights), grid.x0, grid.y0, grid.dx, grid.dy)
    limits, lowest, _ = terrain_bounds(mirrored, -h_max_m, reach_m)
    return mirrored.heights, limits, lowest


def swarm_params(s: SwarmSettings, warm_spread: float | None = None) -> SwarmParams:
    """The kernels' settings of one swarm (``kernels.swarm.SwarmParams``)."""
    return SwarmParams(
        particles=int(s.particles),
        iterations=int(s.iterations),
        c1=float(s.c1),
        c2=float(s.c2),
        inertia=float(s.inertia_start),
        damping=float(s.inertia_damping),
        velocity_limit=float(s.velocity_limit),
        patience=int(s.patience),
        tolerance=float(s.tolerance),
        spread=float(warm_spread or 0.0),
    )
