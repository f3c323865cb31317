"""The link to a vehicle on a real UDP socket: MAVLink 2 from the first byte, our own identity
(not QGroundControl's), and only the vehicle's autopilot component counted as the vehicle."""

from __future__ import annotations

import socket

from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import GCS_COMPONENT, GCS_SYSTEM, MavlinkLink, Vehicle


def test_the_first_datagram_is_mavlink_2_from_our_own_identity() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vehicle_side:
        vehicle_side.bind(("127.0.0.1", 0))
        vehicle_side.settimeout(5)
        port = vehicle_side.getsockname()[1]
        link = MavlinkLink(Vehicle("leader", f"udpout:127.0.0.1:{port}", 1))
        try:
            data, _ = vehicle_side.recvfrom(512)  # our 1 Hz heartbeat, sent before anything else
        finally:
            link.close()
    assert data[0] == 0xFD  # MAVLink 2's start byte (MAVLink 1: 0xFE)
    decoder = mavlink.MAVLink(None)
    (heartbeat,) = decoder.parse_buffer(data)
    assert heartbeat.get_type() == "HEARTBEAT" and heartbeat.type == mavlink.MAV_TYPE_GCS
    assert (heartbeat.get_srcSystem(), heartbeat.get_srcComponent()) == (GCS_SYSTEM, GCS_COMPONENT)
    assert GCS_COMPONENT != mavlink.MAV_COMP_ID_MISSIONPLANNER  # not QGroundControl's 190
