"""Path decoding (spherical vectors → waypoints) and the problem's array bundle.

A UAV's decision vector ``x`` has 3K entries, segment k's (r_k, ψ_k, φ_k) at ``x[3k:3k+3]``:
length, elevation and azimuth (from east, counter-clockwise). Waypoints are (x, y, z_agl); the
kernels carry the ground elevation under each point beside them so that lengths, climb angles
and separations use the true altitude ground + z_agl.
"""

from typing import NamedTuple

import numpy as np
from numba import njit

from gpso.terrain import ground_at


class ProblemArrays(NamedTuple):
    """Everything the cost kernels read, as plain arrays (S UAVs, K waypoints, M edges).

    start, target, ref: (S, 3) local (x, y, z_agl); lo, hi: (S, 3K) decision bounds;
    bounds: (xmin, xmax, ymin, ymax, hmin, hmax); obstacles: (T, 3) (x, y, radius);
    rbody: (S,); weights: (S, 5) ω; edges: (M, 2) int64 (head, tail); mu: (S, M) μ^(n);
    params: (d_s, β1, β2); heights + grid (x0, y0, dx, dy): the terrain.
    """

    start: np.ndarray
    target: np.ndarray
    ref: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    bounds: np.ndarray
    obstacles: np.ndarray
    rbody: np.ndarray
    weights: np.ndarray
    edges: np.ndarray
    mu: np.ndarray
    params: np.ndarray
    heights: np.ndarray
    grid: np.ndarray


@njit(cache=True, nogil=True)
def clamp(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True, nogil=True)
def decode(P, n, x, pts, gnd):
    """Decode UAV n's decision vector ``x`` into ``pts[n]`` (K+2, 3) and ``gnd[n]`` (K+2,).

    P(k) = P(k−1) + r (cos ψ cos φ, cos ψ sin φ, sin ψ), each coordinate clamped to the window
    and z to [h_min, h_max]; P(0) is the start and P(K+1) the target.
    """
    K = x.shape[0] // 3
    b = P.bounds
    g = P.grid
    px = P.start[n, 0]
    py = P.start[n, 1]
    pz = P.start[n, 2]
    pts[n, 0, 0] = px
    pts[n, 0, 1] = py
    pts[n, 0, 2] = pz
    for k in range(K):
        r = x[3 * k]
        psi = x[3 * k + 1]
        phi = x[3 * k + 2]
        h = r * np.cos(psi)
        px = clamp(px + h * np.cos(phi), b[0], b[1])
        py = clamp(py + h * np.sin(phi), b[2], b[3])
        pz = clamp(pz + r * np.sin(psi), b[4], b[5])
        pts[n, k + 1, 0] = px
        pts[n, k + 1, 1] = py
        pts[n, k + 1, 2] = pz
    pts[n, K + 1, 0] = P.target[n, 0]
    pts[n, K + 1, 1] = P.target[n, 1]
    pts[n, K + 1, 2] = P.target[n, 2]
    for k in range(K + 2):
        gnd[n, k] = ground_at(P.heights, g[0], g[1], g[2], g[3], pts[n, k, 0], pts[n, k, 1])


@njit(cache=True, nogil=True)
def point_segment_distance(cx, cy, ax, ay, bx, by):
    """Distance from C to segment AB in the plane, as eq. 8 defines it.

    The perpendicular distance when the foot of the perpendicular falls inside the segment
    (𝒜 ≥ 0), else the nearer end point; ‖C − A‖ for a degenerate segment.
    """
    ux = bx - ax
    uy = by - ay
    seg = np.sqrt(ux * ux + uy * uy)
    if seg == 0.0:
        return np.sqrt((cx - ax) ** 2 + (cy - ay) ** 2)
    a = (ux * (cx - ax) + uy * (cy - ay)) * ((ax - bx) * (cx - bx) + (ay - by) * (cy - by))
    if a >= 0.0:
        return abs(ux * (ay - cy) - (ax - cx) * uy) / seg
    return min(np.sqrt((cx - ax) ** 2 + (cy - ay) ** 2), np.sqrt((cx - bx) ** 2 + (cy - by) ** 2))
