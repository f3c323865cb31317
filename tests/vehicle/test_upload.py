"""Uploads over real UDP on loopback: to MAVSDK's mission server (an independent implementation
of the protocol, in its own process) through gpso.vehicle.mission_protocol, and ``gpso upload``
to the scripted ArduCopters and PX4s (tests/support/vehicles) behind lossy relays; the
protocol's error paths are in test_protocol.py, the firmware rules in test_ardupilot.py and
test_px4.py."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from gpso.safety import leg_commands
from gpso.scenario import Plan
from gpso.vehicle.layout import Mission, MissionSettings, build_missions
from gpso.vehicle.link import Vehicle
from gpso.vehicle.mission_protocol import Timeouts, upload_all
from gpso.vehicle.release import preflight
from tests.support.plans import PAPER_TRIANGLE, SIX, load_plan
from tests.support.server import GPSO
from tests.support.vehicles.ardupilot import ArduCopter
from tests.support.vehicles.holding import holds
from tests.support.vehicles.links import LossyProxy
from tests.support.vehicles.mavsdk_peer import Peer, free_udp_port
from tests.support.vehicles.px4 import Px4
from tests.support.vehicles.udp_fleet import udp_fleet, upload_over_lossy_udp

FAST = Timeouts(heartbeat_s=3.0, reply_s=0.4, retries=3)


@pytest.fixture(scope="module")
def triangle_plan() -> Plan:
    return load_plan()


@pytest.fixture
def peers(tmp_path: Path) -> Iterator[list[Peer]]:
    ps = [Peer(n, tmp_path / f"vehicle{n}.jsonl") for n in (1, 2, 3)]
    yield ps
    for p in ps:
        p.stop()


def _check_received(items: list[dict[str, Any]], mission: Mission) -> None:
    assert len(items) == len(mission.items)
    for got, want in zip(items, mission.items, strict=True):
        assert (got["seq"], got["command"], got["frame"]) == (want.seq, want.command, want.frame)
        assert got["x"] == round(want.lat_deg * 1e7) and got["y"] == round(want.lon_deg * 1e7)
        assert got["z"] == pytest.approx(want.alt_m, abs=0.01)
        if want.command == mavlink.MAV_CMD_DO_CHANGE_SPEED:
            assert got["param2"] == pytest.approx(want.param2, abs=1e-5)


def test_three_vehicles_receive_their_missions_concurrently(
    peers: list[Peer], triangle_plan: Plan
) -> None:
    missions = build_missions(triangle_plan)
    vehicles = [p.vehicle(m.uav_id) for p, m in zip(peers, missions, strict=True)]
    progress: dict[str, int] = {}

    def record(uav: str, sent: int, _total: int) -> None:
        progress[uav] = sent

    results = upload_all(vehicles, missions, timeouts=FAST, progress=record)
    assert [r.status for r in results] == ["verified"] * 3, [r.message for r in results]
    assert progress == {m.uav_id: len(m.items) for m in missions}
    for peer, mission in zip(peers, missions, strict=True):
        (items,) = peer.received(at_least=1)
        _check_received(items, mission)
    # The speeds the vehicles hold keep Algorithm 4's shared leg times (gpso.safety.timing).
    speeds = [i["param2"] for i in peers[0].received()[0] if i["command"] == 178]
    xyz = np.array([u.waypoints for u in triangle_plan.uavs])  # flat ground at 0 m
    expected, _ = leg_commands(
        xyz, np.array(triangle_plan.segment_times), triangle_plan.scenario.safety.flight
    )
    assert speeds == pytest.approx(expected[0].tolist(), abs=1e-5)


def test_no_vehicle_on_a_port_times_out_and_the_others_are_verified(
    peers: list[Peer], triangle_plan: Plan
) -> None:
    missions = build_missions(triangle_plan)
    silent = Vehicle("f2", f"udpout:127.0.0.1:{free_udp_port()}", 9)
    vehicles = [peers[0].vehicle("leader"), peers[1].vehicle("f1"), silent]
    started = time.monotonic()
    results = upload_all(vehicles, missions, timeouts=FAST)
    assert [r.status for r in results] == ["verified", "verified", "failed"]
    assert "no heartbeat from system 9" in results[2].message
    assert "heard" not in results[2].message  # nothing there at all
    assert time.monotonic() - started < 60  # bounded by the timeouts, never hangs


def test_a_vehicle_answering_as_another_system_is_named(
    peers: list[Peer], triangle_plan: Plan
) -> None:
    """The operator configured system 7, the vehicle on that link is system 1: the failure says
    which system was heard (MAVSDK's vehicle stands for the misconfigured autopilot)."""
    wrong = Vehicle("leader", peers[0].vehicle("leader").connection, 7)
    result = upload_all([wrong], build_missions(triangle_plan)[:1], timeouts=FAST)[0]
    assert result.status == "failed"
    assert "no heartbeat from system 7" in result.message
    assert f"(heard system {peers[0].sysid}: is the system id right?)" in result.message


def test_vehicle_killed_mid_upload_reports_an_unknown_state(
    peers: list[Peer], triangle_plan: Plan
) -> None:
    missions = build_missions(triangle_plan)
    vehicles = [p.vehicle(m.uav_id) for p, m in zip(peers, missions, strict=True)]

    def kill_f1(uav: str, sent: int, _total: int) -> None:
        if uav == "f1" and sent == 5 and peers[1].proc.poll() is None:
            peers[1].proc.kill()

    results = upload_all(vehicles, missions, timeouts=FAST, progress=kill_f1)
    assert results[0].status == "verified" and results[2].status == "verified"
    assert results[1].status == "unknown"
    assert "vehicle mission state unknown" in results[1].message


def test_preflight_refuses_what_must_not_fly(triangle_plan: Plan) -> None:
    v = [Vehicle("leader", "udpout:127.0.0.1:1", 1), Vehicle("f1", "udpout:127.0.0.1:2", 1)]
    problems = preflight(triangle_plan, v)
    assert "no vehicle given for UAV(s) f2" in problems
    assert "each vehicle needs its own system id" in problems


def _args(uavs: list[str], ports: list[int]) -> list[str]:
    return [
        f"--vehicle={u}=udpout:127.0.0.1:{p}@{n}"
        for n, (u, p) in enumerate(zip(uavs, ports, strict=True), 1)
    ]


def test_cli_upload_lays_out_checks_and_verifies(triangle_plan: Plan, tmp_path: Path) -> None:
    """``gpso upload`` to three scripted ArduCopters on UDP: a dry run looks at the vehicles
    and sends no mission; the upload verifies all three; a missing vehicle, a paper-mode plan
    and a wrong ``--autopilot`` are refused before anything is sent."""
    plan_file = tmp_path / "p.json"
    plan_file.write_text(triangle_plan.model_dump_json())
    fleet = udp_fleet([ArduCopter] * 3)
    try:
        args = _args(["leader", "f1", "f2"], [v.sock.getsockname()[1] for v in fleet])
        # A dry run sends no mission; --altitude-frame as in export: AMSL waypoints in frame 5
        # (GLOBAL_INT; home in 0), not 6.
        amsl = subprocess.run(
            [GPSO, "upload", str(plan_file), *args, "--dry-run", "--altitude-frame", "amsl"],
            capture_output=True,
            text=True,
        )
        assert amsl.returncode == 0 and "leader: 25 items (ardupilot)" in amsl.stdout, amsl.stderr
        assert all(v.autopilot.total == 0 for v in fleet)
        frames = {
            line.split("│")[2].strip()
            for line in amsl.stdout.splitlines()
            if line.count("│") > 8 and line.split("│")[3].strip() == "16"
        }
        assert frames == {"0", "5"}, amsl.stdout
        r = subprocess.run([GPSO, "upload", str(plan_file), *args], capture_output=True, text=True)
        assert r.returncode == 0, r.stdout + r.stderr
        assert r.stdout.count("verified") >= 3
        missions = build_missions(triangle_plan)
        assert all(holds(v.autopilot, m) for v, m in zip(fleet, missions, strict=True))
        refused = subprocess.run(
            [GPSO, "upload", str(plan_file), args[0]], capture_output=True, text=True
        )
        assert refused.returncode == 2 and "no vehicle given for UAV(s) f1, f2" in refused.stderr
        wrong = subprocess.run(
            [GPSO, "upload", str(plan_file), *args, "--autopilot", "px4"],
            capture_output=True,
            text=True,
        )
        assert wrong.returncode == 2
        assert "leader: the autopilot was given as px4, but its heartbeat says ardupilot" in (
            wrong.stderr
        )
        # A plan that is not certified field-safe (here: planned in paper mode) is not sent...
        paper_file = tmp_path / "paper.json"
        paper_file.write_text(load_plan(PAPER_TRIANGLE).model_dump_json())
        sent = [v.autopilot.received.count("MISSION_COUNT") for v in fleet]
        r = subprocess.run([GPSO, "upload", str(paper_file), *args], capture_output=True, text=True)
        assert r.returncode == 2 and "planned in paper mode" in r.stderr
        assert [v.autopilot.received.count("MISSION_COUNT") for v in fleet] == sent
        # ... unless the operator accepts the risk, which is said.
        r = subprocess.run(
            [GPSO, "upload", str(paper_file), *args, "--accept-risk"],
            capture_output=True,
            text=True,
        )
        assert r.returncode == 0, r.stdout + r.stderr
        assert "risk accepted" in r.stderr and r.stdout.count("verified") >= 3
    finally:
        for v in fleet:
            v.stop()


def test_an_armed_vehicle_is_refused_unless_overridden_twice(
    triangle_plan: Plan, tmp_path: Path
) -> None:
    plan_file = tmp_path / "p.json"
    plan_file.write_text(triangle_plan.model_dump_json())
    fleet = udp_fleet([ArduCopter] * 3)
    fleet[1].autopilot.state.armed = True
    try:
        args = _args(["leader", "f1", "f2"], [v.sock.getsockname()[1] for v in fleet])
        for overrides in ([], ["--allow-armed"]):
            r = subprocess.run(
                [GPSO, "upload", str(plan_file), *args, *overrides],
                capture_output=True,
                text=True,
            )
            assert r.returncode == 2 and "f1 armed" in r.stderr, r.stderr
            assert "give --allow-armed twice" in r.stderr
        assert all(v.autopilot.total == 0 for v in fleet)
        r = subprocess.run(
            [GPSO, "upload", str(plan_file), *args, "--allow-armed", "--allow-armed"],
            capture_output=True,
            text=True,
        )
        assert r.returncode == 0 and r.stdout.count("verified") >= 3, r.stdout + r.stderr
    finally:
        for v in fleet:
            v.stop()


def test_one_gpso_upload_verifies_three_arducopters_and_three_px4s_behind_lossy_relays(
    tmp_path: Path,
) -> None:
    """The issue's bar over real UDP: a mixed fleet of three ArduCopters and three PX4s, each
    behind a relay that drops 10 %, duplicates 10 % and reorders 10 % of the datagrams both
    ways; one ``gpso upload`` lays each mission out for the autopilot its vehicle reports,
    verifies all six, and each vehicle holds its plan's positions exactly (1e-7°). Each
    mission end with its own fleet, the three at once."""
    plan = load_plan(SIX)
    plan_file = tmp_path / "six.json"
    plan_file.write_text(plan.model_dump_json())
    with ThreadPoolExecutor(3) as pool:
        list(pool.map(lambda end: _upload_six(plan, plan_file, end), ("hold", "land", "rtl")))


def _upload_six(plan: Plan, plan_file: Path, end: str) -> None:
    kinds: list[type[ArduCopter | Px4]] = [ArduCopter, Px4] * 3
    fleet = udp_fleet(kinds)
    proxies = [
        LossyProxy(v.sock.getsockname()[1], seed=n, drop=0.10, duplicate=0.10, reorder=0.10)
        for n, v in enumerate(fleet)
    ]
    try:
        uavs = [u.id for u in plan.uavs]
        r = subprocess.run(
            [GPSO, "upload", str(plan_file), *_args(uavs, [p.port for p in proxies]), "--end", end],
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert r.returncode == 0, end + r.stdout + r.stderr
        assert r.stdout.count("verified") >= 6, end + r.stdout
        for kind_of in ("ardupilot", "px4"):
            settings = MissionSettings(autopilot=kind_of, end=end)
            missions = build_missions(plan, settings)
            for v, m in zip(fleet, missions, strict=True):
                if (kind_of == "px4") == isinstance(v.autopilot, Px4):
                    assert holds(v.autopilot, m), (end, m.uav_id, kind_of)
    finally:
        for p in proxies:
            p.stop()
        for v in fleet:
            v.stop()


def test_both_layouts_every_frame_and_end_over_lossy_udp(triangle_plan: Plan) -> None:
    """The relative and AMSL frames × every mission end, six fleets at once, each vehicle
    behind a relay that drops, duplicates and reorders 10 % of the datagrams both ways, on the
    path the CLI and the API take (probe → release → upload): an ArduCopter, a PX4 and an
    ArduCopter end verified and hold their layout's mission exactly; the mixed fleet asked for
    terrain-frame missions is refused naming the PX4 vehicle. (The terrain frame, which waits
    for each vehicle's terrain, is in test_terrain.py.)"""
    combos = [(f, e) for f in ("relative", "amsl") for e in ("hold", "land", "rtl")]
    with ThreadPoolExecutor(len(combos)) as pool:
        list(pool.map(lambda c: upload_over_lossy_udp(triangle_plan, *c), combos))
