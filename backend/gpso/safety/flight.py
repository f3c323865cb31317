"""The missions as a multicopter flies them: a point mass with ArduCopter's waypoint navigation.

The plan assumes every UAV flies each leg at a constant speed and turns sharply at each
waypoint, so that all reach waypoint k together. An autopilot does not: it accelerates and
brakes at a bounded rate, starts the next leg once inside the waypoint radius (cutting the
corner), and holds the *horizontal* speed a DO_CHANGE_SPEED asked for (ArduCopter's
``set_speed_NE``), climbing and descending within its own limits. This module flies each UAV's
mission that way (``FlightModel``, ArduCopter's WPNAV defaults) so the certificate can say how
far the formation drifts from the plan: separation, arrival times, distance from the path.

Model, per UAV and time step dt: on leg j (waypoint j → j + 1) the desired velocity is the
leg's direction at the commanded horizontal speed (less if the climb or descent limit binds,
and braking to stop where the leg ends in a hold or the target), plus a pull back onto the
leg's line proportional to the cross-track error (1/s, as AC_PosControl's default P gain); the
velocity follows it with at most ``acceleration_mps2`` of acceleration. The UAV moves to the
next leg once within ``waypoint_radius_m`` of the leg's end or past it along the leg; a leg
with a hold ends once stopped on its waypoint and the hold has passed.

The time loop is compiled with numba: thousands of small steps are what NumPy does worst.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gpso.core.jit import kernel
from gpso.safety.timing import per_uav
from gpso.scenario import FlightModel

__all__ = ["Flight", "fly"]

Array = npt.NDArray[np.float64]

#: Cross-track gain (1/s): the velocity that pulls a UAV back onto its leg per metre off it.
TRACK_GAIN = 1.0
#: Time constant (s) of the velocity following its target, before the acceleration limit.
VELOCITY_TAU = 0.5
#: A UAV this close to a waypoint has arrived (m).
ARRIVED_M = 0.25
#: At most this many time steps; a longer flight takes longer steps.
MAX_STEPS = 200_000


@dataclass(frozen=True)
class Flight:
    """Sampled trajectories (S, steps, 3) at ``times`` (steps,), with each UAV's time at
    waypoints 1 .. K+1 (S, K+1): its closest approach, or where it holds, the end of the hold
    (∞ if it never got there)."""

    times: Array
    xyz: Array
    arrivals: Array


@kernel
def _fly(waypoints, hspeed, holds, accels, radii, climbs, descents, dt, steps, xyz, arrivals):  # type: ignore[no-untyped-def]
    """Integrate every UAV's flight; fills ``xyz`` (S, steps, 3) and ``arrivals`` (S, K+1):
    the time of closest approach to each waypoint (the end of the hold where it holds).
    Returns the number of steps used (all UAVs stopped at their targets, or ``steps``).

    Parameters: ``waypoints`` (S, K+2, 3) local metres, true altitudes; ``hspeed`` (S, K+1) each
    leg's commanded horizontal speed and ``holds`` (S, K+1) the hold at its end, seconds; per UAV
    (S,): ``accels`` m/s², ``radii`` the waypoint radius (m), ``climbs``, ``descents`` the vertical
    speed limits (m/s); ``dt`` the step (s), ``steps`` the most steps; ``xyz``, ``arrivals`` out,
    as above.
    """
    S = waypoints.shape[0]
    legs = waypoints.shape[1] - 1
    pos = np.empty(3)
    vel = np.empty(3)
    want = np.empty(3)
    unit = np.empty(3)
    closest = np.empty(legs)
    used = 1
    for n in range(S):
        accel, radius, climb, descent = accels[n], radii[n], climbs[n], descents[n]
        for c in range(3):
            pos[c] = waypoints[n, 0, c]
            vel[c] = 0.0
            xyz[n, 0, c] = pos[c]
        for j in range(legs):
            arrivals[n, j] = np.inf
            closest[j] = np.inf
        leg = 0
        waiting = 0.0  # hold time left at the end of the current leg, once there
        holding = False
        for step in range(1, steps):
            if leg < legs and not holding:
                a = waypoints[n, leg]
                b = waypoints[n, leg + 1]
                length = 0.0
                for c in range(3):
                    unit[c] = b[c] - a[c]
                    length += unit[c] * unit[c]
                length = np.sqrt(length)
                horiz = np.sqrt(unit[0] ** 2 + unit[1] ** 2)
                for c in range(3):
                    unit[c] = unit[c] / length if length > 0.0 else 0.0
                # Speed along the leg: the commanded horizontal speed, within the vertical limits.
                speed = hspeed[n, leg] * length / horiz if horiz > 0.0 else climb
                if unit[2] > 0.0:
                    speed = min(speed, climb / unit[2])
                elif unit[2] < 0.0:
                    speed = min(speed, descent / -unit[2])
                along = 0.0
                for c in range(3):
                    along += (pos[c] - a[c]) * unit[c]
                left = length - along
                stop_there = leg == legs - 1 or holds[n, leg] > 0.0
                if stop_there:  # brake to stop on the waypoint
                    speed = min(speed, np.sqrt(2.0 * accel * max(left, 0.0)))
                # The foot on the leg; past the end of a leg that stops there, the end itself.
                foot = min(along, length) if stop_there else along
                for c in range(3):
                    want[c] = speed * unit[c] + TRACK_GAIN * (a[c] + foot * unit[c] - pos[c])
            else:  # holding at a waypoint, or done: hold position
                target = waypoints[n, leg + 1] if holding else waypoints[n, legs]
                for c in range(3):
                    want[c] = TRACK_GAIN * (target[c] - pos[c])
            ax = (want[0] - vel[0]) / VELOCITY_TAU
            ay = (want[1] - vel[1]) / VELOCITY_TAU
            az = (want[2] - vel[2]) / VELOCITY_TAU
            norm = np.sqrt(ax * ax + ay * ay + az * az)
            scale = min(1.0, accel / norm) if norm > 0.0 else 0.0
            vel[0] += ax * scale * dt
            vel[1] += ay * scale * dt
            vel[2] += az * scale * dt
            for c in range(3):
                pos[c] += vel[c] * dt
                xyz[n, step, c] = pos[c]
            now = step * dt
            # Arrival at the waypoints around the current leg: the closest approach, or the
            # first moment within ARRIVED_M (a UAV that stops there keeps creeping closer).
            for j in range(max(0, leg - 1), min(legs, leg + 1)):
                w = waypoints[n, j + 1]
                gap = np.sqrt((w[0] - pos[0]) ** 2 + (w[1] - pos[1]) ** 2 + (w[2] - pos[2]) ** 2)
                if gap < closest[j] and closest[j] > ARRIVED_M:
                    closest[j] = gap
                    arrivals[n, j] = now
            speed2 = vel[0] ** 2 + vel[1] ** 2 + vel[2] ** 2
            if holding:
                waiting -= dt
                if waiting <= 0.0:  # it leaves the waypoint: that is its time there
                    holding = False
                    arrivals[n, leg] = now
                    closest[leg] = 0.0
                    leg += 1
            elif leg < legs:
                b = waypoints[n, leg + 1]
                a = waypoints[n, leg]
                gap = np.sqrt((b[0] - pos[0]) ** 2 + (b[1] - pos[1]) ** 2 + (b[2] - pos[2]) ** 2)
                past = 0.0
                span = 0.0
                for c in range(3):
                    past += (pos[c] - a[c]) * (b[c] - a[c])
                    span += (b[c] - a[c]) ** 2
                if holds[n, leg] > 0.0 and leg < legs - 1:
                    if gap <= 0.1 * radius and speed2 < 0.01:  # stopped on it: hold
                        holding = True
                        waiting = holds[n, leg]
                elif gap <= radius or past >= span:
                    leg += 1
            if leg == legs and speed2 < 1e-4:
                for rest in range(step + 1, steps):
                    for c in range(3):
                        xyz[n, rest, c] = pos[c]
                used = max(used, step + 1)
                break
            if step == steps - 1:
                used = steps
    return used


def fly(
    waypoints: Array,
    horizontal_speeds: Array,
    holds: Array,
    model: FlightModel | Sequence[FlightModel],
    planned_s: float,
) -> Flight:
    """Fly every UAV's mission from its start, all leaving together at t = 0.

    ``waypoints`` (S, K+2, 3): local x, y, altitude AMSL; ``horizontal_speeds`` (S, K+1): the
    DO_CHANGE_SPEED of each leg (m/s, horizontal); ``holds`` (S, K+1): the hold at the end of
    each leg (s; the UAV stops on that waypoint and waits); ``model``: how they fly (one for all,
    or one per UAV: each vehicle's own parameters). The simulation runs until every UAV has
    stopped on its target, or for twice the planned duration plus a minute.
    """
    models = per_uav(model, waypoints.shape[0])
    accels = np.array([m.acceleration_mps2 for m in models], dtype=np.float64)
    fastest = max(float(horizontal_speeds.max(initial=0.0)), 0.1)
    dt = min(0.05, 0.25 * fastest / float(accels.max(initial=1.0)) + 0.01)
    horizon = 2.0 * planned_s + float(holds.sum(axis=1).max(initial=0.0)) + 60.0
    dt = max(dt, horizon / MAX_STEPS)
    steps = int(np.ceil(horizon / dt)) + 1
    S, legs = waypoints.shape[0], waypoints.shape[1] - 1
    xyz = np.empty((S, steps, 3))
    arrivals = np.empty((S, legs))
    used = _fly(
        np.ascontiguousarray(waypoints, dtype=np.float64),
        np.ascontiguousarray(np.maximum(horizontal_speeds, 0.0), dtype=np.float64),
        np.ascontiguousarray(np.maximum(holds, 0.0), dtype=np.float64),
        accels,
        np.array([m.waypoint_radius_m for m in models], dtype=np.float64),
        np.array([m.climb_mps for m in models], dtype=np.float64),
        np.array([m.descent_mps for m in models], dtype=np.float64),
        dt,
        steps,
        xyz,
        arrivals,
    )
    return Flight(np.arange(used) * dt, xyz[:, :used].copy(), arrivals)
