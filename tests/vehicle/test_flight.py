"""A formation flown by scripted ArduCopters (tests/support/vehicles/copter_flight.py) through
gpso.vehicle.flying, on a simulated clock: preflight, the synchronized start in the missions,
the flight against the timed plan, Hold, a lost vehicle, refusals that arm nothing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from gpso.core.types import Autopilot
from gpso.safety import TimedPaths
from gpso.safety.tracking import TimedMotion
from gpso.scenario import Plan
from gpso.terrain.frame import local_frame
from gpso.vehicle.flight_log import read_log, read_tlog, report_of
from gpso.vehicle.flying import MAX_EVENTS, FormationFlight, StartRefused
from gpso.vehicle.telemetry import TEXTS
from gpso.viz.flight_plots import plot_flight
from tests.support.dataflash import write_gps_log
from tests.support.field_test import FAST, PARK_TRIANGLE, missions_for, simulated_formation
from tests.support.plans import load_plan
from tests.support.vehicles.copter_flight import BRAKE, FlyingArduCopter
from tests.support.vehicles.px4_flight import FlyingPx4


@pytest.fixture(scope="module")
def plan() -> Plan:
    """The paper's field test (section V): the park-triangle plan of docs/examples."""
    return load_plan(PARK_TRIANGLE)


Kind = type[FlyingArduCopter | FlyingPx4]
KINDS = pytest.mark.parametrize("kind", [FlyingArduCopter, FlyingPx4], ids=["ardupilot", "px4"])


def _started(
    plan: Plan, tmp_path: Path, kind: Kind
) -> tuple[dict[str, FlyingArduCopter | FlyingPx4], FormationFlight, float]:
    """Three vehicles of ``kind`` started together: their flight and its start instant."""
    copters, flight = simulated_formation(plan, tmp_path / "flight", kind)
    autopilot: Autopilot = "ardupilot" if kind is FlyingArduCopter else "px4"
    return copters, flight, flight.start(missions_for(plan, autopilot), FAST)


@KINDS
def test_the_formation_leaves_together_and_keeps_to_the_timetable(
    plan: Plan, tmp_path: Path, kind: Kind
) -> None:
    # Three ArduCopters (a timed wait in each mission) or three PX4s (taken off and put on
    # their starts by the ground station, MISSION_START to all at the instant).
    copters, flight, at = _started(plan, tmp_path, kind)
    flight.run_for(at - flight.clock.now() + flight.motion.duration_s + 30.0)
    flight.close()
    # Each left its start when its own clock said so (ArduCopter) or on the command (PX4): 70
    # ms of clock errors and the 50 ms steps of the firmware's loop apart at most.
    left = [c.departure_ms / 1000.0 for c in copters.values()]
    assert max(left) - min(left) <= 0.2
    # Against the timed plan, sampled from the telemetry (the vehicles' own UTC of each
    # sample), the flown positions are within 1 m RMS, and every pair keeps r_i + r_j + d_s.
    paths = TimedPaths.of(plan)
    motion = TimedMotion(paths.xyz, paths.times)
    frame = local_frame(plan.scenario)
    errors = []
    for n, u in enumerate(plan.uavs):
        track = flight.vehicles[u.id].track
        for s in track.samples:
            if s.utc_s is None:
                continue  # before its SYSTEM_TIME was heard
            t = s.utc_s - at
            if 0.0 <= t <= motion.duration_s:
                x, y = frame.local(np.array([s.lat]), np.array([s.lon]))
                pos = np.array([x[0], y[0], s.alt_amsl_m])
                errors.append(float(np.linalg.norm(pos - motion.at(t)[n])))
    assert len(errors) > 3 * 8 * motion.duration_s  # ≥ 8 Hz of the 10 Hz asked for
    assert float(np.sqrt(np.mean(np.square(errors)))) <= 1.0
    assert flight.raised == []  # no margin was eaten, no vehicle lost: no alarm
    report = flight.report()
    assert report.min_separation_margin_m is not None and report.min_separation_margin_m >= 0.0
    # They landed and disarmed at their targets.
    assert all(not c.state.armed and c.body.landed for c in copters.values())
    # The tlogs are MAVLink telemetry logs pymavlink reads back.
    log = mavutil.mavlink_connection(str(tmp_path / "flight" / "leader.tlog"))
    kinds = set()
    while (m := log.recv_match()) is not None:
        kinds.add(m.get_type())
    assert {"HEARTBEAT", "GLOBAL_POSITION_INT", "STATUSTEXT"} <= kinds


@KINDS
def test_hold_stops_every_vehicle_within_a_second(plan: Plan, tmp_path: Path, kind: Kind) -> None:
    copters, flight, at = _started(plan, tmp_path, kind)
    flight.run_for(at - flight.clock.now() + 20.0)
    results = flight.hold()
    assert set(results.values()) == {0}  # MAV_RESULT_ACCEPTED from every vehicle
    flight.run_for(1.0)
    for c in copters.values():  # ArduCopter BRAKE, PX4 HOLD (AUTO_LOITER)
        assert c.mode_label == "hold" and float(np.linalg.norm(c.body.vel)) < 0.05


def test_a_lost_vehicle_raises_the_alarm_within_three_seconds(plan: Plan, tmp_path: Path) -> None:
    copters, flight = simulated_formation(plan, tmp_path / "flight", FlyingArduCopter)
    at = flight.start(missions_for(plan), FAST)
    flight.run_for(at - flight.clock.now() + 10.0)
    copters["f2"].silent = True
    lost_at = flight.clock.now()
    flight.run_for(3.2)
    alarms = [e for e in flight.raised if e.uav == "f2"]
    assert alarms and alarms[0].utc_s - lost_at <= 3.0 + 0.1
    # The policy (hold) stops the others.
    assert copters["leader"].mode == BRAKE and copters["f1"].mode == BRAKE


def test_a_start_with_a_vehicle_out_of_place_or_without_gps_arms_nothing(
    plan: Plan, tmp_path: Path
) -> None:
    copters, flight = simulated_formation(plan, tmp_path / "flight", FlyingArduCopter)
    copters["f1"].state.satellites = 4
    lat, lon, alt = copters["f2"].state.home
    copters["f2"].state.home = (lat + 1e-4, lon, alt)  # 11 m north of its start
    with pytest.raises(StartRefused) as refused:
        flight.start(missions_for(plan), FAST)
    text = "; ".join(refused.value.problems)
    assert "f1: gps" in text and "f1: pre-arm" in text
    assert "f2: position" in text and "from its start" in text
    assert not any(c.state.armed for c in copters.values())


def test_the_report_of_the_flight_and_of_its_tlogs_agree(plan: Plan, tmp_path: Path) -> None:
    _, flight = simulated_formation(plan, tmp_path / "flight", FlyingArduCopter)
    at = flight.start(missions_for(plan), FAST)
    flight.run_for(at - flight.clock.now() + flight.motion.duration_s + 30.0)
    live = flight.report()
    flight.close()
    tracks = {u.id: read_tlog(tmp_path / "flight" / f"{u.id}.tlog", u.id) for u in plan.uavs}
    assert report_of(plan, tracks, at) == live
    # What it says: the start skew of the vehicles' clocks (70 ms apart) and loop, every UAV
    # within 1 m RMS of its timetable, arrivals at every waypoint, the separation held.
    assert live.start_skew_s is not None and live.start_skew_s <= 0.2
    for row in live.uavs:
        assert row.rms_error_m is not None and row.rms_error_m <= 1.0
        assert all(a is not None for a in row.arrivals_s)
        assert row.departure_s is not None and abs(row.departure_s) <= 0.3
    assert live.min_separation_margin_m is not None and live.min_separation_margin_m >= 0.0
    assert all(s is not None and s < 2.0 for s in live.arrival_spread_s)
    # and as a picture (Figs. 11-13 of a flown formation)
    png = plot_flight(plan, live, tmp_path / "flight.png", simulated=True)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 50_000


def test_a_plan_that_tolerates_less_skew_than_the_start_achieves_is_refused(
    plan: Plan, tmp_path: Path
) -> None:
    tight = plan.model_copy(deep=True)
    assert tight.certificate is not None and tight.certificate.robustness is not None
    tight.certificate.robustness.start_skew_s = 0.05
    copters, flight = simulated_formation(tight, tmp_path / "flight", FlyingArduCopter)
    with pytest.raises(StartRefused) as refused:
        flight.start(missions_for(tight), FAST)
    assert any("tolerates a start skew of 0.05 s" in p for p in refused.value.problems)
    assert not any(c.state.armed for c in copters.values())


def test_a_vehicle_that_refuses_to_arm_leaves_every_vehicle_disarmed(
    plan: Plan, tmp_path: Path
) -> None:
    # f2 passes preflight but its arming check fails (a sensor it finds unhealthy then): the
    # others, armed a moment before, are disarmed again and nothing takes off.
    copters, flight = simulated_formation(plan, tmp_path / "flight", FlyingArduCopter)
    copters["f2"].arming_problem = "PreArm: Compass not healthy"
    with pytest.raises(StartRefused) as refused:
        flight.start(missions_for(plan), FAST)
    assert refused.value.problems == ["f2: arm refused (FAILED): PreArm: Compass not healthy"]
    assert not any(c.state.armed for c in copters.values())
    assert all(c.body.landed for c in copters.values())


def test_a_telemetry_flood_is_bounded_and_alarms_survive_it(plan: Plan, tmp_path: Path) -> None:
    copters, flight = simulated_formation(plan, tmp_path / "flight", FlyingArduCopter)
    flight.run_for(1.0)
    copters["f2"].silent = True
    flight.run_for(3.5)  # f2 lost: its alarm is raised
    for n in range(3 * MAX_EVENTS):
        copters["f1"].send(mavlink.MAVLink_statustext_message(6, f"flood {n}".encode()))
    flight.step()
    assert len(flight.events) == MAX_EVENTS
    assert len(flight.vehicles["f1"].track.texts) == TEXTS
    assert flight.vehicles["f1"].track.texts[-1][2] == f"flood {3 * MAX_EVENTS - 1}"
    assert [e.uav for e in flight.raised] == ["f2"]


def test_a_uav_pushed_off_its_track_raises_the_alarm_and_auto_hold_holds_everyone(
    plan: Plan, tmp_path: Path
) -> None:
    # A gust pushes f1 3 m sideways: more than the 1.0 m across the track the plan tolerates.
    copters, flight = simulated_formation(plan, tmp_path / "flight", FlyingArduCopter)
    flight.settings.auto_hold = True
    at = flight.start(missions_for(plan), FAST)
    flight.run_for(at - flight.clock.now() + 20.0)
    assert flight.raised == []
    copters["f1"].body.pos[:2] += (3.0 / np.sqrt(2), -3.0 / np.sqrt(2))
    flight.run_for(1.0)
    kinds = [e.text for e in flight.raised]
    assert any(t.startswith("f1: ") and "off its track (tolerated 1.0 m)" in t for t in kinds)
    assert all(c.mode == BRAKE for c in copters.values())
    assert any("auto hold" in e.text for e in flight.events)


def test_the_report_of_dataflash_logs_agrees_with_the_flights(plan: Plan, tmp_path: Path) -> None:
    # The autopilots' own logs (ArduPilot DataFlash, GPS messages at the telemetry's samples):
    # the same flight, so the same numbers to the resolution of the log (1 cm in altitude).
    _, flight = simulated_formation(plan, tmp_path / "flight", FlyingArduCopter)
    at = flight.start(missions_for(plan), FAST)
    flight.run_for(at - flight.clock.now() + flight.motion.duration_s + 30.0)
    live = flight.report()
    logs = {
        u: write_gps_log(tmp_path / f"{u}.bin", list(v.track.samples))
        for u, v in flight.vehicles.items()
    }
    from_bins = report_of(plan, {u: read_log(p, u) for u, p in logs.items()}, at)
    assert from_bins.start_skew_s == pytest.approx(live.start_skew_s, abs=0.01)
    for a, b in zip(from_bins.uavs, live.uavs, strict=True):
        assert a.samples == b.samples
        assert a.rms_error_m == pytest.approx(b.rms_error_m, abs=0.01)
        assert a.min_obstacle_clearance_m == pytest.approx(b.min_obstacle_clearance_m, abs=0.02)
    assert from_bins.min_separation_m == pytest.approx(live.min_separation_m, abs=0.02)


def test_a_link_that_carries_too_few_positions_is_named_before_start(
    plan: Plan, tmp_path: Path
) -> None:
    # f2 keeps its default stream (one position a second): too slow for the live view.
    copters, flight = simulated_formation(plan, tmp_path / "flight", FlyingArduCopter)
    copters["f2"].set_interval = lambda msg_id, interval_us: 4  # type: ignore[method-assign]
    flight.request_rates()
    links = {c.uav: c for c in flight.preflight() if c.item == "link"}
    assert links["leader"].ok and links["f1"].ok
    assert not links["f2"].ok and links["f2"].detail == "1 positions/s (4 needed)"
