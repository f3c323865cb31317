"""Does a scripted vehicle hold a mission? Checked on what it stored, not on a readback."""

from __future__ import annotations

from gpso.vehicle.layout import POSITIONED, Mission
from tests.support.vehicles.ardupilot import ArduCopter
from tests.support.vehicles.px4 import Px4


def stored_positions(vehicle: ArduCopter | Px4) -> list[tuple[int, int, int, float]]:
    """(command, lat 1e-7°, lon 1e-7°, altitude m) of every item the vehicle holds; ArduCopter's
    slot 0 (its home) included as it reads it."""
    if isinstance(vehicle, ArduCopter):
        return [(it.command, it.x, it.y, it.z) for it in vehicle.stored]
    return [
        (it.nav_cmd, round(it.lat * 1e7), round(it.lon * 1e7), it.altitude)
        for it in vehicle.mission
    ]


def holds(vehicle: ArduCopter | Px4, mission: Mission) -> bool:
    """Whether ``vehicle`` holds ``mission``: every command, and every position exactly in
    1e-7° (no float conversion anywhere) with its altitude to the centimetre; ArduCopter's
    slot 0 is its own home."""
    got = stored_positions(vehicle)
    if len(got) != len(mission.items):
        return False
    for (command, x, y, z), it in zip(got, mission.items, strict=True):
        if isinstance(vehicle, ArduCopter) and it.seq == 0:
            continue
        if command != it.command:
            return False
        if it.command in POSITIONED and (
            (x, y) != (round(it.lat_deg * 1e7), round(it.lon_deg * 1e7))
            or abs(z - it.alt_m) > 0.0101
        ):
            return False
    return True
