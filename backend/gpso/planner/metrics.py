"""Plan metrics: clearances, continuous separation, AGL along segments, FFI (eq. 25).

All take waypoints ``pts`` (S, K+2, 3) local (x, y, z_agl) and ``gnd`` (S, K+2) the ground under
them; true altitude = ground + z_agl, and a UAV flies straight between true-altitude waypoints.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from gpso.planner.kernels.costs import obstacle_distances
from gpso.scenario import Scenario
from gpso.terrain import HeightGrid

__all__ = [
    "ffi",
    "min_agl_along_segments",
    "min_obstacle_clearance",
    "min_separation",
]

Array = npt.NDArray[np.float64]


def _true(pts: Array, gnd: Array) -> Array:
    xyz = pts.copy()
    xyz[..., 2] += gnd
    return xyz


def min_obstacle_clearance(scenario: Scenario, pts: Array) -> float | None:
    """Smallest horizontal gap between a UAV's body and an obstacle's surface along any segment:
    min over UAVs n, segments, obstacles τ of d − r_τ − r_n (negative: a collision)."""
    if not scenario.obstacles:
        return None
    # All UAVs' paths as one batch of candidates (x, y are all eq. 8 reads).
    cand = np.zeros((4, pts.shape[1], pts.shape[0]))
    cand[0], cand[1] = pts[..., 0].T, pts[..., 1].T
    obstacles = np.array([(o.x, o.y, o.radius_m) for o in scenario.obstacles])
    dist = np.empty((len(obstacles), pts.shape[1] - 1, pts.shape[0]))
    obstacle_distances(obstacles, cand, dist, np.empty(3 * pts.shape[1] * pts.shape[0]))
    body = np.array([u.body_radius_m for u in scenario.uavs])
    gap = dist - obstacles[:, 2][:, None, None] - body[None, None, :]
    return float(gap.min())


def min_separation(pts: Array, gnd: Array) -> float | None:
    """Smallest centre distance between two UAVs along the timed trajectories.

    With Algorithm 4's speeds all UAVs start and end segment k together, so the relative position
    of two UAVs is linear in time along it and the closest approach is the minimum of a
    quadratic: exact, not sampled.
    """
    S = pts.shape[0]
    if S < 2:
        return None
    xyz = _true(pts, gnd)
    best = math.inf
    for a in range(S):
        for b in range(a + 1, S):
            rel = xyz[a] - xyz[b]  # (K+2, 3)
            r0, dr = rel[:-1], np.diff(rel, axis=0)
            denom = np.einsum("ij,ij->i", dr, dr)
            tau = np.divide(
                -np.einsum("ij,ij->i", r0, dr), denom, out=np.zeros_like(denom), where=denom > 0
            )
            tau = np.clip(tau, 0.0, 1.0)
            closest = np.linalg.norm(r0 + tau[:, None] * dr, axis=1)
            best = min(best, float(closest.min()))
    return best


def min_agl_along_segments(pts: Array, gnd: Array, grid: HeightGrid) -> float:
    """Lowest height above the terrain anywhere along the paths, sampled every half DEM cell."""
    xyz = _true(pts, gnd)
    step = grid.cell_m / 2.0
    best = math.inf
    for n in range(xyz.shape[0]):
        for k in range(xyz.shape[1] - 1):
            a, b = xyz[n, k], xyz[n, k + 1]
            samples = max(2, math.ceil(math.hypot(*(b[:2] - a[:2])) / step) + 1)
            t = np.linspace(0.0, 1.0, samples)
            line = a[None, :] + t[:, None] * (b - a)[None, :]
            ground = grid.sample(line[:, 0], line[:, 1])
            best = min(best, float((line[:, 2] - ground).min()))
    return best


def ffi(scenario: Scenario, pts: Array) -> dict[str, list[float]]:
    """ξ_n(k) = ‖P(k) − P_r‖²_{L_n} / ‖P_r‖²_{L_n} at every waypoint k = 0..K+1 (eq. 25).

    Both norms are written per edge (L_n = D diag(μ^(n)) Dᵀ): the numerator is UAV n's formation
    error at waypoint k, the denominator the weighted squared edge lengths of the reference
    shape. 0 for a UAV whose weights are all zero.
    """
    ids = [u.id for u in scenario.uavs]
    ref = np.array([scenario.reference_of(u) for u in scenario.uavs])
    edges = [(ids.index(a), ids.index(b)) for a, b in scenario.formation.edges]
    out: dict[str, list[float]] = {}
    for uav in scenario.uavs:
        num = np.zeros(pts.shape[1])
        den = 0.0
        for e, (a, b) in enumerate(edges):
            mu = uav.edge_weights[e]
            if mu == 0.0:
                continue
            d_ref = ref[a] - ref[b]
            num += mu * np.sum((pts[a] - pts[b] - d_ref) ** 2, axis=1)
            den += mu * float(d_ref @ d_ref)
        out[uav.id] = (num / den).tolist() if den > 0 else [0.0] * pts.shape[1]
    return out
