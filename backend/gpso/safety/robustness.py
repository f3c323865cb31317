"""How far the flown formation may stray from the timed plan before a margin is gone.

The certificate's separation holds on the *timed* motion (every UAV leaves its start at t = 0
and flies leg k in T_k). A real start is skewed and a real UAV is off its timetable, so the
certificate also says how much of either it tolerates (``Robustness``):

- **start skew** τ (s): the separation of every pair holds while the UAVs' timetables are
  shifted against each other by up to τ — UAV b at p_b(t + δ) beside UAV a at p_a(t), every
  |δ| ≤ τ, a UAV waiting on its start before it leaves and on its target once there. Only the
  relative shift of a pair matters (substitute t' = t + δ_a), so a start skew and a UAV running
  late by the same seconds are one thing. Obstacle and terrain clearances do not depend on time
  (the paths are the same), so the skew is the separation's alone.
- **along-track error** (m): a UAV at most a metres ahead of or behind its timed place on its
  own path is at most a / v_min seconds off its timetable (v_min: the slowest timed leg of any
  UAV), so two of them are at most 2a / v_min apart in time: a = τ·v_min / 2.
- **across-track error** (m): a UAV anywhere within e (3-D) of its timed place touches nothing
  when e ≤ its clearance of the obstacles (a horizontal error shortens the distance to a
  cylinder by at most e), e ≤ half the pair's distance beyond r_i + r_j (both of a pair may be
  off), e ≤ the height above the terrain divided by 1 + g, g the steepest slope of the bilinear
  terrain (an error of e moves the UAV by e vertically and over at most g·e of ground), and
  e ≤ the ceiling's margin over 1 + g (the band's ceiling is a limit, not a buffer).

The skew is held to the full separation r_i + r_j + d_s, so that d_s is left for what it is
there for: the tracking error, which may use it up to contact (as the certificate's flown
checks do for the corners an autopilot cuts).

Each bound holds for that error alone; the live view measures the real margins as they are.

The skew is computed exactly for each shift δ on a grid of step ``SKEW_STEP_S``: the relative
motion of a pair is piecewise linear in t with breaks at both timetables' waypoint times, so
its closest approach is the minimum of a quadratic on each piece. Between grid shifts the
closest approach changes by at most v_max·|Δδ| (b's fastest leg), and the grid's bound uses
that (a Lipschitz bound, so the result never overstates the tolerance). A pair whose paths, as
lines in space, never come within the needed distance of each other is safe under any skew and
is not scanned; the scan stops at ``SKEW_CAP_S``.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations

import numpy as np
import numpy.typing as npt

from gpso.scenario import Check, Robustness, Scenario
from gpso.terrain import HeightGrid

__all__ = ["SKEW_CAP_S", "SKEW_STEP_S", "robustness", "steepest_slope"]

Array = npt.NDArray[np.float64]

#: Shifts scanned, seconds apart.
SKEW_STEP_S = 0.05
#: A tolerance beyond this is reported as this (a start this far apart is not a formation).
SKEW_CAP_S = 60.0


def robustness(
    scenario: Scenario,
    xyz: Array,
    times: Array,
    checks: Sequence[Check],
    terrain: HeightGrid,
) -> Robustness:
    """The plan's tolerances. ``xyz`` (S, K+2, 3) true-altitude waypoints, ``times`` (K+1,) the
    shared leg times, ``checks`` the certificate's checks of the timed plan (their smallest
    values, from which the distances to contact follow)."""
    ids = [u.id for u in scenario.uavs]
    clock = np.concatenate([[0.0], np.cumsum(times)])
    legs = np.linalg.norm(np.diff(xyz, axis=1), axis=2)  # (S, K+1)
    with np.errstate(divide="ignore", invalid="ignore"):
        speeds = np.where(times[None, :] > 0, legs / times[None, :], 0.0)
    skew, pair, when = _start_skew(scenario, xyz, clock, speeds)
    slowest = float(speeds.min()) if speeds.size else 0.0
    slope = steepest_slope(terrain)
    bounds = _contact_bounds(scenario, {c.constraint: c for c in checks}, slope)
    known = {k: max(v, 0.0) for k, v in bounds.items() if v is not None}
    across_by = min(known, key=lambda k: known[k]) if known else None
    return Robustness(
        start_skew_s=skew,
        start_skew_capped=pair is None,
        start_skew_pair=None if pair is None else [ids[pair[0]], ids[pair[1]]],
        start_skew_time_s=when,
        along_track_m=skew * slowest / 2.0,
        slowest_speed_mps=slowest,
        across_track_m=None if across_by is None else known[across_by],
        across_track_limited_by=across_by,
        terrain_slope=slope,
    )


def _contact_bounds(
    scenario: Scenario, by: dict[str, Check], slope: float
) -> dict[str, float | None]:
    """Per constraint, the largest 3-D error before contact (the ceiling: before its breach)."""

    def value(name: str) -> float | None:
        check = by.get(name)
        return None if check is None else check.value_m

    sep = by.get("separation")
    band = by.get("altitude_band")
    obstacle, ground = value("obstacle_clearance"), value("terrain_clearance")
    return {
        "obstacle_clearance": obstacle,
        # the closest pair's distance beyond its bodies (r_i + r_j = limit - d_s), shared by two
        "separation": None
        if sep is None or sep.value_m is None
        else (sep.value_m - (sep.limit_m - scenario.safety_clearance_m)) / 2.0,
        "terrain_clearance": None if ground is None else ground / (1.0 + slope),
        "altitude_band": None
        if band is None or band.margin_m is None
        else band.margin_m / (1.0 + slope),
    }


def steepest_slope(t: HeightGrid) -> float:
    """The largest |∇h| of the bilinear terrain (rise per metre): within a cell ∂h/∂x lies
    between its two x-edges' differences and ∂h/∂y between its y-edges', so the steepest is at
    most the norm of the largest of each."""
    h = t.heights
    if h.shape[0] < 2 or h.shape[1] < 2:
        return 0.0
    gx = np.abs(np.diff(h, axis=1)) / abs(t.dx)  # (ny, nx-1)
    gy = np.abs(np.diff(h, axis=0)) / abs(t.dy)  # (ny-1, nx)
    cell_x = np.maximum(gx[:-1], gx[1:])  # (ny-1, nx-1)
    cell_y = np.maximum(gy[:, :-1], gy[:, 1:])
    return float(np.sqrt(cell_x**2 + cell_y**2).max())


def _start_skew(
    scenario: Scenario, xyz: Array, clock: Array, speeds: Array
) -> tuple[float, tuple[int, int] | None, float | None]:
    """(τ, the pair that limits it, the mission time of their closest approach at the failing
    shift); the pair is None when no pair fails within ``SKEW_CAP_S``."""
    cap = SKEW_CAP_S
    best: tuple[float, tuple[int, int] | None, float | None] = (cap, None, None)
    d_s = scenario.safety_clearance_m
    for a, b in combinations(range(xyz.shape[0]), 2):
        need = scenario.uavs[a].body_radius_m + scenario.uavs[b].body_radius_m + d_s
        if _paths_apart(xyz[a], xyz[b]) >= need:
            continue  # no timing brings them closer than their paths are
        for first, second in ((a, b), (b, a)):
            tau, at = _pair_skew(xyz[first], xyz[second], clock, need, speeds[second].max())
            if tau < best[0]:
                best = (tau, (a, b), at)
    return best


def _pair_skew(
    pa: Array, pb: Array, clock: Array, need: float, vmax: float
) -> tuple[float, float | None]:
    """The largest τ ≤ cap with |p_a(t) − p_b(t + δ)| ≥ need for every t and 0 ≤ δ ≤ τ (the
    negative shifts are the pair the other way round), and the time of the failing approach."""
    n = round(SKEW_CAP_S / SKEW_STEP_S)
    chunk = 200
    previous: float | None = None
    for start in range(0, n + 1, chunk):
        shifts = np.arange(start, min(start + chunk, n + 1), dtype=np.float64) * SKEW_STEP_S
        dist, at = _closest(pa, pb, clock, shifts)
        for i, d in enumerate(dist):
            k = start + i
            # Lipschitz: between two shifts h apart the approach dips at most (d0 + d1 - v h) / 2.
            low = d if previous is None else 0.5 * (previous + d - vmax * SKEW_STEP_S)
            if low < need:  # the last shift whose interval held
                return max(k - 1, 0) * SKEW_STEP_S, float(at[i])
            previous = float(d)
    return SKEW_CAP_S, None


def _closest(pa: Array, pb: Array, clock: Array, shifts: Array) -> tuple[Array, Array]:
    """For each shift δ: the closest approach of p_a(t) and p_b(t + δ) over all t, exact (the
    relative motion is linear between the union of both timetables' breaks), and when (t)."""
    end = clock[-1]
    knots = np.concatenate(
        [np.broadcast_to(clock, (shifts.size, clock.size)), clock[None, :] - shifts[:, None]],
        axis=1,
    )
    knots = np.sort(np.clip(knots, -shifts[:, None], end), axis=1)  # (N, 2M)
    rel = np.stack(
        [
            np.interp(knots, clock, pa[:, c]) - np.interp(knots + shifts[:, None], clock, pb[:, c])
            for c in range(3)
        ],
        axis=-1,
    )  # (N, 2M, 3); before 0 a UAV waits on its start, after the end on its target
    r0, dr = rel[:, :-1], rel[:, 1:] - rel[:, :-1]
    dd = np.einsum("nij,nij->ni", dr, dr)
    s = np.clip(
        np.divide(-np.einsum("nij,nij->ni", r0, dr), dd, out=np.zeros_like(dd), where=dd > 0.0),
        0.0,
        1.0,
    )
    dist = np.linalg.norm(r0 + s[..., None] * dr, axis=2)  # (N, 2M-1)
    k = np.argmin(dist, axis=1)
    rows = np.arange(shifts.size)
    t = knots[rows, k] + s[rows, k] * (knots[rows, k + 1] - knots[rows, k])
    return dist[rows, k], t


def _paths_apart(pa: Array, pb: Array) -> float:
    """The smallest distance between the two polylines as sets of points (every segment of one
    against every segment of the other; Lumelsky's clamped closest points)."""
    p1, d1 = pa[:-1, None, :], (pa[1:] - pa[:-1])[:, None, :]
    p2, d2 = pb[None, :-1, :], (pb[1:] - pb[:-1])[None, :, :]
    r = p1 - p2
    a = np.einsum("ijk,ijk->ij", d1, d1) * np.ones((1, d2.shape[1]))
    e = np.einsum("ijk,ijk->ij", d2, d2) * np.ones((d1.shape[0], 1))
    f = np.einsum("ijk,ijk->ij", d2, r)
    c = np.einsum("ijk,ijk->ij", d1, r)
    b = np.einsum("ijk,ijk->ij", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e > 1e-12, (b * s + f) / e, 0.0)
        s = np.where(t < 0.0, np.where(a > 1e-12, np.clip(-c / a, 0.0, 1.0), 0.0), s)
        s = np.where(t > 1.0, np.where(a > 1e-12, np.clip((b - c) / a, 0.0, 1.0), 0.0), s)
        t = np.clip(t, 0.0, 1.0)
    gap = r + s[..., None] * d1 - t[..., None] * d2
    return float(np.linalg.norm(gap, axis=2).min())
