"""Does a scripted vehicle hold a mission? Checked on what it stored, not on a readback; and
uploads to a fleet of them behind lossy links."""

from __future__ import annotations

from gpso.vehicle.layout import POSITIONED, Mission
from gpso.vehicle.link import MemoryLink, Vehicle
from gpso.vehicle.mission_protocol import Timeouts, upload_all
from tests.support.vehicles.ardupilot import ArduCopter
from tests.support.vehicles.links import LossyLink
from tests.support.vehicles.px4 import Px4

#: Patient enough for 30 % loss; quick to re-ask over the in-memory link.
LOSSY = Timeouts(heartbeat_s=3.0, reply_s=0.05)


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


def upload_behind_lossy_links(
    kind: type[ArduCopter] | type[Px4],
    missions: list[Mission],
    seed: int,
    drop: float,
    duplicate: float,
    reorder: float = 0.0,
) -> tuple[list[str], list[bool]]:
    """Upload each mission to a fresh scripted vehicle of ``kind`` over a seeded LossyLink:
    each upload's status, and whether each vehicle holds its mission exactly."""
    vehicles = [Vehicle(m.uav_id, f"scripted-{n}", n + 1) for n, m in enumerate(missions)]
    made: dict[str, ArduCopter | Px4] = {}

    def connect(v: Vehicle) -> LossyLink:
        made[v.uav_id] = kind(v)
        return LossyLink(
            MemoryLink(v, made[v.uav_id]), seed * 31 + v.system_id, drop, duplicate, reorder
        )

    results = upload_all(vehicles, missions, timeouts=LOSSY, connect=connect)
    by_id = {m.uav_id: m for m in missions}
    return [r.status for r in results], [holds(made[v.uav_id], by_id[v.uav_id]) for v in vehicles]
