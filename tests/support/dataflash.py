"""A DataFlash log (.bin) as ArduPilot writes one, for the tests of ``gpso report``: the FMT
message that defines each message (libraries/AP_Logger/LogStructure.h ``log_Format``: type,
length, name, format, columns; every message starts 0xA3 0x95 then its type) and the GPS
message of AP_GPS (``QBBIHBcLLeffffB``: TimeUS, I, Status, GMS, GWk, NSats, HDop, Lat, Lng,
Alt, Spd, GCrs, VZ, Yaw, U; Lat/Lng in 1e-7°, Alt in cm, HDop in 1/100, velocity down positive).
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

from gpso.vehicle.telemetry import Sample

__all__ = ["write_gps_log"]

_HEAD = bytes([0xA3, 0x95])
_FMT = 0x80
_GPS = 0x82
_GPS_FORMAT = "QBBIHBcLLeffffB"
_GPS_COLUMNS = "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U"
_GPS_STRUCT = struct.Struct("<QBBIHBhiiiffffB")
#: GPS time starts 1980-01-06; UTC is 18 leap seconds behind it (pymavlink's DFReader says so).
_GPS_EPOCH = 315964800
_LEAP = 18


def _fmt(kind: int, name: str, fmt: str, columns: str, length: int) -> bytes:
    return _HEAD + struct.pack(
        "<BBB4s16s64s", _FMT, kind, length, name.encode(), fmt.encode(), columns.encode()
    )


def write_gps_log(path: Path, samples: list[Sample]) -> Path:
    """A .bin with the GPS messages of ``samples`` (each with its UTC), 3-D fix."""
    out = bytearray(_fmt(_GPS, "GPS", _GPS_FORMAT, _GPS_COLUMNS, 3 + _GPS_STRUCT.size))
    boot = None
    for s in samples:
        if s.utc_s is None:
            continue
        boot = s.utc_s if boot is None else boot
        gps_s = s.utc_s - _GPS_EPOCH + _LEAP
        week = int(gps_s // 604800)
        ms = round((gps_s - week * 604800) * 1000)
        vn, ve, vd = s.vel_ned
        course = math.degrees(math.atan2(ve, vn)) % 360
        out += (
            _HEAD
            + bytes([_GPS])
            + _GPS_STRUCT.pack(
                round((s.utc_s - boot) * 1e6) + 10_000_000,
                0,
                3,
                ms,
                week,
                12,
                80,
                round(s.lat * 1e7),
                round(s.lon * 1e7),
                round(s.alt_amsl_m * 100),
                math.hypot(vn, ve),
                course,
                vd,
                0.0,
                1,
            )
        )
    path.write_bytes(bytes(out))
    return path
