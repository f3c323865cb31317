"""How a plan's shared leg times T_k become mission commands an autopilot keeps.

Algorithm 4 has every UAV fly leg k in T_k. An autopilot is told a horizontal speed per leg
(DO_CHANGE_SPEED: ArduCopter and PX4 hold the horizontal speed and climb as they must) and may be
told to hold at a waypoint (NAV_WAYPOINT param1, seconds). Two things it does on its own would
break the shared timing:

- it counts a waypoint reached once inside the waypoint radius R (WPNAV_RADIUS) and only then
  runs the next DO_CHANGE_SPEED: the speed of leg k holds from R before waypoint k to R before
  waypoint k + 1. So each leg's speed is the one that flies *that* stretch in the time the plan
  gives it (R at the previous leg's planned speed, the rest at this leg's);
- it does not wait for the others: a leg too slow for the minimum speed (a UAV that should hover
  while the others move, for instance) would be flown early. Such a leg is flown at the minimum
  and ends in a hold for what is left of its time (a hold stops the UAV on the waypoint, so the
  next leg starts there, not R before).

Every UAV then passes every waypoint at the planned time, up to the corner it cuts (late only
where a leg needs more than the maximum speed, or its climb exceeds the vertical limits, which
the flown check reports).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from gpso.scenario import FlightModel

__all__ = ["MAX_SPEED_MPS", "MIN_SPEED_MPS", "leg_commands", "per_uav"]

Array = npt.NDArray[np.float64]

#: The slowest and fastest horizontal speeds a mission commands by default (m/s).
MIN_SPEED_MPS = 0.2
MAX_SPEED_MPS = 15.0


def per_uav(model: FlightModel | Sequence[FlightModel], count: int) -> list[FlightModel]:
    """One flight model per UAV: ``model`` for every one, or the sequence itself."""
    if isinstance(model, FlightModel):
        return [model] * count
    if len(model) != count:
        raise ValueError(f"{len(model)} flight models for {count} UAVs")
    return list(model)


def leg_commands(
    xyz: Array,
    times: Array,
    model: FlightModel | Sequence[FlightModel],
    *,
    min_speed_mps: float = MIN_SPEED_MPS,
    max_speed_mps: float = MAX_SPEED_MPS,
    extra_hold_s: float = 0.0,
    whole_seconds: bool = False,
) -> tuple[Array, Array]:
    """(horizontal speed (S, K+1), hold at the end of each leg (S, K+1)) for true-altitude
    waypoints ``xyz`` (S, K+2, 3) and the shared leg times ``times`` (K+1,); ``model`` is how
    each UAV flies (one for all, or one per UAV).

    ``extra_hold_s``: a hold every UAV adds at every waypoint (the same for all, so the timing
    stays shared; a hold also means the UAV stops there). ``whole_seconds``: the autopilot keeps
    a hold in whole seconds (ArduCopter's NAV_WAYPOINT p1 is a uint16_t: AP_Mission.cpp
    ``mavlink_int_to_mission_cmd``), so each hold is rounded up and the leg flown that much
    faster to keep its time (``_whole_second_hold``)."""
    models = per_uav(model, xyz.shape[0])
    d = np.diff(xyz, axis=1)
    horiz = np.linalg.norm(d[..., :2], axis=2)
    S, legs = horiz.shape
    speeds, holds = np.zeros((S, legs)), np.zeros((S, legs))
    for n in range(S):
        m = models[n]
        carried, before = 0.0, 0.0  # the stretch of the previous leg flown at this one's speed
        for k in range(legs):
            T, length = float(times[k]), float(horiz[n, k])
            rate = m.climb_mps if d[n, k, 2] >= 0.0 else m.descent_mps
            vertical_s = abs(float(d[n, k, 2])) / rate
            planned = length / T if T > 0 else 0.0
            last = k == legs - 1
            early = 0.0 if last or extra_hold_s > 0 else min(m.waypoint_radius_m, length)
            # This leg's speed covers `carried` metres of the previous leg (planned in `before`
            # seconds) and all of its own but the last `early` metres.
            span = carried + length - early
            budget = before + (length - early) / planned if planned > 0 else before + T
            speed = span / budget if budget > 0 else min_speed_mps
            hold = extra_hold_s
            if speed < min_speed_mps or planned == 0.0:
                # Too slow: fly the whole leg at the minimum and hold on its end for the rest.
                early = 0.0
                speed = min_speed_mps
                span = carried + length
                flying = max(span / speed, vertical_s)
                hold += max(before + T - flying, 0.0)
            if whole_seconds and hold > 0.0:
                speed, hold = _whole_second_hold(
                    span, speed, hold, vertical_s, min_speed_mps, max_speed_mps
                )
            speeds[n, k] = min(speed, max_speed_mps)
            holds[n, k] = hold
            carried = early
            before = early / planned if planned > 0 and early > 0 else 0.0
    return speeds, holds


def _whole_second_hold(
    span: float, speed: float, hold: float, vertical_s: float, lowest: float, highest: float
) -> tuple[float, float]:
    """(speed, hold) for a leg of ``span`` horizontal metres flown at ``speed`` and ending in a
    ``hold`` of a fraction of a second, with the hold in whole seconds and the same leg time:
    the hold rounded up and the leg flown faster, if the speed and climb limits allow; else
    rounded down and flown slower, if they allow; else rounded down at the same speed (the UAV
    then leaves that waypoint less than a second early, which the flown check of the
    certificate measures)."""
    whole = math.ceil(hold - 1e-9)
    if whole == round(hold, 9):
        return speed, float(whole)
    flying = max(span / speed, vertical_s)
    for held in (whole, whole - 1):
        left = flying + hold - held  # the flying time the leg has with this hold
        if held >= 0 and left > 0 and left >= vertical_s:
            faster = span / left if span > 0 else speed
            if lowest - 1e-9 <= faster <= highest:
                return faster, float(held)
    return speed, float(whole - 1)
