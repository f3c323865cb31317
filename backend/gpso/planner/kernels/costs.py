"""The five cost terms of UAV n (eq. 1-13, as docs/interpretation.md states them) and their sum.

Every term reads ``pts`` (S, K+2, 3) local (x, y, z_agl) of all UAVs and ``gnd`` (S, K+2) the
ground under them, so that UAV n's cost sees the others' current paths. ∞ is a real infinity:
a path is feasible iff every weighted term is finite.
"""

import numpy as np
from numba import njit

from gpso.planner.kernels.geometry import point_segment_distance

INF = np.inf


@njit(cache=True, nogil=True)
def j1_formation(P, n, pts, gnd):
    """Eq. 2-6: Σ_k Σ_e μ^(n)_e ‖(P_a(k) − P_b(k)) − (P_ar − P_br)‖², k = 1..K.

    ∞ if at some waypoint UAV n's nearest neighbour (true 3-D distance) is ≤ d_s + 2 r_n.
    """
    S = pts.shape[0]
    K = pts.shape[1] - 2
    d_min = P.params[0] + 2.0 * P.rbody[n]
    total = 0.0
    for k in range(1, K + 1):
        zn = pts[n, k, 2] + gnd[n, k]
        for m in range(S):
            if m == n:
                continue
            dx = pts[n, k, 0] - pts[m, k, 0]
            dy = pts[n, k, 1] - pts[m, k, 1]
            dz = zn - (pts[m, k, 2] + gnd[m, k])
            if dx * dx + dy * dy + dz * dz <= d_min * d_min:
                return INF
        for e in range(P.edges.shape[0]):
            w = P.mu[n, e]
            if w == 0.0:
                continue
            a = P.edges[e, 0]
            b = P.edges[e, 1]
            s = 0.0
            for c in range(3):
                v = (pts[a, k, c] - pts[b, k, c]) - (P.ref[a, c] - P.ref[b, c])
                s += v * v
            total += w * s
    return total


@njit(cache=True, nogil=True)
def j2_length(P, n, pts, gnd):
    """Eq. 7: Σ_{k=0..K} ‖P(k+1) − P(k)‖², squared true 3-D segment lengths."""
    K = pts.shape[1] - 2
    total = 0.0
    for k in range(K + 1):
        dx = pts[n, k + 1, 0] - pts[n, k, 0]
        dy = pts[n, k + 1, 1] - pts[n, k, 1]
        dz = (pts[n, k + 1, 2] + gnd[n, k + 1]) - (pts[n, k, 2] + gnd[n, k])
        total += dx * dx + dy * dy + dz * dz
    return total


@njit(cache=True, nogil=True)
def j3_threat(P, n, pts, gnd):
    """Eq. 8-9 over all K+1 segments and all cylinders: 0 beyond d_s + r_n + r_τ, the
    intrusion into that band inside it, ∞ at or within r_n + r_τ."""
    K = pts.shape[1] - 2
    ds = P.params[0]
    rn = P.rbody[n]
    total = 0.0
    for k in range(K + 1):
        ax = pts[n, k, 0]
        ay = pts[n, k, 1]
        bx = pts[n, k + 1, 0]
        by = pts[n, k + 1, 1]
        for t in range(P.obstacles.shape[0]):
            d = point_segment_distance(P.obstacles[t, 0], P.obstacles[t, 1], ax, ay, bx, by)
            inner = rn + P.obstacles[t, 2]
            if d <= inner:
                return INF
            if d <= inner + ds:
                total += inner + ds - d
    return total


@njit(cache=True, nogil=True)
def j4_altitude(P, n, pts, gnd):
    """Eq. 10: Σ_{k=1..K} |h(k) − h̄| inside [h_min, h_max], ∞ outside (h = z_agl)."""
    K = pts.shape[1] - 2
    hmin = P.bounds[4]
    hmax = P.bounds[5]
    hbar = 0.5 * (hmin + hmax)
    total = 0.0
    for k in range(1, K + 1):
        h = pts[n, k, 2]
        if h < hmin or h > hmax:
            return INF
        total += abs(h - hbar)
    return total


@njit(cache=True, nogil=True)
def _horizontal(pts, n, s):
    return pts[n, s + 1, 0] - pts[n, s, 0], pts[n, s + 1, 1] - pts[n, s, 1]


@njit(cache=True, nogil=True)
def j5_smoothness(P, n, pts, gnd):
    """Eq. 11-13: β1 Σ θ(k) + β2 Σ |φ(k) − φ(k+1)| over the K+1 segments.

    θ: angle between consecutive horizontal projections (atan2 of cross and dot, the robust form
    of eq. 11's arccos); a zero-length projection takes the nearest non-zero one before it (left
    side) or after it (right side), as the authors' code. φ: climb angle atan2(Δz, horizontal
    length) with true altitudes, ±π/2 for a vertical segment.
    """
    K = pts.shape[1] - 2
    nseg = K + 1
    turn = 0.0
    climb = 0.0
    for s in range(nseg - 1):
        j = s
        ux, uy = _horizontal(pts, n, j)
        while ux == 0.0 and uy == 0.0 and j > 0:
            j -= 1
            ux, uy = _horizontal(pts, n, j)
        j = s + 1
        vx, vy = _horizontal(pts, n, j)
        while vx == 0.0 and vy == 0.0 and j < nseg - 1:
            j += 1
            vx, vy = _horizontal(pts, n, j)
        turn += np.arctan2(abs(ux * vy - uy * vx), ux * vx + uy * vy)
    prev = 0.0
    for s in range(nseg):
        hx, hy = _horizontal(pts, n, s)
        dz = (pts[n, s + 1, 2] + gnd[n, s + 1]) - (pts[n, s, 2] + gnd[n, s])
        phi = np.arctan2(dz, np.sqrt(hx * hx + hy * hy))
        if s > 0:
            climb += abs(phi - prev)
        prev = phi
    return P.params[1] * turn + P.params[2] * climb


@njit(cache=True, nogil=True)
def cost_terms(P, n, pts, gnd, out):
    """All five unweighted terms of UAV n into ``out`` (5,), for reports and tests."""
    out[0] = j1_formation(P, n, pts, gnd)
    out[1] = j2_length(P, n, pts, gnd)
    out[2] = j3_threat(P, n, pts, gnd)
    out[3] = j4_altitude(P, n, pts, gnd)
    out[4] = j5_smoothness(P, n, pts, gnd)


@njit(cache=True, nogil=True)
def uav_cost(P, n, pts, gnd):
    """J(X_n) = Σ ω_ni J_i (eq. 1). A zero weight drops its term (so ω1 = 0 also drops the
    separation check); the first infinite term ends the evaluation with ∞."""
    w = P.weights[n]
    total = 0.0
    # Cheapest and most often infinite first.
    if w[3] != 0.0:
        total += w[3] * j4_altitude(P, n, pts, gnd)
    if w[2] != 0.0 and total < INF:
        total += w[2] * j3_threat(P, n, pts, gnd)
    if w[0] != 0.0 and total < INF:
        total += w[0] * j1_formation(P, n, pts, gnd)
    if total == INF:
        return INF
    if w[1] != 0.0:
        total += w[1] * j2_length(P, n, pts, gnd)
    if w[4] != 0.0:
        total += w[4] * j5_smoothness(P, n, pts, gnd)
    return total
