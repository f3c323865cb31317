"""The ready state per vehicle (gpso.vehicle.probe) before an upload, against the scripted
ArduCopter (tests/support/vehicles/ardupilot.py) behind the Link seam and on a real UDP socket
through the CLI."""

from __future__ import annotations

import subprocess
from collections.abc import Callable
from pathlib import Path

from gpso.vehicle.link import MemoryLink, Vehicle
from gpso.vehicle.probe import probe, probe_all
from tests.support.server import GPSO
from tests.support.vehicles.ardupilot import ArduCopter
from tests.support.vehicles.autopilot import State
from tests.support.vehicles.links import UdpVehicle
from tests.support.vehicles.mavsdk_peer import free_udp_port


def _connect(copter: ArduCopter) -> Callable[[Vehicle], MemoryLink]:
    return lambda v: MemoryLink(v, copter)


def test_a_disarmed_copter_with_a_fix_and_a_home_is_ready() -> None:
    v = Vehicle("leader", "scripted", 1)
    s = probe(v, listen_s=1.0, connect=_connect(ArduCopter(v)))
    assert s.heartbeat and s.ready and s.problems == []
    assert (s.autopilot, s.vehicle_type, s.armed, s.mission_int) == (
        "ardupilot",
        "quadrotor",
        False,
        True,
    )
    assert (s.gps_fix, s.satellites, s.home_set, s.battery_percent) == (3, 12, True, 87)
    assert s.battery_v == 15.8


def test_what_keeps_a_vehicle_from_being_ready_is_named() -> None:
    v = Vehicle("f1", "scripted", 2)
    copter = ArduCopter(v, State(armed=True, satellites=3))
    armed = probe(v, listen_s=1.0, connect=_connect(copter))
    assert not armed.ready
    assert armed.problems == [
        "armed: a mission is uploaded to a disarmed vehicle",
        "no 3-D GPS fix",
    ]


def test_gpso_vehicles_over_udp_names_a_wrong_system_id_and_shows_the_parameters() -> None:
    """Two real UDP vehicles: one configured right, one configured as system 7 while it is
    system 2; ``gpso vehicles`` shows the first ready with its flight parameters and names what
    the second link hears."""
    ports = [free_udp_port(), free_udp_port()]
    copters = [
        UdpVehicle(ArduCopter(Vehicle(f"v{n}", "udp", n)), port)
        for n, port in zip((1, 2), ports, strict=True)
    ]
    try:
        configured = [
            Vehicle("leader", f"udpout:127.0.0.1:{ports[0]}", 1),
            Vehicle("f1", f"udpout:127.0.0.1:{ports[1]}", 7),
        ]
        states = probe_all(configured, listen_s=3.0)
        assert states[0].ready, states[0].problems
        assert states[1].problems == [
            "no heartbeat from system 7 (heard system 2: is the system id right?)"
        ]
        r = subprocess.run(
            [
                GPSO,
                "vehicles",
                f"--vehicle=leader=udpout:127.0.0.1:{ports[0]}@1",
                f"--vehicle=f1=udpout:127.0.0.1:{ports[1]}@7",
                "--listen",
                "3",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert r.returncode == 1, r.stdout + r.stderr  # one is not ready
        assert "ready" in r.stdout and "not" in r.stdout  # "not ready" may wrap in the table
        assert "f1 no heartbeat from system 7 (heard system 2" in r.stderr
        # leader's flight parameters: WPNAV_SPEED 10 m/s, WPNAV_ACCEL 2.5 m/s², radius 2 m
        assert "10.0" in r.stdout and "2.5" in r.stdout and "2.0" in r.stdout
    finally:
        for c in copters:
            c.stop()


def test_gpso_vehicles_names_a_terrain_plan_it_cannot_read(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.json"
    r = subprocess.run(
        [
            GPSO,
            "vehicles",
            "--vehicle=leader=udpout:127.0.0.1:14551@1",
            "--terrain-for",
            str(missing),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert "--terrain-for nowhere.json: No such file or directory" in r.stderr
