"""Fleets of scripted vehicles on real UDP ports (some that fly a plan in real time), and one
fleet's whole upload through lossy relays (probe → release → upload, the path the CLI and the
API take)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, TypeVar

import numpy as np
import pytest

from gpso.core.types import AltitudeFrame
from gpso.scenario import Plan
from gpso.terrain.frame import local_frame
from gpso.vehicle.layout import MissionSettings
from gpso.vehicle.link import Vehicle
from gpso.vehicle.mission_protocol import Timeouts, upload_all
from gpso.vehicle.probe import probe_all
from gpso.vehicle.release import Fleet, FleetMismatch, release
from tests.support.vehicles.ardupilot import ArduCopter
from tests.support.vehicles.autopilot import Param, State
from tests.support.vehicles.copter_flight import FlyingArduCopter
from tests.support.vehicles.holding import holds
from tests.support.vehicles.kinematics import Flying
from tests.support.vehicles.links import LossyProxy, UdpVehicle
from tests.support.vehicles.mavsdk_peer import free_udp_port
from tests.support.vehicles.px4 import Px4

Scripted = TypeVar("Scripted", ArduCopter, Px4, ArduCopter | Px4)


def flying_formation(
    plan: Plan,
    satellites: int = 12,
    params: dict[str, Param] | None = None,
    kinds: Sequence[type[Flying]] = (),
) -> list[UdpVehicle[Flying]]:
    """One flying vehicle per UAV of ``plan`` on a UDP port (ArduCopters, or ``kinds`` in the
    plan's UAV order), on the ground at its planned start (systems 1, 2, …), flying in real
    time; ``params``: parameters set on each (a quicker landing, a lower return altitude)."""
    frame = local_frame(plan.scenario)
    out = []
    for n, u in enumerate(plan.uavs, 1):
        lat, lon = frame.geodetic(np.array([u.waypoints[0][0]]), np.array([u.waypoints[0][1]]))
        home = (float(lat[0]), float(lon[0]), float(u.ground[0]))
        kind = kinds[n - 1] if kinds else FlyingArduCopter
        copter = kind(
            Vehicle(u.id, "udp", n),
            State(home=home, satellites=satellites, params=dict(params or {})),
            gps_noise_m=0.02,
        )
        out.append(UdpVehicle(copter, free_udp_port()))
    return out


def udp_fleet(kinds: list[type[Scripted]]) -> list[UdpVehicle[Scripted]]:
    """Scripted vehicles of ``kinds`` on UDP ports, systems 1, 2, …"""
    return [
        UdpVehicle(kind(Vehicle(f"v{n}", "udp", n)), free_udp_port())
        for n, kind in enumerate(kinds, 1)
    ]


def upload_over_lossy_udp(
    plan: Plan, frame: AltitudeFrame, end: Literal["hold", "land", "rtl"]
) -> None:
    """Probe, release and upload ``plan`` to a fleet behind relays that drop, duplicate and
    reorder 10 % of the datagrams both ways: an ArduCopter, a PX4 and an ArduCopter (three
    ArduCopters for the terrain frame, which PX4 has not got; the mixed fleet asked for it
    with the relative frame is refused naming the PX4 vehicle). Each ends verified and holds
    its layout's mission exactly."""
    kinds: list[type[ArduCopter | Px4]] = [ArduCopter, Px4, ArduCopter]
    if frame == "terrain":
        kinds = [ArduCopter] * 3
    fleet = udp_fleet(kinds)
    proxies = [
        LossyProxy(v.sock.getsockname()[1], seed=n, drop=0.10, duplicate=0.10, reorder=0.10)
        for n, v in enumerate(fleet)
    ]
    try:
        vehicles = [
            Vehicle(u.id, f"udpout:127.0.0.1:{p.port}", n)
            for n, (u, p) in enumerate(zip(plan.uavs, proxies, strict=True), 1)
        ]
        states = probe_all(vehicles, listen_s=5.0)
        settings = MissionSettings(altitude_frame=frame, end=end)
        if frame == "relative":  # the mixed fleet, asked for terrain-frame missions
            terrain = settings.model_copy(update={"altitude_frame": "terrain"})
            with pytest.raises(FleetMismatch, match="f1: PX4 has no terrain altitude frame"):
                release(plan, terrain, fleet=Fleet(vehicles, states))
        released = release(plan, settings, fleet=Fleet(vehicles, states))
        missions = released.missions
        # Terrain frame: the links serve the ArduCopters the plan's terrain, and each mission
        # goes once its vehicle has the terrain of its waypoints (through the same relays).
        results = upload_all(
            vehicles, missions, timeouts=Timeouts(heartbeat_s=5.0), terrain=released.terrain
        )
        assert [r.status for r in results] == ["verified"] * 3, (frame, end, results)
        if frame == "terrain":
            assert all(v.autopilot.received.count("TERRAIN_CHECK") > 0 for v in fleet)
        for v, m in zip(fleet, missions, strict=True):
            assert m.autopilot == ("px4" if isinstance(v.autopilot, Px4) else "ardupilot")
            assert holds(v.autopilot, m), (frame, end, m.uav_id)
    finally:
        for p in proxies:
            p.stop()
        for v in fleet:
            v.stop()
