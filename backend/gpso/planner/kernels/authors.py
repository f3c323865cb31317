"""The authors' single-UAV cost (``MyCost.m`` of their public SPSO code), for the ``spso``
baseline's ``cost_model: authors``: same function, so that ``gpso bench --only d`` compares
two programs on one problem.

What differs from GPSO's terms (docs/interpretation.md, "The authors' cost"):

- heights above sea level use the DEM cell at the *rounded* pixel position (MATLAB ``round``:
  half away from zero), not a bilinear interpolation; the map is in pixel units;
- J1 is the plain 3-D length (not squared);
- J2: 0 beyond r + size + danger, ∞ within r + size, else the intrusion (danger = the
  scenario's d_s, 10 × the drone size in their model);
- J3: Σ |z − (z_min + z_max)/2| over the free waypoints, ∞ below the ground (z < 0);
- J4: in degrees, a turn counted only above 45°, a change of climb angle only above 45°; a
  zero-length horizontal projection takes the nearest non-zero one (before it on the left of a
  pair, after it on the right), and the climb angle of a segment uses that projection's
  length, as their loop leaves it.

The terms go into the five slots of GPSO's (formation 0, length, threat, altitude, smoothness)
so the weights ω are theirs (0, 5, 1, 10, 1 in ``spso-christmas``).
"""

import numpy as np

from gpso.core.jit import kernel

INF = np.inf
#: Their thresholds, in degrees.
TURN_MAX = 45.0
CLIMB_MAX = 45.0
DEG = 180.0 / np.pi


@kernel(inline=True)
def _round_half_away(v):
    return np.floor(v + 0.5) if v >= 0.0 else -np.floor(-v + 0.5)


@kernel
def _abs_altitudes(P, cand, i, z_abs):
    """z_agl + the DEM cell at the rounded position, for every point of candidate i."""
    h = P.heights
    ny, nx = h.shape
    g = P.grid
    for k in range(cand.shape[1]):
        c = int(_round_half_away(cand[0, k, i]) - g[0])
        r = int(_round_half_away(cand[1, k, i]) - g[1])
        c = min(max(c, 0), nx - 1)
        r = min(max(r, 0), ny - 1)
        z_abs[k] = cand[2, k, i] + h[r, c]


@kernel(inline=True)
def _segment_distance(cx, cy, ax, ay, bx, by):
    """Their DistP2S: centre to the segment's horizontal projection."""
    d_ab = np.sqrt((ax - bx) ** 2 + (ay - by) ** 2)
    d_ax = np.sqrt((ax - cx) ** 2 + (ay - cy) ** 2)
    d_bx = np.sqrt((bx - cx) ** 2 + (by - cy) ** 2)
    if d_ab == 0.0:
        return d_ax
    if ((ax - bx) * (cx - bx) + (ay - by) * (cy - by)) * (
        (bx - ax) * (cx - ax) + (by - ay) * (cy - ay)
    ) >= 0.0:
        return abs((bx - ax) * (cy - ay) - (by - ay) * (cx - ax)) / d_ab
    return min(d_ax, d_bx)


@kernel
def authors_terms(P, n, cand, terms, work):
    """Their J1..J4 of UAV n's candidates ``cand`` (4, K+2, N) into ``terms[1..4]`` (5, N);
    ``terms[0]`` (formation) is 0. ``work``: at least K+2 floats of scratch."""
    K2 = cand.shape[1]
    N = cand.shape[2]
    z_abs = work[:K2]
    size = P.rbody[n]
    danger = P.params[0]
    zmid = 0.5 * (P.bounds[4] + P.bounds[5])
    for i in range(N):
        _abs_altitudes(P, cand, i, z_abs)
        length = 0.0
        for k in range(K2 - 1):
            dx = cand[0, k + 1, i] - cand[0, k, i]
            dy = cand[1, k + 1, i] - cand[1, k, i]
            dz = z_abs[k + 1] - z_abs[k]
            length += np.sqrt(dx * dx + dy * dy + dz * dz)
        threat = 0.0
        for t in range(P.obstacles.shape[0]):
            outer = P.obstacles[t, 2] + size + danger
            inner = P.obstacles[t, 2] + size
            for k in range(K2 - 1):
                ax, ay = cand[0, k, i], cand[1, k, i]
                bx, by = cand[0, k + 1, i], cand[1, k + 1, i]
                d = _segment_distance(P.obstacles[t, 0], P.obstacles[t, 1], ax, ay, bx, by)
                if d > outer:
                    continue
                threat += INF if d < inner else outer - d
        altitude = 0.0
        for k in range(1, K2 - 1):
            z = cand[2, k, i]
            altitude += INF if z < 0.0 else abs(z - zmid)
        smooth = 0.0
        for a in range(K2 - 2):
            # Left: segment a, or the nearest non-zero projection before it (the last one tried
            # if none); right: segment a + 1, or the nearest non-zero one after it.
            j = a
            while True:
                ux = cand[0, j + 1, i] - cand[0, j, i]
                uy = cand[1, j + 1, i] - cand[1, j, i]
                if ux != 0.0 or uy != 0.0 or j == 0:
                    break
                j -= 1
            j = a + 1
            while True:
                vx = cand[0, j + 1, i] - cand[0, j, i]
                vy = cand[1, j + 1, i] - cand[1, j, i]
                if vx != 0.0 or vy != 0.0 or j == K2 - 2:
                    break
                j += 1
            climb1 = np.arctan2(z_abs[a + 1] - z_abs[a], np.sqrt(ux * ux + uy * uy)) * DEG
            climb2 = np.arctan2(z_abs[a + 2] - z_abs[a + 1], np.sqrt(vx * vx + vy * vy)) * DEG
            turn = np.arctan2(abs(ux * vy - uy * vx), ux * vx + uy * vy) * DEG
            if abs(turn) > TURN_MAX:
                smooth += abs(turn)
            if abs(climb2 - climb1) > CLIMB_MAX:
                smooth += abs(climb2 - climb1)
        terms[0, i] = 0.0
        terms[1, i] = length
        terms[2, i] = threat
        terms[3, i] = altitude
        terms[4, i] = smooth
