"""A flight's logs read back, and the flight report from them or from a live flight.

A telemetry log (.tlog, as ``gpso.vehicle.telemetry.Tlog`` writes it and QGroundControl and
Mission Planner do) is replayed through ``Track.update``, message by message, exactly as the
live flight fed its tracks: the report of a flight and the report of its logs are the same. An
ArduPilot DataFlash log (.bin, the autopilot's own log) gives the samples of its GPS messages
(AP_GPS's ``GPS``: position, ground speed and course, vertical velocity), each at the UTC
pymavlink's DFReader gives it from the GPS week and time of week.
The samples are placed on the mission clock by the vehicle's own UTC (its SYSTEM_TIME against
its boot time), in the plan's local frame (``gpso.terrain.frame``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from gpso.safety.flight_report import FlightReport, Flown, flight_report
from gpso.scenario import Plan
from gpso.terrain import DemFolders
from gpso.terrain.frame import LocalFrame, local_frame
from gpso.terrain.grid import load_height_grid
from gpso.vehicle.telemetry import TELEMETRY, Sample, Track

__all__ = ["flown_samples", "read_dataflash", "read_log", "read_tlog", "report_of"]


def read_tlog(path: Path, uav: str) -> Track:
    """``uav``'s track replayed from its telemetry log."""
    track = Track(uav)
    log = mavutil.mavlink_connection(str(path), dialect="common")
    try:
        while (msg := log.recv_match(type=list(TELEMETRY))) is not None:
            track.update(msg, float(msg._timestamp))
    finally:
        log.close()
    return track


def read_dataflash(path: Path, uav: str) -> Track:
    """``uav``'s track from an ArduPilot DataFlash log: its first GPS's 3-D fixes."""
    track = Track(uav)
    log = mavutil.mavlink_connection(str(path))
    try:
        while (m := log.recv_match(type="GPS")) is not None:
            if getattr(m, "I", 0) != 0 or m.Status < 3:  # another receiver, or no 3-D fix
                continue
            course = math.radians(m.GCrs)
            utc = float(m._timestamp)
            vel = (m.Spd * math.cos(course), m.Spd * math.sin(course), float(m.VZ))
            track.samples.append(Sample(utc, utc, m.Lat, m.Lng, m.Alt, vel))
    finally:
        log.close()
    return track


def read_log(path: Path, uav: str) -> Track:
    """A telemetry log (.tlog) or a DataFlash log (.bin), by its suffix."""
    return read_dataflash(path, uav) if path.suffix.lower() == ".bin" else read_tlog(path, uav)


def flown_samples(track: Track, frame: LocalFrame, start_at: float) -> Flown:
    """The track's samples with a vehicle UTC, on the mission clock, in the local frame."""
    timed = [s for s in track.samples if s.utc_s is not None]
    if not timed:
        return Flown(t=np.zeros(0), xyz=np.zeros((0, 3)), vel_ned=np.zeros((0, 3)))
    x, y = frame.local(np.array([s.lat for s in timed]), np.array([s.lon for s in timed]))
    return Flown(
        t=np.array([s.utc_s for s in timed], dtype=np.float64) - start_at,
        xyz=np.column_stack([x, y, [s.alt_amsl_m for s in timed]]),
        vel_ned=np.array([s.vel_ned for s in timed], dtype=np.float64),
    )


def report_of(
    plan: Plan, tracks: Mapping[str, Track], start_at: float, base_dir: DemFolders = None
) -> FlightReport:
    """The flight report of ``plan`` flown as ``tracks`` (by UAV), started at ``start_at``."""
    frame = local_frame(plan.scenario, base_dir)
    flown = {u: flown_samples(t, frame, start_at) for u, t in tracks.items()}
    return flight_report(plan, load_height_grid(plan.scenario, base_dir), flown)
