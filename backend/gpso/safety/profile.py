"""Altitude profiles: terrain, path and band along each UAV's planned path (the picture of the
terrain clearance, like Mission Planner's elevation graph)."""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel

from gpso.safety.geometry import bilinear
from gpso.scenario import Plan
from gpso.terrain import HeightGrid

__all__ = ["Profile", "altitude_profiles"]

#: At most this many samples per UAV; longer paths are sampled more coarsely.
MAX_SAMPLES = 4000


class Profile(BaseModel):
    """One UAV's profile: horizontal distance along its path, the terrain (m AMSL), the path's
    true altitude, and the altitude band (terrain + h_min, terrain + h_max), sampled at most
    half a DEM cell apart (the waypoints included); ``waypoints_m``: each waypoint's distance."""

    uav_id: str
    distance_m: list[float]
    ground_m: list[float]
    altitude_m: list[float]
    band_low_m: list[float]
    band_high_m: list[float]
    waypoints_m: list[float]


def altitude_profiles(plan: Plan, grid: HeightGrid) -> list[Profile]:
    band = plan.scenario.altitude
    out = []
    for u in plan.uavs:
        xyz = np.array(u.waypoints, dtype=np.float64)
        xyz[:, 2] += np.array(u.ground, dtype=np.float64)
        horiz = np.linalg.norm(np.diff(xyz[:, :2], axis=0), axis=1)
        at = np.concatenate([[0.0], np.cumsum(horiz)])  # each waypoint's distance
        step = max(grid.cell_m / 2.0, float(at[-1]) / MAX_SAMPLES)
        pieces, dist = [], [np.zeros(1)]
        for k in range(len(horiz)):
            n = max(1, math.ceil(horiz[k] / step))
            s = np.linspace(0.0, 1.0, n + 1)[(0 if k == 0 else 1) :]
            pieces.append(xyz[k][None] + s[:, None] * (xyz[k + 1] - xyz[k])[None])
            dist.append(at[k] + s * horiz[k])  # at[k + 1] exactly at s = 1
        line = np.concatenate(pieces)
        d = np.concatenate(dist[1:])
        ground = bilinear(grid, line[:, 0], line[:, 1])
        out.append(
            Profile(
                uav_id=u.id,
                distance_m=d.tolist(),
                ground_m=ground.tolist(),
                altitude_m=line[:, 2].tolist(),
                band_low_m=(ground + band.h_min_m).tolist(),
                band_high_m=(ground + band.h_max_m).tolist(),
                waypoints_m=at.tolist(),
            )
        )
    return out
