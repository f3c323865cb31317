"""Terrain for the autopilot, from the DEM the certificate checked: the ground station's half of
ArduPilot's terrain protocol (libraries/AP_Terrain/TerrainGCS.cpp).

A vehicle with TERRAIN_ENABLE flies terrain-frame missions on its own terrain grid, which it
asks the ground station for: a TERRAIN_REQUEST names a 28 × 32 block of grid points (its
south-west corner, the grid spacing and a mask of the 56 4 × 4 sub-grids it still lacks), and
each TERRAIN_DATA answers one sub-grid, 16 heights in whole metres AMSL. The vehicle places
point (x north, y east) of a block at ``Location::offset(x · spacing, y · spacing)`` from the
corner (AP_Common/Location.cpp ``offset_latlng``: flat-Earth degrees per metre on a sphere of
6378100 m, the longitude scale at the middle latitude); the heights are sampled exactly there,
bilinearly from the planner's height grid, so the terrain it flies is the one the plan was
certified on. Outside the DEM's window the grid holds its edge (a block reaches 2.7 × 3.1 km
at the default 100 m spacing, far past most missions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from gpso.terrain import HeightGrid
from gpso.terrain.frame import LocalFrame
from gpso.vehicle.link import Message

__all__ = ["TerrainSource", "offset_latlng"]

#: AP_Terrain.h: sub-grids of a block (north × east) and the points a TERRAIN_DATA carries.
GRID_BLOCK_MUL_X, GRID_BLOCK_MUL_Y, MAVLINK_SIZE = 7, 8, 4
#: AP_Math/location.h: 1e-7 degree of latitude in metres (RADIUS_OF_EARTH 6378100 m), inverse.
LOCATION_SCALING_FACTOR_INV = 1.0 / (6378100.0 * math.pi / 180.0 * 1e-7)


def _longitude_scale(lat_e7: int) -> float:
    """AP_Common/Location.cpp ``longitude_scale``: cos of the latitude, at least 0.01."""
    return max(math.cos(math.radians(lat_e7 * 1e-7)), 0.01)


def offset_latlng(lat_e7: int, lon_e7: int, north_m: float, east_m: float) -> tuple[int, int]:
    """AP_Common/Location.cpp ``Location::offset_latlng``: where the vehicle puts the point
    ``north_m``, ``east_m`` from (lat, lon) in 1e-7 degrees (C's truncating conversions, in
    double where the firmware's ``ftype`` may be float: under 1 cm apart over a block)."""
    dlat = int(north_m * LOCATION_SCALING_FACTOR_INV)
    mid = lat_e7 + int(dlat / 2)  # C's integer division truncates toward zero
    dlng = int((east_m * LOCATION_SCALING_FACTOR_INV) / _longitude_scale(mid))
    return lat_e7 + dlat, lon_e7 + dlng


@dataclass(frozen=True)
class TerrainSource:
    """The plan's terrain (metres AMSL) where an autopilot asks for it."""

    grid: HeightGrid
    frame: LocalFrame

    def heights(self, lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
        """Ground elevation at geodetic points, bilinear from the planner's grid."""
        x, y = self.frame.local(lat_deg, lon_deg)
        return self.grid.sample(x, y)

    def answer(self, request: Message) -> list[Message]:
        """The TERRAIN_DATA messages for a TERRAIN_REQUEST: one per bit of its mask (bits 0-55,
        sub-grid ``bit // 8`` north and ``bit % 8`` east, as TerrainGCS.cpp
        ``handle_terrain_data`` stores them)."""
        out = []
        spacing = float(request.grid_spacing)
        for bit in range(GRID_BLOCK_MUL_X * GRID_BLOCK_MUL_Y):
            if not (request.mask >> bit) & 1:
                continue
            idx_x = (bit // GRID_BLOCK_MUL_Y) * MAVLINK_SIZE
            idx_y = (bit % GRID_BLOCK_MUL_Y) * MAVLINK_SIZE
            points = [
                offset_latlng(
                    request.lat, request.lon, (idx_x + x) * spacing, (idx_y + y) * spacing
                )
                for x in range(MAVLINK_SIZE)
                for y in range(MAVLINK_SIZE)
            ]
            lat = np.array([p[0] * 1e-7 for p in points])
            lon = np.array([p[1] * 1e-7 for p in points])
            data = [int(np.clip(round(h), -32768, 32767)) for h in self.heights(lat, lon)]
            out.append(
                mavlink.MAVLink_terrain_data_message(
                    request.lat, request.lon, request.grid_spacing, bit, data
                )
            )
        return out
