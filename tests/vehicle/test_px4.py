"""Uploads to a vehicle that keeps missions as PX4 does (tests/support/vehicles/px4.py, written from
PX4's mission manager): the PX4 layout is accepted and verified in each altitude frame PX4 has and
with each ending, also behind lossy, duplicating, reordering links; what PX4 refuses (the terrain
frame, a speed change in a global frame) fails with PX4's own reason."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink

from gpso.scenario import Plan
from gpso.vehicle.layout import Mission, MissionSettings, build_missions
from gpso.vehicle.link import MemoryLink, Vehicle
from gpso.vehicle.mission_protocol import Timeouts, upload_all, upload_mission
from tests.support.plans import load_plan
from tests.support.vehicles.ardupilot import LossyLink
from tests.support.vehicles.px4 import Px4Copter

FAST = Timeouts(heartbeat_s=0.5, reply_s=0.05, retries=3)
LOSSY = Timeouts(heartbeat_s=3.0, reply_s=0.05)


@pytest.fixture(scope="module")
def small_plan() -> Plan:
    return load_plan()


def _upload(mission: Mission) -> tuple[str, str, Px4Copter]:
    copter = Px4Copter(Vehicle(mission.uav_id, "scripted", 1))
    r = upload_mission(
        copter.vehicle, mission, timeouts=FAST, connect=lambda v: MemoryLink(v, copter)
    )
    return r.status, r.message, copter


@pytest.mark.parametrize("frame", ["relative", "amsl"])
@pytest.mark.parametrize("end", ["hold", "land", "rtl"])
def test_the_px4_layout_is_kept_and_verified(small_plan: Plan, frame: str, end: str) -> None:
    settings = MissionSettings(autopilot="px4", altitude_frame=frame, end=end)
    mission = build_missions(small_plan, settings)[1]
    status, message, copter = _upload(mission)
    assert status == "verified", message
    assert copter.refused == []
    # No home slot: item 0 is the take-off, kept with PX4's frames (3 relative, 0 AMSL).
    assert [row[2] for row in copter.stored] == [it.command for it in mission.items]
    assert copter.stored[0][2] == mavlink.MAV_CMD_NAV_TAKEOFF
    positioned_frame = 3 if frame == "relative" else 0
    for row, it in zip(copter.stored, mission.items, strict=True):
        if it.command in (mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH):
            assert row[1] == mavlink.MAV_FRAME_MISSION
        else:
            assert row[1] == positioned_frame
            assert abs(row[11] - it.alt_m) < 0.01  # a 32-bit float


def test_what_px4_refuses_fails_with_its_reason(small_plan: Plan) -> None:
    # The terrain frame: PX4 has none.
    terrain = MissionSettings(autopilot="px4", altitude_frame="terrain")
    status, message, copter = _upload(build_missions(small_plan, terrain)[0])
    # Refused at its first item, after the clear: what the vehicle holds is "unknown".
    assert status == "unknown" and "rejected the mission: unsupported frame" in message
    assert copter.refused and copter.refused[0][1] == mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    # A speed change in a global frame (what the PX4 layout once wrote): refused.
    mission = build_missions(small_plan, MissionSettings(autopilot="px4"))[0]
    relative = {"frame": mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
    items = [
        it.model_copy(update=relative) if it.command == mavlink.MAV_CMD_DO_CHANGE_SPEED else it
        for it in mission.items
    ]
    bad = mission.model_copy(update={"items": items})
    status, message, copter = _upload(bad)
    assert status == "unknown" and "rejected the mission: unsupported" in message
    assert copter.refused[0] == (1, mavlink.MAV_MISSION_UNSUPPORTED)  # the first speed item


@pytest.mark.parametrize("seed", range(4))
def test_three_px4_vehicles_behind_lossy_duplicating_reordering_links_verify(
    small_plan: Plan, seed: int
) -> None:
    missions = build_missions(small_plan, MissionSettings(autopilot="px4"))
    vehicles = [Vehicle(m.uav_id, f"scripted-{n}", n + 1) for n, m in enumerate(missions)]
    made: dict[str, Px4Copter] = {}

    def connect(v: Vehicle) -> LossyLink:
        made[v.uav_id] = Px4Copter(v)
        link = MemoryLink(v, made[v.uav_id])
        return LossyLink(link, seed * 31 + v.system_id, 0.10, 0.10, 0.10)

    results = upload_all(vehicles, missions, timeouts=LOSSY, connect=connect)
    assert [r.status for r in results] == ["verified"] * 3, [r.message for r in results]
    for m in missions:
        assert [row[2] for row in made[m.uav_id].stored] == [it.command for it in m.items]
