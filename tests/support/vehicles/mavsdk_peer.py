"""Vehicle-side MAVLink peers for the tests: MAVSDK autopilots
(tests/support/vehicles/mavsdk_vehicle.py) on loopback UDP ports, each in its own process."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

from gpso.vehicle.link import Vehicle
from tests.support.scenarios import REPO
from tests.support.waiting import wait_until


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Peer:
    """A MAVSDK autopilot (system ``sysid``) listening on a loopback UDP port."""

    def __init__(self, sysid: int, out: Path) -> None:
        self.sysid, self.out, self.port = sysid, out, free_udp_port()
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "tests.support.vehicles.mavsdk_vehicle",
                str(self.port),
                str(sysid),
                str(out),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            cwd=REPO,
            # MAVSDK's server keeps component metadata in the temporary folder: the test's own.
            env={**os.environ, "TMPDIR": str(out.parent)},
        )
        assert self.proc.stdout is not None
        assert self.proc.stdout.readline().strip() == b"ready"

    def vehicle(self, uav_id: str) -> Vehicle:
        return Vehicle(uav_id, f"udpout:127.0.0.1:{self.port}", self.sysid)

    def received(self, at_least: int = 0, timeout_s: float = 5.0) -> list[list[dict[str, Any]]]:
        """The missions received so far, waiting up to ``timeout_s`` for ``at_least`` of them:
        MAVSDK reports a mission to its subscriber a moment after the protocol completes."""

        def lines() -> list[str]:
            return self.out.read_text().splitlines() if self.out.exists() else []

        if at_least:
            wait_until(lambda: len(lines()) >= at_least, timeout_s, f"{at_least} missions")
        return [json.loads(line)["items"] for line in lines()]

    def stop(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=10)
