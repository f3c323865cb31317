"""Path decoding (spherical vectors → waypoints) and the problem's array bundle.

A UAV's decision vector ``x`` has 3K entries, segment k's (r_k, ψ_k, φ_k) at ``x[3k:3k+3]``:
length, elevation and azimuth (from east, counter-clockwise). Waypoints are (x, y, z_agl); the
kernels carry the ground elevation under each point beside them so that lengths, climb angles
and separations use the true altitude ground + z_agl.

Layouts: all UAVs' paths ``pts`` (S, K+2, 3) with ``gnd`` (S, K+2); a batch of N candidate
paths of one UAV ``cand`` (4, K+2, N) = x, y, z_agl, ground, candidates innermost.
"""

from typing import NamedTuple

import numpy as np

from gpso.core.jit import kernel
from gpso.planner.kernels.trig import sincos
from gpso.terrain import ground_at


class ProblemArrays(NamedTuple):
    """Everything the cost kernels read, as plain arrays (S UAVs, K waypoints, M edges).

    start, target, ref: (S, 3) local (x, y, z_agl); lo, hi: (S, 3K) decision bounds;
    bounds: (xmin, xmax, ymin, ymax, hmin, hmax); obstacles: (T, 3) (x, y, radius);
    rbody: (S,); separation: (S, S) field mode's centre distance per pair (r_n + r_m + d_s plus
    the flight buffer); carried: (S, S) 1.0 where UAV m moves with n when n is scored, so that
    their separation is not n's concern (``Problem.anticipating``; all 0 in the plain arrays);
    weights: (S, 5) ω; edges: (M, 2) int64 (head, tail); mu: (S, M) μ^(n);
    params: (d_s, β1, β2, field mode 0/1, flat terrain 0/1, the authors' cost 0/1);
    heights + grid (x0, y0, dx, dy): the terrain; terrain_limits, highest, log2: its bounds
    for the field-mode terrain check (``problem.terrain_bounds``,
    ``kernels.field.terrain_violations``); ceiling_heights, ceiling_limits, ceiling_highest: the
    same for the band's ceiling, of the terrain turned upside down (``problem.ceiling_bounds``);
    stop: (1,) int64, set non-zero by another thread to
    end the game early (``game.StopSignal``; ``kernels.nash`` reads it per leader candidate and
    per inner iteration).
    """

    start: np.ndarray
    target: np.ndarray
    ref: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    bounds: np.ndarray
    obstacles: np.ndarray
    rbody: np.ndarray
    separation: np.ndarray
    carried: np.ndarray
    weights: np.ndarray
    edges: np.ndarray
    mu: np.ndarray
    params: np.ndarray
    heights: np.ndarray
    grid: np.ndarray
    terrain_limits: np.ndarray
    highest: np.ndarray
    log2: np.ndarray
    ceiling_heights: np.ndarray
    ceiling_limits: np.ndarray
    ceiling_highest: np.ndarray
    stop: np.ndarray


@kernel
def clamp(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@kernel
def decode_batch(P, n, X, cand):
    """Decode UAV n's candidates ``X`` (3K, N) into ``cand`` (4, K+2, N): x, y, z_agl, ground.

    P(k) = P(k−1) + r (cos ψ cos φ, cos ψ sin φ, sin ψ), each coordinate clamped to the window
    and z to [h_min, h_max]; P(0) is the start and P(K+1) the target. The loops over
    candidates are innermost, so they run in SIMD lanes.
    """
    K = X.shape[0] // 3
    N = X.shape[1]
    b = P.bounds
    x_lo, x_hi, y_lo, y_hi, z_lo, z_hi = b[0], b[1], b[2], b[3], b[4], b[5]
    g = P.grid
    for c in range(3):
        s0 = P.start[n, c]
        t0 = P.target[n, c]
        for i in range(N):
            cand[c, 0, i] = s0
            cand[c, K + 1, i] = t0
    # The running point lives in its own arrays: a loop that reads and writes the same array
    # (cand[., k] → cand[., k+1]) defeats LLVM's alias analysis and does not vectorise.
    px = np.full(N, P.start[n, 0])
    py = np.full(N, P.start[n, 1])
    pz = np.full(N, P.start[n, 2])
    for k in range(K):
        r_k = X[3 * k]
        psi_k = X[3 * k + 1]
        phi_k = X[3 * k + 2]
        out_x = cand[0, k + 1]
        out_y = cand[1, k + 1]
        out_z = cand[2, k + 1]
        for i in range(N):
            r = r_k[i]
            s_psi, c_psi = sincos(psi_k[i])
            s_phi, c_phi = sincos(phi_k[i])
            h = r * c_psi
            x = clamp(px[i] + h * c_phi, x_lo, x_hi)
            y = clamp(py[i] + h * s_phi, y_lo, y_hi)
            z = clamp(pz[i] + r * s_psi, z_lo, z_hi)
            px[i] = x
            py[i] = y
            pz[i] = z
            out_x[i] = x
            out_y[i] = y
            out_z[i] = z
    h = P.heights
    if P.params[4] != 0.0:  # flat ground
        cand[3] = h[0, 0]
        return
    # The end points are the same for every candidate: their ground is looked up once.
    g_start = ground_at(h, g[0], g[1], g[2], g[3], P.start[n, 0], P.start[n, 1])
    g_target = ground_at(h, g[0], g[1], g[2], g[3], P.target[n, 0], P.target[n, 1])
    for i in range(N):
        cand[3, 0, i] = g_start
        cand[3, K + 1, i] = g_target
    for k in range(1, K + 1):
        xs = cand[0, k]
        ys = cand[1, k]
        out_g = cand[3, k]
        for i in range(N):
            out_g[i] = ground_at(h, g[0], g[1], g[2], g[3], xs[i], ys[i])


@kernel
def through(P, n, way, out):
    """The decision vector ``out`` (3K,) of UAV n that flies from its start through the
    waypoints ``way[1..K]`` ((K+2, 3), x, y, z_agl) as closely as its bounds allow: each
    segment's (r, ψ, φ) clamped to n's bounds, and aimed from where the previous one really
    ends (as ``decode_batch`` puts it), so that a clamped segment is made up for by the next."""
    K = out.shape[0] // 3
    px = P.start[n, 0]
    py = P.start[n, 1]
    pz = P.start[n, 2]
    for k in range(K):
        dx = way[k + 1, 0] - px
        dy = way[k + 1, 1] - py
        dz = way[k + 1, 2] - pz
        h = np.sqrt(dx * dx + dy * dy)
        r = np.sqrt(h * h + dz * dz)
        out[3 * k] = clamp(r, P.lo[n, 3 * k], P.hi[n, 3 * k])
        out[3 * k + 1] = clamp(np.arctan2(dz, h), P.lo[n, 3 * k + 1], P.hi[n, 3 * k + 1])
        # The azimuth nearest the bounds' centre among its 2π turns, then clamped.
        mid = 0.5 * (P.lo[n, 3 * k + 2] + P.hi[n, 3 * k + 2])
        phi = np.arctan2(dy, dx)
        phi += 2.0 * np.pi * np.round((mid - phi) / (2.0 * np.pi))
        phi = clamp(phi, P.lo[n, 3 * k + 2], P.hi[n, 3 * k + 2])
        out[3 * k + 2] = phi
        r = out[3 * k]
        s_psi, c_psi = sincos(out[3 * k + 1])
        s_phi, c_phi = sincos(phi)
        b = P.bounds
        px = clamp(px + r * c_psi * c_phi, b[0], b[1])
        py = clamp(py + r * c_psi * s_phi, b[2], b[3])
        pz = clamp(pz + r * s_psi, b[4], b[5])


@kernel
def formation_seed(P, n, leader, pts, out):
    """The decision vector ``out`` (3K,) of UAV n that flies ``leader``'s waypoints in ``pts``
    shifted by the formation offset ref_n − ref_leader: the path on which J1's term for the
    edge between the two is zero (``through`` those points).

    The inner game and the best-response search seed a particle with it: with the leader's path
    fixed, tracking it is the obvious strategy of a follower, and a random swarm seldom finds it
    exactly (issue #14)."""
    way = np.empty((pts.shape[1], 3))
    for k in range(pts.shape[1]):
        for c in range(3):
            way[k, c] = pts[leader, k, c] + P.ref[n, c] - P.ref[leader, c]
    through(P, n, way, out)


@kernel
def as_candidates(pts, gnd, n):
    """UAV n's path from ``pts`` (S, K+2, 3) and ``gnd`` as a one-candidate batch (4, K+2, 1)."""
    K2 = pts.shape[1]
    cand = np.empty((4, K2, 1))
    for k in range(K2):
        for c in range(3):
            cand[c, k, 0] = pts[n, k, c]
        cand[3, k, 0] = gnd[n, k]
    return cand


@kernel
def decode(P, n, x, pts, gnd):
    """Decode one decision vector ``x`` (3K,) of UAV n into ``pts[n]`` and ``gnd[n]``."""
    D = x.shape[0]
    X = np.empty((D, 1))
    for d in range(D):
        X[d, 0] = x[d]
    cand = np.empty((4, D // 3 + 2, 1))
    decode_batch(P, n, X, cand)
    for k in range(cand.shape[1]):
        for c in range(3):
            pts[n, k, c] = cand[c, k, 0]
        gnd[n, k] = cand[3, k, 0]
