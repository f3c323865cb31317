"""The safety certificate of a plan: every constraint measured along the whole trajectories.

Planned (the timed motion of Algorithm 4: on leg k every UAV flies from its waypoint k to
k + 1 in the same T_k):
- obstacle clearance: horizontal distance from each cylinder's surface to each UAV's body,
  ≥ d_s on every leg;
- separation: centre distance of every pair, ≥ r_i + r_j + d_s at every instant;
- terrain clearance: height above the bilinear terrain, ≥ h_min everywhere on every leg;
- altitude band's ceiling: height above the bilinear terrain ≤ h_max everywhere on every leg
  (over a valley a straight leg is higher above the ground than at either end); the highest
  point of each path, where and when, is reported beside the checks.
Tolerances (``gpso.safety.robustness``): the start skew and the along- and across-track errors
under which those margins still hold.
Flown (``gpso.safety.flight``: the missions as ArduCopter flies them):
- flown separation: ≥ r_i + r_j + d_s at every instant;
- flown obstacle and terrain clearance: no contact (≥ 0): corner cutting may eat into d_s and
  h_min, which are there to absorb it, but must not reach the body.

All in plain NumPy (``gpso.safety.geometry``), independent of the planner's kernels, so that
the two cross-check each other.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import numpy.typing as npt

from gpso.safety.flight import Flight, fly
from gpso.safety.geometry import (
    bilinear,
    closest_approach,
    cylinder_distance,
    highest_above_terrain,
    lowest_above_terrain,
)
from gpso.safety.robustness import robustness
from gpso.safety.timing import leg_commands
from gpso.scenario import (
    Certificate,
    Check,
    Constraint,
    FlightModel,
    FlownFlight,
    PathHighest,
    Place,
    Plan,
    Scenario,
)
from gpso.terrain import HeightGrid

__all__ = ["TimedPaths", "certify", "field_safe"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TimedPaths:
    """A plan's trajectories: waypoints (S, K+2, 3) local x, y, z_agl with the ground under
    them (S, K+2), and the shared leg times T_k (K+1,)."""

    ids: list[str]
    pts: Array
    gnd: Array
    times: Array

    @classmethod
    def of(cls, plan: Plan) -> TimedPaths:
        """The trajectories of a plan.json."""
        return cls(
            ids=[u.id for u in plan.uavs],
            pts=np.array([u.waypoints for u in plan.uavs], dtype=np.float64),
            gnd=np.array([u.ground for u in plan.uavs], dtype=np.float64),
            times=np.array(plan.segment_times, dtype=np.float64),
        )

    @property
    def xyz(self) -> Array:
        """True-altitude waypoints (S, K+2, 3)."""
        out = self.pts.copy()
        out[..., 2] += self.gnd
        return out

    def clock(self, leg: int, s: float) -> float:
        """Mission time at fraction s of leg ``leg``."""
        return float(self.times[:leg].sum() + s * self.times[leg])


def certify(
    scenario: Scenario,
    paths: TimedPaths,
    terrain: HeightGrid,
    commands: tuple[Array, Array] | None = None,
    models: Sequence[FlightModel] | None = None,
) -> Certificate:
    """Measure every constraint of ``scenario``'s field-safety model on ``paths``.

    ``commands``: the missions' horizontal speed and hold per leg, each (S, K+1), as the
    vehicles will be told them (default: ``timing.leg_commands`` with the default speed
    limits, which is what ``gpso.vehicle.layout`` writes by default). ``models``: how each UAV
    flies (its vehicle's parameters, read by the probe; default: the scenario's flight model
    for every UAV).
    """
    m = _measure(scenario, paths, terrain, commands, models)
    return Certificate(
        mode=scenario.safety.mode,
        field_safe=all(c.passed for c in m.checks),
        checks=m.checks,
        flown=_flown_summary(scenario, paths, m.flight, m.flown),
        highest_agl=m.highest,
        robustness=robustness(scenario, paths.xyz, paths.times, m.checks, terrain),
    )


def field_safe(scenario: Scenario, paths: TimedPaths, terrain: HeightGrid) -> bool:
    """What ``certify`` would say of ``paths`` as ``field_safe`` (its checks, default commands
    and flight model), without the tolerances and the flight's summary, which take as long
    again: for the planner's refinement, which asks it after every round."""
    return all(c.passed for c in _measure(scenario, paths, terrain, None, None).checks)


@dataclass(frozen=True)
class _Measured:
    checks: list[Check]
    flight: Flight
    flown: _Flown
    highest: list[PathHighest]


def _measure(
    scenario: Scenario,
    paths: TimedPaths,
    terrain: HeightGrid,
    commands: tuple[Array, Array] | None,
    models: Sequence[FlightModel] | None,
) -> _Measured:
    """Every check of the certificate, on the planned and on the flown trajectories."""
    xyz = paths.xyz
    model: FlightModel | Sequence[FlightModel] = models or scenario.safety.flight
    speeds, holds = leg_commands(xyz, paths.times, model) if commands is None else commands
    flight = fly(xyz, speeds, holds, model, float(paths.times.sum()))
    flown = _Flown(
        pairs=_flown_pairs(scenario, flight),
        obstacles=_flown_obstacles(scenario, flight),
        terrain=_flown_terrain(flight, terrain),
    )
    highest = _highest_per_path(paths, xyz, terrain)
    checks = [
        _obstacles(scenario, paths, xyz),
        _separation(scenario, paths, xyz),
        _terrain(scenario, paths, xyz, terrain),
        _ceiling(scenario, highest),
        *_flown(paths, flight, flown),
    ]
    return _Measured(checks, flight, flown, highest)


def _check(
    constraint: Constraint,
    value: float | None,
    limit: float,
    where: Place | None,
    what: str,
    upper: bool = False,
) -> Check:
    if value is None:
        return Check(
            constraint=constraint,
            value_m=None,
            limit_m=limit,
            margin_m=None,
            passed=True,
            where=None,
            message=f"{what}: nothing to check",
        )
    margin = limit - value if upper else value - limit
    passed = margin >= -1e-9
    place = ""
    if where is not None:
        who = " and ".join(where.uavs) + (f" at {where.obstacle}" if where.obstacle else "")
        place = f" ({who}, leg {where.segment}, t = {where.time_s:.1f} s)"
    verdict = "holds" if passed else "FAILS"
    message = (
        f"{what} {verdict}: {'largest' if upper else 'smallest'} {value:.2f} m, "
        f"{'limit' if upper else 'needed'} {limit:.2f} m{place}"
    )
    return Check(
        constraint=constraint,
        value_m=value,
        limit_m=limit,
        margin_m=margin,
        passed=passed,
        where=where,
        message=message,
    )


def _place(
    paths: TimedPaths, xyz: Array, uavs: list[int], leg: int, s: float, **extra: str
) -> Place:
    p = xyz[uavs[0], leg] + s * (xyz[uavs[0], leg + 1] - xyz[uavs[0], leg])
    return Place(
        uavs=[paths.ids[u] for u in uavs],
        segment=leg,
        time_s=paths.clock(leg, s),
        x_m=float(p[0]),
        y_m=float(p[1]),
        alt_amsl_m=float(p[2]),
        **extra,
    )


def _obstacles(scenario: Scenario, paths: TimedPaths, xyz: Array) -> Check:
    d_s = scenario.safety_clearance_m
    best: tuple[float, Place] | None = None
    for n, uav in enumerate(scenario.uavs):
        for ob in scenario.obstacles:
            dist, s = cylinder_distance(xyz[n, :, :2], np.array([ob.x, ob.y]))
            gap = dist - ob.radius_m - uav.body_radius_m
            k = int(np.argmin(gap))
            if best is None or gap[k] < best[0]:
                best = (float(gap[k]), _place(paths, xyz, [n], k, float(s[k]), obstacle=ob.name))
    return _check(
        "obstacle_clearance",
        None if best is None else best[0],
        d_s,
        None if best is None else best[1],
        "obstacle clearance",
    )


def _pair_need(scenario: Scenario, a: int, b: int) -> float:
    u, v = scenario.uavs[a], scenario.uavs[b]
    return u.body_radius_m + v.body_radius_m + scenario.safety_clearance_m


def _separation(scenario: Scenario, paths: TimedPaths, xyz: Array) -> Check:
    best: tuple[float, float, Place] | None = None  # (margin, distance, place)
    for a, b in combinations(range(len(scenario.uavs)), 2):
        dist, s = closest_approach(xyz[a], xyz[b])
        need = _pair_need(scenario, a, b)
        k = int(np.argmin(dist))
        if best is None or dist[k] - need < best[0]:
            best = (
                float(dist[k] - need),
                float(dist[k]),
                _place(paths, xyz, [a, b], k, float(s[k])),
            )
    if best is None:
        return _check("separation", None, 0.0, None, "separation")
    return _check("separation", best[1], best[1] - best[0], best[2], "separation")


def _terrain(scenario: Scenario, paths: TimedPaths, xyz: Array, terrain: HeightGrid) -> Check:
    best: tuple[float, Place] | None = None
    for n in range(xyz.shape[0]):
        for k in range(xyz.shape[1] - 1):
            low, s = lowest_above_terrain(terrain, xyz[n, k], xyz[n, k + 1])
            if best is None or low < best[0]:
                best = (low, _place(paths, xyz, [n], k, s))
    assert best is not None
    return _check(
        "terrain_clearance", best[0], scenario.altitude.h_min_m, best[1], "height above the terrain"
    )


def _highest_per_path(paths: TimedPaths, xyz: Array, terrain: HeightGrid) -> list[PathHighest]:
    """Each path's highest point above the terrain, exact along every leg."""
    out = []
    for n in range(xyz.shape[0]):
        legs = [
            highest_above_terrain(terrain, xyz[n, k], xyz[n, k + 1])
            for k in range(xyz.shape[1] - 1)
        ]
        k = int(np.argmax([h for h, _ in legs]))
        high, s = legs[k]
        out.append(PathHighest(uav=paths.ids[n], agl_m=high, where=_place(paths, xyz, [n], k, s)))
    return out


def _ceiling(scenario: Scenario, highest: list[PathHighest]) -> Check:
    top = max(highest, key=lambda h: h.agl_m)
    return _check(
        "altitude_band",
        top.agl_m,
        scenario.altitude.h_max_m,
        top.where,
        "height above the terrain (the band's ceiling)",
        upper=True,
    )


def _flight_place(
    paths: TimedPaths, flight: Flight, uavs: list[int], step: int, **extra: str
) -> Place:
    p = flight.xyz[uavs[0], step]
    t = float(flight.times[step])
    leg = int(np.searchsorted(np.cumsum(paths.times), t, side="right"))
    return Place(
        uavs=[paths.ids[u] for u in uavs],
        segment=min(leg, paths.times.size - 1),
        time_s=t,
        x_m=float(p[0]),
        y_m=float(p[1]),
        alt_amsl_m=float(p[2]),
        **extra,
    )


def _flown_pairs(scenario: Scenario, flight: Flight) -> tuple[float, float, int, int, int] | None:
    """(margin, distance, a, b, step) of the pair closest to its limit, sampled every step and
    exact between samples (both move straight during a step)."""
    best = None
    for a, b in combinations(range(len(scenario.uavs)), 2):
        dist, _ = closest_approach(flight.xyz[a], flight.xyz[b])
        step = int(np.argmin(dist))
        margin = float(dist[step]) - _pair_need(scenario, a, b)
        if best is None or margin < best[0]:
            best = (margin, float(dist[step]), a, b, step)
    return best


def _flown_obstacles(scenario: Scenario, flight: Flight) -> tuple[float, int, int, str] | None:
    best = None
    for n, uav in enumerate(scenario.uavs):
        for ob in scenario.obstacles:
            dist, _ = cylinder_distance(flight.xyz[n, :, :2], np.array([ob.x, ob.y]))
            step = int(np.argmin(dist))
            gap = float(dist[step]) - ob.radius_m - uav.body_radius_m
            if best is None or gap < best[0]:
                best = (gap, n, step, ob.name)
    return best


def _flown_terrain(flight: Flight, terrain: HeightGrid) -> tuple[float, int, int]:
    agl = flight.xyz[..., 2] - bilinear(terrain, flight.xyz[..., 0], flight.xyz[..., 1])
    n, step = np.unravel_index(int(np.argmin(agl)), agl.shape)
    return float(agl[n, step]), int(n), int(step)


@dataclass(frozen=True)
class _Flown:
    """The flight's worst places, measured once for the checks and the summary."""

    pairs: tuple[float, float, int, int, int] | None  # margin, distance, a, b, step
    obstacles: tuple[float, int, int, str] | None  # gap, UAV, step, obstacle
    terrain: tuple[float, int, int]  # AGL, UAV, step


def _flown(paths: TimedPaths, flight: Flight, flown: _Flown) -> list[Check]:
    pairs = flown.pairs
    if pairs is None:
        sep = _check("flown_separation", None, 0.0, None, "separation as flown")
    else:
        margin, dist, a, b, step = pairs
        sep = _check(
            "flown_separation",
            dist,
            dist - margin,
            _flight_place(paths, flight, [a, b], step),
            "separation as flown",
        )
    obs = flown.obstacles
    if obs is None:
        clear = _check("flown_obstacle_clearance", None, 0.0, None, "obstacle contact as flown")
    else:
        gap, n, step, name = obs
        clear = _check(
            "flown_obstacle_clearance",
            gap,
            0.0,
            _flight_place(paths, flight, [n], step, obstacle=name),
            "obstacle contact as flown",
        )
    low, n, step = flown.terrain
    ground = _check(
        "flown_terrain_clearance",
        low,
        0.0,
        _flight_place(paths, flight, [n], step),
        "terrain contact as flown",
    )
    return [sep, clear, ground]


def _flown_summary(
    scenario: Scenario, paths: TimedPaths, flight: Flight, flown: _Flown
) -> FlownFlight:
    planned = np.cumsum(paths.times)
    arrivals = flight.arrivals
    spread = arrivals.max(axis=0) - arrivals.min(axis=0)
    delay = arrivals.max(axis=0) - planned
    pairs, obs = flown.pairs, flown.obstacles
    return FlownFlight(
        model=scenario.safety.flight,
        duration_s=float(arrivals[:, -1].max()),
        planned_duration_s=float(planned[-1]),
        arrival_spread_s=spread.tolist(),
        arrival_delay_s=delay.tolist(),
        max_deviation_m=_max_deviation(paths.xyz, flight.xyz),
        min_separation_m=None if pairs is None else pairs[1],
        min_obstacle_clearance_m=None if obs is None else obs[0],
        min_agl_m=flown.terrain[0],
    )


def _max_deviation(planned: Array, flown: Array) -> float:
    """The farthest any flown sample is from its UAV's planned polyline (3-D)."""
    worst = 0.0
    for n in range(planned.shape[0]):
        a, d = planned[n, :-1], np.diff(planned[n], axis=0)  # (L, 3)
        dd = np.einsum("ij,ij->i", d, d)
        rel = flown[n][:, None, :] - a[None]  # (T, L, 3)
        s = np.clip(
            np.divide(
                np.einsum("tlj,lj->tl", rel, d), dd, out=np.zeros(rel.shape[:2]), where=dd > 0
            ),
            0.0,
            1.0,
        )
        dist = np.linalg.norm(rel - s[..., None] * d[None], axis=2).min(axis=1)
        worst = max(worst, float(dist.max()))
    return worst
