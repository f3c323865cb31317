"""Uploads to the scripted ArduCopter (tests/support/vehicles/ardupilot.py, written from
ArduPilot's MissionItemProtocol.cpp and AP_Mission.cpp): each firmware rule that decides whether
an upload is accepted, stored as planned and verified, one test each, over the Link seam."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from gpso.safety import leg_commands
from gpso.safety.certificate import TimedPaths
from gpso.scenario import Plan
from gpso.vehicle.layout import Mission, MissionSettings, build_missions
from gpso.vehicle.link import Codec, Link, MemoryLink, Message, Vehicle
from gpso.vehicle.mission_protocol import Timeouts, upload_mission
from gpso.vehicle.probe import probe
from gpso.vehicle.release import release_check
from tests.support.plans import load_plan
from tests.support.vehicles.ardupilot import ArduCopter
from tests.support.vehicles.autopilot import HOME, MISSION, Param, State
from tests.support.vehicles.holding import holds, upload_behind_lossy_links
from tests.support.vehicles.links import WrappedLink

FAST = Timeouts(heartbeat_s=0.5, reply_s=0.05, retries=3)


@pytest.fixture(scope="module")
def plan() -> Plan:
    return load_plan()


def _upload(
    mission: Mission, copter: ArduCopter, wrap: Callable[[Link], Link] = lambda link: link
) -> tuple[str, str]:
    r = upload_mission(
        copter.vehicle, mission, timeouts=FAST, connect=lambda v: wrap(MemoryLink(v, copter))
    )
    return r.status, r.message


def _copter(**state: object) -> ArduCopter:
    return ArduCopter(Vehicle("f1", "scripted", 2), State(**state))  # type: ignore[arg-type]


@pytest.mark.parametrize("end", ["hold", "land", "rtl"])
@pytest.mark.parametrize("frame", ["relative", "amsl", "terrain"])
def test_every_layout_is_asked_for_with_mission_request_stored_exactly_and_verified(
    plan: Plan, end: str, frame: str
) -> None:
    """ArduPilot asks with the non-INT MISSION_REQUEST (queued_request_send); answered with
    MISSION_ITEM_INT, it stores latitude and longitude exactly as planned."""
    mission = build_missions(plan, MissionSettings(end=end, altitude_frame=frame))[1]
    copter = _copter()
    status, message = _upload(mission, copter)
    assert status == "verified", message
    assert holds(copter, mission)
    assert "MISSION_ITEM" not in copter.received  # never the float form
    assert copter.received.count("MISSION_ITEM_INT") >= len(mission.items)
    plain = {"relative": 3, "amsl": 0, "terrain": 10}[frame]
    positioned = [it for it in copter.stored[1:] if it.command != mavlink.MAV_CMD_DO_CHANGE_SPEED]
    assert {it.frame for it in positioned if it.command != 20} == {plain}


def test_a_yaw_nan_is_accepted_only_where_sanity_check_params_allows_it(plan: Plan) -> None:
    mission = build_missions(plan, MissionSettings(end="hold"))[0]
    loiter = mission.items[-1]
    assert loiter.command == mavlink.MAV_CMD_NAV_LOITER_UNLIM and loiter.param4 == 0.0
    assert _upload(mission, _copter())[0] == "verified"
    nan_loiter = mission.model_copy(
        update={"items": [*mission.items[:-1], loiter.model_copy(update={"param4": float("nan")})]}
    )
    status, message = _upload(nan_loiter, _copter())
    assert status == "unknown"
    assert f"at item {loiter.seq}: invalid param4 (param4 has an invalid value)" in message


def test_holds_are_whole_seconds_and_every_leg_keeps_its_time(plan: Plan) -> None:
    """ArduCopter keeps a waypoint's hold as a uint16_t (2.5 s would be kept, and waited, as
    2): the ArduPilot layout rounds each hold up and flies the leg faster, so the leg's time is
    the plan's; the certificate's flown check runs on those commands."""
    settings = MissionSettings(hold_s=2.5)
    missions = build_missions(plan, settings)
    holds_sent = [
        it.param1 for it in missions[0].items[1:] if it.command == mavlink.MAV_CMD_NAV_WAYPOINT
    ]
    assert holds_sent and all(h == int(h) and h >= 3 for h in holds_sent[1:])
    for m in missions:
        copter = _copter()
        assert _upload(m, copter)[0] == "verified"
        kept = [it.param1 for it in copter.stored if it.command == mavlink.MAV_CMD_NAV_WAYPOINT]
        assert kept[1:] == [it.param1 for it in m.items[1:] if it.command == 16]  # 0: home
    paths = TimedPaths.of(plan)
    model = plan.scenario.safety.flight
    exact = leg_commands(paths.xyz, paths.times, model, extra_hold_s=2.5)
    whole = leg_commands(paths.xyz, paths.times, model, extra_hold_s=2.5, whole_seconds=True)
    horizontal = np.linalg.norm(np.diff(paths.xyz[..., :2], axis=1), axis=2)
    leg_time = [horizontal / s + h for s, h in (exact, whole)]
    np.testing.assert_allclose(leg_time[1], leg_time[0], rtol=1e-9)
    assert np.all(whole[1] == np.round(whole[1]))
    refusals = release_check(plan, missions)
    assert all(r.what.startswith("flown_") for r in refusals), refusals


def test_a_fractional_hold_is_kept_truncated_and_fails_the_readback(plan: Plan) -> None:
    """What a 2.5 s hold becomes on ArduCopter (AP_Mission::mavlink_int_to_mission_cmd,
    ``cmd.p1 = packet.param1``): 2 s; the readback names it."""
    mission = build_missions(plan)[0]
    wp = next(it for it in mission.items[2:] if it.command == mavlink.MAV_CMD_NAV_WAYPOINT)
    items = [it.model_copy(update={"param1": 2.5}) if it is wp else it for it in mission.items]
    status, message = _upload(mission.model_copy(update={"items": items}), _copter())
    assert status == "unknown"
    assert f"item {wp.seq}: param1 2 read back, 2.5 sent" in message


def test_an_altitude_is_kept_in_truncated_centimetres_and_still_verifies(plan: Plan) -> None:
    mission = build_missions(plan)[0]
    items = [
        it.model_copy(update={"alt_m": it.alt_m + 0.379}) if it.command == 16 else it
        for it in mission.items
    ]
    copter = _copter()
    assert _upload(mission.model_copy(update={"items": items}), copter)[0] == "verified"
    kept = {seq: c.location.alt_cm for seq, c in copter.commands.items() if c.location}
    sent = {it.seq: it.alt_m for it in items if it.seq in kept and it.seq > 0}
    # z * 100.0f in float32, truncated: never rounded up
    assert all(kept[s] == int(np.float32(z) * np.float32(100)) for s, z in sent.items())
    assert any(kept[s] != round(z * 100) for s, z in sent.items())


class _FloatOnly(ArduCopter):
    """An autopilot whose AUTOPILOT_VERSION does not include MISSION_INT."""

    CAPABILITIES = ArduCopter.CAPABILITIES & ~mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT


def test_a_vehicle_without_mission_int_gets_float_items_with_plain_frames(plan: Plan) -> None:
    mission = build_missions(plan)[1]
    copter = _FloatOnly(Vehicle("f1", "scripted", 2))
    status, message = _upload(mission, copter)
    assert status == "verified", message
    assert (
        "MISSION_ITEM_INT" not in copter.received and "MISSION_REQUEST_INT" not in copter.received
    )
    # float32 degrees, truncated in float32 by ArduPilot: within a float32 step, not exact
    for it, sent in zip(copter.stored[1:], mission.items[1:], strict=True):
        if sent.command == 16:
            step = abs(np.spacing(np.float32(sent.lat_deg))) * 1e7
            assert abs(it.x - sent.lat_deg * 1e7) <= step + 1


def test_a_clear_is_refused_while_the_mission_runs_and_nothing_is_replaced(plan: Plan) -> None:
    missions = build_missions(plan)
    copter = _copter()
    assert _upload(missions[1], copter)[0] == "verified"
    before = copter.stored
    copter.state.running = True
    status, message = _upload(missions[0], copter)
    assert status == "failed"
    assert "refused to clear its mission: error" in message
    assert copter.stored == before
    last_clear = len(copter.received) - 1 - copter.received[::-1].index("MISSION_CLEAR_ALL")
    assert "MISSION_COUNT" not in copter.received[last_clear:]


def test_a_second_uploader_is_denied(plan: Plan) -> None:
    """QGroundControl (255:190) is uploading; ours (255:195) is another partner: DENIED
    (MissionItemProtocol::handle_mission_count), reported, nothing of ours stored."""
    copter = _copter()
    qgc = Codec(255, mavlink.MAV_COMP_ID_MISSIONPLANNER)
    copter.receive(qgc.pack(mavlink.MAVLink_mission_count_message(2, 1, 5, MISSION)))
    mission = build_missions(plan)[1]
    r = upload_mission(
        copter.vehicle,
        mission,
        clear=False,
        timeouts=FAST,
        connect=lambda v: MemoryLink(v, copter),
    )
    assert r.status == "failed"
    assert "denied (Not accepting any mission commands from this communication partner)" in (
        r.message
    )
    assert copter.total == 0


class _CutAfter(WrappedLink):
    """A link that stops carrying the station's messages after ``items`` mission items."""

    def __init__(self, inner: Link, items: int) -> None:
        super().__init__(inner)
        self.items = items

    def send(self, msg: Message) -> None:
        if msg.get_type() == "MISSION_ITEM_INT":
            self.items -= 1
            if self.items < 0:
                return
        self.inner.send(msg)


def test_an_upload_silent_for_8_s_is_cancelled_by_the_vehicle_and_said_so(plan: Plan) -> None:
    mission = build_missions(plan)[1]
    copter = _copter()
    slow = Timeouts(heartbeat_s=0.5, reply_s=0.05, retries=12)
    r = upload_mission(
        copter.vehicle,
        mission,
        timeouts=slow,
        connect=lambda v: _CutAfter(MemoryLink(v, copter), 4),
    )
    assert r.status == "unknown"
    assert "operation cancelled (Current mission operation cancelled" in r.message
    assert copter.acks[-1][0] == mavlink.MAV_MISSION_OPERATION_CANCELLED


def test_only_the_autopilot_component_speaks_for_the_vehicle() -> None:
    """A gimbal of the same system (component 154, its heartbeat armed) is neither taken for
    the autopilot nor flips "armed"; a vehicle configured with the wrong component is named."""
    copter = _copter(gimbal=True)
    s = probe(copter.vehicle, listen_s=2.0, connect=lambda v: MemoryLink(v, copter))
    assert (s.autopilot, s.armed, s.ready) == ("ardupilot", False, True), s.problems
    wrong = Vehicle("f1", "scripted", 2, component_id=2)
    s = probe(wrong, listen_s=1.0, connect=lambda v: MemoryLink(v, _copter(gimbal=True)))
    assert s.problems == [
        "no heartbeat from system 2 (heard only component 1, 154 of system 2, not its "
        "autopilot, component 2)"
    ]


def test_home_is_asked_for_until_it_comes() -> None:
    copter = _copter(home_at_ms=2500)  # home set 2.5 s after the vehicle starts
    s = probe(copter.vehicle, listen_s=8.0, connect=lambda v: MemoryLink(v, copter))
    assert s.home_set and s.ready, s.problems
    assert copter.received.count("COMMAND_LONG") >= 3  # AUTOPILOT_VERSION, HOME twice or more


def test_the_probe_reads_the_parameters_that_shape_the_flight() -> None:
    copter = _copter(params={"WPNAV_SPEED": Param(800.0), "WPNAV_RADIUS": Param(350.0)})
    s = probe(copter.vehicle, listen_s=2.0, connect=lambda v: MemoryLink(v, copter))
    limits = s.limits
    assert limits is not None and limits.missing == []
    assert (limits.cruise_mps, limits.waypoint_radius_m) == (8.0, 3.5)
    assert (limits.acceleration_mps2, limits.climb_mps, limits.descent_mps) == (2.5, 2.5, 1.5)
    assert (limits.rtl_altitude_m, limits.terrain_following, limits.max_speed_mps) == (
        15.0,
        True,
        None,
    )
    no_terrain = _copter(params={"TERRAIN_ENABLE": Param(0.0, mavlink.MAV_PARAM_TYPE_INT8)})
    s = probe(no_terrain.vehicle, listen_s=2.0, connect=lambda v: MemoryLink(v, no_terrain))
    assert s.limits is not None and s.limits.terrain_following is False
    assert s.capabilities is not None
    assert not s.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_TERRAIN


@pytest.mark.parametrize("seed", range(4))
def test_three_arducopters_behind_lossy_duplicating_reordering_links_verify(
    plan: Plan, seed: int
) -> None:
    statuses, held = upload_behind_lossy_links(
        ArduCopter, build_missions(plan), seed, 0.10, 0.10, 0.10
    )
    assert statuses == ["verified"] * 3 and all(held)


def test_at_30_percent_loss_nearly_all_verify_and_none_falsely(plan: Plan) -> None:
    verified = 0
    for seed in range(3):  # nine vehicles
        statuses, held = upload_behind_lossy_links(
            ArduCopter, build_missions(plan), 100 + seed, 0.30, 0.10
        )
        for status, ok in zip(statuses, held, strict=True):
            verified += status == "verified"
            assert status != "verified" or ok  # never a false "verified"
    assert verified >= 8


def test_its_home_is_slot_0_whatever_was_sent(plan: Plan) -> None:
    copter = _copter()
    assert _upload(build_missions(plan)[0], copter)[0] == "verified"
    home = copter.stored[0]
    assert (home.x, home.y) == (round(HOME[0] * 1e7), round(HOME[1] * 1e7))
