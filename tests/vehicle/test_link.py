"""The link to a vehicle on a real UDP socket: MAVLink 2 from the first byte, our own identity
(not QGroundControl's), only the vehicle's autopilot component counted as the vehicle, and one
user of a vehicle at a time."""

from __future__ import annotations

import socket
import threading

import pytest
from pymavlink.dialects.v20 import common as mavlink

from gpso.vehicle.link import GCS_COMPONENT, GCS_SYSTEM, LinkInUse, MavlinkLink, Vehicle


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


def test_one_user_per_vehicle_the_second_waits_for_the_first_or_is_told_it_is_busy() -> None:
    """A vehicle answers the address that wrote to it last, so two links open to it at once
    would each lose answers: the second user waits for the first to close; past its wait it
    is told who has the vehicle; another vehicle on the same connection is not held up."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vehicle_side:
        vehicle_side.bind(("127.0.0.1", 0))
        connection = f"udpout:127.0.0.1:{vehicle_side.getsockname()[1]}"
        first = MavlinkLink(Vehicle("leader", connection, 1))
        with pytest.raises(LinkInUse, match=rf"system 1 on {connection} is in use .*0.2 s"):
            MavlinkLink(Vehicle("leader", connection, 1), wait_s=0.2)
        other = MavlinkLink(Vehicle("f1", connection, 2), wait_s=0.2)  # its own system id
        other.close()
        opened = threading.Event()
        second: list[MavlinkLink] = []

        def wait_for_it() -> None:
            second.append(MavlinkLink(Vehicle("leader", connection, 1), wait_s=10))
            opened.set()

        waiter = threading.Thread(target=wait_for_it)
        waiter.start()
        assert not opened.wait(0.5)  # still the first one's
        first.close()
        first.close()  # a second close gives nothing back twice
        assert opened.wait(5)
        waiter.join()
        with pytest.raises(LinkInUse):  # the second user has it now
            MavlinkLink(Vehicle("leader", connection, 1), wait_s=0.2)
        second[0].close()
        MavlinkLink(Vehicle("leader", connection, 1), wait_s=0.2).close()
