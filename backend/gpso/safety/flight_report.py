"""The flight report: a flown formation against its timed plan (the paper's field test, section
V, Figs. 11–13: flown tracks, tracking errors, speed profiles).

Input: per UAV its flown samples in the plan's local frame — mission time (the vehicle's own
UTC of each sample minus the start instant), position (x, y, altitude AMSL) and velocity —
from a live flight or from its logs (``gpso.vehicle.flight_log``): the same samples give the
same report. Measured per UAV:

- the tracking error against the timed plan (3-D distance to where the timetable puts it),
  cross-track and along-track (``gpso.safety.tracking``), RMS and largest, over the planned
  duration;
- its departure: the instant its horizontal speed first reaches ``MOVING_MPS`` near its start
  (interpolated between samples); the start skew is the spread of the departures;
- its arrival at each waypoint: the sample closest to it within the leg's neighbourhood, if
  that is within ``ARRIVED_WITHIN_M`` (else it did not get there);
- the smallest flown clearance of the obstacles (body to cylinder) and of the terrain, over
  the planned duration (not the take-off before it nor the landing after it);
and for the formation: the arrival spread per waypoint, the smallest flown separation of every
pair against r_i + r_j + d_s (on a common 0.1 s grid, positions interpolated between samples).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from gpso.safety.certificate import TimedPaths
from gpso.safety.geometry import bilinear
from gpso.safety.tracking import TimedMotion
from gpso.scenario import Plan
from gpso.terrain import HeightGrid

__all__ = ["MOVING_MPS", "FlightReport", "Flown", "UavFlown", "flight_report"]

Array = npt.NDArray[np.float64]

#: A UAV moving this fast (horizontally) has left its start.
MOVING_MPS = 0.2
#: A UAV that came this close to a waypoint has been there (m).
ARRIVED_WITHIN_M = 3.0
#: The grid the pairs' separation is measured on (s).
GRID_S = 0.1
#: Points per UAV kept in ``FlightReport.series`` (the numbers are over every sample).
SERIES_POINTS = 2000


class Flown(BaseModel):
    """One UAV's flown samples: mission time (s), local x, y, altitude AMSL (m), velocity
    north, east, down (m/s) — as arrays of equal length."""

    model_config = ConfigDict(arbitrary_types_allowed=True)

    t: Array
    xyz: Array
    vel_ned: Array


class UavFlown(BaseModel):
    """One UAV's flight against its plan."""

    uav: str
    samples: int
    rms_error_m: float | None = Field(description="3-D distance to the timed place, RMS.")
    max_error_m: float | None
    rms_cross_m: float | None = Field(description="Distance from the planned path, RMS.")
    max_cross_m: float | None
    max_ahead_s: float | None = Field(description="Largest |ahead or behind the timetable|.")
    departure_s: float | None = Field(description="Mission time it left its start.")
    arrivals_s: list[float | None] = Field(description="Mission time at waypoints 1 .. K+1.")
    min_obstacle_clearance_m: float | None
    min_agl_m: float | None


class FlightReport(BaseModel):
    """The formation's flight against its plan; ``series`` holds the pictures' data."""

    scenario: str
    planned_duration_s: float
    start_skew_s: float | None = Field(description="Latest minus earliest departure.")
    uavs: list[UavFlown]
    arrival_spread_s: list[float | None] = Field(description="Per waypoint k = 1 .. K+1.")
    min_separation_m: float | None
    min_separation_margin_m: float | None = Field(
        description="Smallest flown distance minus r_i + r_j + d_s (≥ 0: held throughout)."
    )
    min_separation_pair: list[str] | None
    series: dict[str, dict[str, list[float]]] = Field(
        default_factory=dict,
        description="Per UAV, thinned to SERIES_POINTS: t, error, cross (over the planned "
        "flight); flown_t, x, y, speed (flown horizontal) and planned_speed (every sample).",
    )


def flight_report(plan: Plan, terrain: HeightGrid, flown: dict[str, Flown]) -> FlightReport:
    """The report of ``plan``'s formation flown as ``flown`` (by UAV id)."""
    paths = TimedPaths.of(plan)
    motion = TimedMotion(paths.xyz, paths.times)
    sc = plan.scenario
    uavs, series = [], {}
    for n, u in enumerate(plan.uavs):
        f = flown.get(u.id)
        if f is None or f.t.size == 0:
            uavs.append(_nothing(u.id, paths.times.size))
            continue
        row, data = _one(plan, n, f, motion, terrain)
        uavs.append(row)
        series[u.id] = data
    departures = [r.departure_s for r in uavs if r.departure_s is not None]
    spread: list[float | None] = []
    for k in range(paths.times.size):
        at = [a for r in uavs if (a := r.arrivals_s[k]) is not None]
        spread.append(float(max(at) - min(at)) if len(at) == len(uavs) and at else None)
    sep = _separation(plan, flown, motion.duration_s)
    return FlightReport(
        scenario=sc.name,
        planned_duration_s=motion.duration_s,
        start_skew_s=float(max(departures) - min(departures))
        if len(departures) == len(uavs)
        else None,
        uavs=uavs,
        arrival_spread_s=spread,
        min_separation_m=None if sep is None else sep[0],
        min_separation_margin_m=None if sep is None else sep[1],
        min_separation_pair=None if sep is None else sep[2],
        series=series,
    )


def _nothing(uav: str, legs: int) -> UavFlown:
    return UavFlown(
        uav=uav,
        samples=0,
        rms_error_m=None,
        max_error_m=None,
        rms_cross_m=None,
        max_cross_m=None,
        max_ahead_s=None,
        departure_s=None,
        arrivals_s=[None] * legs,
        min_obstacle_clearance_m=None,
        min_agl_m=None,
    )


def _one(
    plan: Plan, n: int, f: Flown, motion: TimedMotion, terrain: HeightGrid
) -> tuple[UavFlown, dict[str, list[float]]]:
    sc = plan.scenario
    uav = sc.uavs[n]
    during = (f.t >= 0.0) & (f.t <= motion.duration_s)
    err, cross, ahead = [], [], []
    for t, p in zip(f.t[during], f.xyz[during], strict=True):
        d = motion.deviation(n, float(t), p)
        err.append(float(np.linalg.norm(p - d.planned)))
        cross.append(d.cross_m)
        ahead.append(d.ahead_s)
    speed = np.hypot(f.vel_ned[:, 0], f.vel_ned[:, 1])
    wp = motion.xyz[n]
    arrivals: list[float | None] = []
    for k in range(1, wp.shape[0]):
        window = (f.t >= motion.clock[k - 1]) & (
            f.t <= motion.clock[min(k + 1, wp.shape[0] - 1)] + 30.0
        )
        if not window.any():
            arrivals.append(None)
            continue
        gap = np.linalg.norm(f.xyz[window] - wp[k], axis=1)
        i = int(np.argmin(gap))
        # a UAV that never came near the waypoint (held, turned back) did not arrive there
        arrivals.append(float(f.t[window][i]) if gap[i] <= ARRIVED_WITHIN_M else None)
    # clearances over the planned flight (the take-off before it and the landing after it are
    # not the plan's)
    xyz = f.xyz[during]
    clear = None
    for ob in sc.obstacles:
        dist = np.hypot(xyz[:, 0] - ob.x, xyz[:, 1] - ob.y) - ob.radius_m - uav.body_radius_m
        if dist.size:
            clear = float(dist.min()) if clear is None else min(clear, float(dist.min()))
    agl = xyz[:, 2] - bilinear(terrain, xyz[:, 0], xyz[:, 1])
    # the timed plan's horizontal speed, leg by leg (a step per leg), 0 before and after
    horizontal = np.linalg.norm(np.diff(wp[:, :2], axis=0), axis=1) / np.diff(motion.clock)
    leg = np.searchsorted(motion.clock, f.t, side="right") - 1
    inside = (leg >= 0) & (leg < horizontal.size)
    planned_speed = np.where(inside, horizontal[np.clip(leg, 0, horizontal.size - 1)], 0.0)
    row = UavFlown(
        uav=uav.id,
        samples=int(f.t.size),
        rms_error_m=_rms(err),
        max_error_m=max(err) if err else None,
        rms_cross_m=_rms(cross),
        max_cross_m=max(cross) if cross else None,
        max_ahead_s=max(abs(a) for a in ahead) if ahead else None,
        departure_s=_departure(f, wp[0]),
        arrivals_s=arrivals,
        min_obstacle_clearance_m=clear,
        min_agl_m=float(agl.min()) if agl.size else None,
    )
    every = _thin(int(during.sum()))
    whole = _thin(f.t.size)
    data = {
        "t": f.t[during][::every].tolist(),
        "error": err[::every],
        "cross": cross[::every],
        "flown_t": f.t[::whole].tolist(),
        "x": f.xyz[::whole, 0].tolist(),
        "y": f.xyz[::whole, 1].tolist(),
        "speed": speed[::whole].tolist(),
        "planned_speed": planned_speed[::whole].tolist(),
    }
    return row, data


def _thin(n: int) -> int:
    """The stride that leaves at most ``SERIES_POINTS`` of ``n`` samples for the pictures."""
    return max(1, -(-n // SERIES_POINTS))


def _rms(values: list[float]) -> float | None:
    return float(np.sqrt(np.mean(np.square(values)))) if values else None


def _departure(f: Flown, start: Array) -> float | None:
    """The first instant, near the start and around the planned departure, at which the
    horizontal speed reaches MOVING_MPS (interpolated between the two samples around it)."""
    speed = np.hypot(f.vel_ned[:, 0], f.vel_ned[:, 1])
    near = np.hypot(f.xyz[:, 0] - start[0], f.xyz[:, 1] - start[1]) <= 3.0
    candidates = np.flatnonzero((f.t >= -5.0) & near & (speed >= MOVING_MPS))
    for i in candidates:
        if i == 0 or speed[i - 1] >= MOVING_MPS:
            continue
        s0, s1, t0, t1 = speed[i - 1], speed[i], f.t[i - 1], f.t[i]
        return float(t0 + (MOVING_MPS - s0) / (s1 - s0) * (t1 - t0))
    return None


def _separation(
    plan: Plan, flown: dict[str, Flown], duration: float
) -> tuple[float, float, list[str]] | None:
    """(smallest distance, its margin over r_i + r_j + d_s, the pair) on a common grid."""
    sc = plan.scenario
    best: tuple[float, float, list[str]] | None = None
    for a, b in combinations(range(len(plan.uavs)), 2):
        fa, fb = flown.get(plan.uavs[a].id), flown.get(plan.uavs[b].id)
        if fa is None or fb is None or fa.t.size < 2 or fb.t.size < 2:
            continue
        lo = max(fa.t[0], fb.t[0], 0.0)
        hi = min(fa.t[-1], fb.t[-1], duration)
        if hi <= lo:
            continue
        grid = np.arange(lo, hi + GRID_S / 2, GRID_S)
        pa = np.stack([np.interp(grid, fa.t, fa.xyz[:, c]) for c in range(3)], axis=1)
        pb = np.stack([np.interp(grid, fb.t, fb.xyz[:, c]) for c in range(3)], axis=1)
        d = float(np.linalg.norm(pa - pb, axis=1).min())
        need = sc.uavs[a].body_radius_m + sc.uavs[b].body_radius_m + sc.safety_clearance_m
        if best is None or d - need < best[1]:
            best = (d, d - need, [plan.uavs[a].id, plan.uavs[b].id])
    return best
