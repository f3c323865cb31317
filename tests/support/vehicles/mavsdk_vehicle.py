"""A vehicle-side MAVLink peer for the tests: MAVSDK as an autopilot with its mission server.

Run as ``python -m tests.support.vehicles.mavsdk_vehicle PORT SYSID OUT``: listens on
udpin://127.0.0.1:PORT as system SYSID and writes every mission it receives to OUT (JSON, one
mission per line), until killed. It is MAVSDK's implementation of the protocol, not ours.
"""

from __future__ import annotations

import json
import sys
import time

from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.mission_raw_server import MissionRawServer


def main() -> None:
    port, sysid, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    cfg = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
    cfg.system_id = sysid
    mav = Mavsdk(cfg)
    mav.add_any_connection(f"udpin://127.0.0.1:{port}")
    server = MissionRawServer(mav.server_component())

    def received(result, plan, _user=None):  # type: ignore[no-untyped-def]
        items = [
            {
                k: getattr(it, k)
                for k in (
                    "seq",
                    "frame",
                    "command",
                    "current",
                    "autocontinue",
                    "param1",
                    "param2",
                    "param3",
                    "param4",
                    "x",
                    "y",
                    "z",
                    "mission_type",
                )
            }
            for it in plan.mission_items
        ]
        with open(out, "a") as f:
            f.write(json.dumps({"result": str(result), "items": items}) + "\n")

    server.subscribe_incoming_mission(received)
    print("ready", flush=True)
    while True:
        time.sleep(1)


if __name__ == "__main__":
    main()
