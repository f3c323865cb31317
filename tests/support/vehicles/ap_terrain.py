"""The scripted ArduCopter's terrain library, written function by function from ArduPilot's
libraries/AP_Terrain (ArduPilot/ardupilot):

- TerrainGCS.cpp: ``send_request`` (a TERRAIN_REPORT each call; a request at most every 2 s:
  the current block, then the 3 × 3 around it, then blocks a TERRAIN_CHECK set up, then the
  current one again), ``request_missing``, ``get_statistics``, ``handle_terrain_data``,
  ``handle_terrain_check``, ``send_terrain_report``;
- TerrainUtil.cpp: ``calculate_grid_info``, ``find_grid_cache``, ``grid_bitnum``,
  ``check_bitmap``;
- AP_Terrain.cpp: ``height_amsl`` (bilinear in the 28 × 32 block);
- TerrainIO.cpp ``schedule_disk_io`` with an SD card that holds no terrain yet: a block waiting
  for its disk read reads empty and becomes valid; a dirty one is written and becomes valid;
- AP_Common/Location.cpp ``offset_latlng`` and ``get_distance_NE`` (the flat-Earth offsets the
  grid is laid out with). Written again here, apart from the ground station's copy in
  gpso.vehicle.terrain_data, so that a test compares two implementations.

Not modelled: the home-height shortcut of ``height_amsl`` and its reference offset, a card that
fails, cache sizes other than the default 12 blocks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import Message

#: AP_Terrain.h
MAVLINK_SIZE = 4
BLOCK_MUL_X, BLOCK_MUL_Y = 7, 8
BLOCK_SIZE_X, BLOCK_SIZE_Y = MAVLINK_SIZE * BLOCK_MUL_X, MAVLINK_SIZE * BLOCK_MUL_Y  # 28, 32
BLOCK_SPACING_X, BLOCK_SPACING_Y = BLOCK_SIZE_X - 1, BLOCK_SIZE_Y - 1  # one square overlap
CACHE_SIZE = 12
BITMAP_MASK = (1 << (BLOCK_MUL_X * BLOCK_MUL_Y)) - 1
INVALID, DISKWAIT, VALID, DIRTY = range(4)  # enum GridCacheState
#: AP_Math/location.h (RADIUS_OF_EARTH 6378100 m).
LOCATION_SCALING_FACTOR = 6378100.0 * math.pi / 180.0 * 1e-7
LOCATION_SCALING_FACTOR_INV = 1.0 / LOCATION_SCALING_FACTOR


def _cdiv(a: int, b: int) -> int:
    """C's integer division: truncated toward zero."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b >= 0) else -q


def _longitude_scale(lat_e7: int) -> float:
    return max(math.cos(math.radians(lat_e7 * 1e-7)), 0.01)


def _offset(lat: int, lng: int, north: float, east: float) -> tuple[int, int]:
    """Location::offset_latlng."""
    dlat = int(north * LOCATION_SCALING_FACTOR_INV)
    dlng = int((east * LOCATION_SCALING_FACTOR_INV) / _longitude_scale(lat + _cdiv(dlat, 2)))
    return lat + dlat, lng + dlng


def _distance_ne(lat1: int, lng1: int, lat2: int, lng2: int) -> tuple[float, float]:
    """Location::get_distance_NE from 1 to 2 (metres north, east)."""
    return (
        (lat2 - lat1) * LOCATION_SCALING_FACTOR,
        (lng2 - lng1) * LOCATION_SCALING_FACTOR * _longitude_scale(_cdiv(lat1 + lat2, 2)),
    )


@dataclass
class GridInfo:
    lat_degrees: int
    lon_degrees: int
    grid_lat: int
    grid_lon: int
    idx_x: int
    idx_y: int
    frac_x: float
    frac_y: float


@dataclass
class GridCache:
    lat: int = 0
    lon: int = 0
    spacing: int = 0
    bitmap: int = 0
    height: np.ndarray = field(default_factory=lambda: np.zeros((BLOCK_SIZE_X, BLOCK_SIZE_Y), int))
    state: int = INVALID
    last_access_ms: int = 0


class ApTerrain:
    """AP_Terrain on one channel; ``send`` puts a message on the link, ``now_ms`` is the
    vehicle's clock, ``position`` its location (1e-7 degrees)."""

    def __init__(self, send, now_ms, position, spacing: int = 100) -> None:  # type: ignore[no-untyped-def]
        self.send, self.now_ms, self.position = send, now_ms, position
        self.grid_spacing = spacing  # TERRAIN_SPACING
        self.cache = [GridCache() for _ in range(CACHE_SIZE)]
        self.last_request_time_ms = 0

    # ------------------------------------------------------------ TerrainUtil.cpp
    def calculate_grid_info(self, lat: int, lng: int) -> GridInfo:
        """``calculate_grid_info``: grids start on integer degrees."""
        lat_degrees = _cdiv(lat - 9999999 if lat < 0 else lat, 10_000_000)
        lon_degrees = _cdiv(lng - 9999999 if lng < 0 else lng, 10_000_000)
        ref_lat, ref_lng = lat_degrees * 10_000_000, lon_degrees * 10_000_000
        north, east = _distance_ne(ref_lat, ref_lng, lat, lng)
        s = self.grid_spacing
        idx_x, idx_y = int(north / s), int(east / s)  # uint32_t of a positive float
        grid_idx_x, grid_idx_y = idx_x // BLOCK_SPACING_X, idx_y // BLOCK_SPACING_Y
        grid_lat, grid_lon = _offset(
            ref_lat, ref_lng, grid_idx_x * BLOCK_SPACING_X * s, grid_idx_y * BLOCK_SPACING_Y * s
        )
        return GridInfo(
            lat_degrees,
            lon_degrees,
            grid_lat,
            grid_lon,
            idx_x % BLOCK_SPACING_X,
            idx_y % BLOCK_SPACING_Y,
            (north - idx_x * s) / s,
            (east - idx_y * s) / s,
        )

    def find_grid_cache(self, info: GridInfo) -> GridCache:
        """``find_grid_cache``: the block, or the oldest one made it, waiting for its disk read."""
        oldest = self.cache[0]
        for c in self.cache:
            if c.lat == info.grid_lat and c.lon == info.grid_lon and c.spacing == self.grid_spacing:
                c.last_access_ms = self.now_ms()
                return c
            if c.last_access_ms < oldest.last_access_ms:
                oldest = c
        oldest.__init__()  # type: ignore[misc]  # memset
        oldest.lat, oldest.lon, oldest.spacing = info.grid_lat, info.grid_lon, self.grid_spacing
        oldest.last_access_ms = self.now_ms()
        oldest.state = DISKWAIT
        return oldest

    @staticmethod
    def check_bitmap(grid: GridCache, idx_x: int, idx_y: int) -> bool:
        """``check_bitmap`` with ``grid_bitnum``."""
        bit = idx_y // MAVLINK_SIZE + BLOCK_MUL_Y * (idx_x // MAVLINK_SIZE)
        return bool(grid.bitmap & (1 << bit))

    # ------------------------------------------------------------ AP_Terrain.cpp
    def height_amsl(self, lat: int, lng: int) -> float | None:
        """``height_amsl``: bilinear between the four grid points around the location."""
        info = self.calculate_grid_info(lat, lng)
        grid = self.find_grid_cache(info)
        x, y = info.idx_x, info.idx_y
        if not all(
            self.check_bitmap(grid, a, b)
            for a, b in ((x, y), (x, y + 1), (x + 1, y), (x + 1, y + 1))
        ):
            return None
        h00, h01 = grid.height[x, y], grid.height[x, y + 1]
        h10, h11 = grid.height[x + 1, y], grid.height[x + 1, y + 1]
        avg1 = (1 - info.frac_x) * h00 + info.frac_x * h10
        avg2 = (1 - info.frac_x) * h01 + info.frac_x * h11
        return float((1 - info.frac_y) * avg1 + info.frac_y * avg2)

    # ------------------------------------------------------------ TerrainIO.cpp
    def schedule_disk_io(self) -> None:
        """An SD card with no terrain on it yet: a read finds an empty block, a write lands."""
        for c in self.cache:
            if c.state in (DISKWAIT, DIRTY):
                c.state = VALID
                return

    # ------------------------------------------------------------ TerrainGCS.cpp
    def request_missing(self, gcache: GridCache) -> bool:
        if gcache.spacing != self.grid_spacing or gcache.state == DISKWAIT:
            return False
        if gcache.bitmap & BITMAP_MASK == BITMAP_MASK:
            return False
        missing = BITMAP_MASK & ~gcache.bitmap
        self.send(
            mavlink.MAVLink_terrain_request_message(
                gcache.lat, gcache.lon, self.grid_spacing, missing
            )
        )
        self.last_request_time_ms = self.now_ms()
        return True

    def send_request(self) -> None:
        """``send_request``, called with the vehicle's terrain stream (once a second here)."""
        self.schedule_disk_io()
        lat, lng = self.position()
        self.send_terrain_report(lat, lng)
        if self.now_ms() - self.last_request_time_ms < 2000:
            return
        info = self.calculate_grid_info(lat, lng)
        if self.request_missing(self.find_grid_cache(info)):
            return
        s = self.grid_spacing
        for x in (-1, 0, 1):
            for y in (-1, 0, 1):
                lat2, lng2 = _offset(
                    lat, lng, x * BLOCK_SIZE_X * 0.7 * s, y * BLOCK_SIZE_Y * 0.7 * s
                )
                if self.request_missing(self.find_grid_cache(self.calculate_grid_info(lat2, lng2))):
                    return
        for c in self.cache:
            if c.state >= VALID and self.request_missing(c):
                return
        self.request_missing(self.find_grid_cache(info))

    def get_statistics(self) -> tuple[int, int]:
        pending = loaded = 0
        for c in self.cache:
            if c.spacing != self.grid_spacing or c.state == INVALID:
                continue
            bits = BLOCK_MUL_X * BLOCK_MUL_Y
            if c.state == DISKWAIT:
                pending += bits
                continue
            if c.state == DIRTY:
                pending += 1
            count = bin(c.bitmap).count("1")
            pending += bits - count
            loaded += count
        return pending, loaded

    def send_terrain_report(self, lat: int, lng: int) -> None:
        """``send_terrain_report`` (the vehicle on the ground at its position)."""
        here = self.position()
        home = self.height_amsl(*here)
        height = self.height_amsl(lat, lng)
        spacing = self.grid_spacing if home is not None and height is not None else 0
        pending, loaded = self.get_statistics()
        terrain = height or 0.0
        current = (home or 0.0) - terrain if spacing else 0.0
        self.send(
            mavlink.MAVLink_terrain_report_message(
                lat, lng, spacing, terrain, current, pending, loaded
            )
        )

    def handle_terrain_check(self, msg: Message) -> None:
        self.send_terrain_report(msg.lat, msg.lon)

    def handle_terrain_data(self, msg: Message) -> None:
        for c in self.cache:
            if (
                c.lat == msg.lat
                and c.lon == msg.lon
                and c.spacing == msg.grid_spacing
                and self.grid_spacing == msg.grid_spacing
                and msg.gridbit < 56
            ):
                break
        else:
            return  # not a grid it has: ignored
        idx_x = (msg.gridbit // BLOCK_MUL_Y) * MAVLINK_SIZE
        idx_y = (msg.gridbit % BLOCK_MUL_Y) * MAVLINK_SIZE
        for x in range(MAVLINK_SIZE):
            for y in range(MAVLINK_SIZE):
                c.height[idx_x + x, idx_y + y] = msg.data[x * MAVLINK_SIZE + y]
        c.bitmap |= 1 << msg.gridbit
        c.state = DIRTY
