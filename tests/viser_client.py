"""The messages viser's browser client sends while the operator drags a transform gizmo, sent
from a test over a real websocket to a real viser server (the same path as a mouse drag)."""

from __future__ import annotations

import time

import msgspec
import viser
from websockets.sync.client import connect


def drag_gizmo(port: int, name: str, xyz: tuple[float, float, float]) -> None:
    """Drag the gizmo ``name`` to ``xyz``: drag start, one pose update, drag end."""
    protocol = f"viser-v{viser.__version__}"
    with connect(f"ws://127.0.0.1:{port}", subprotocols=[protocol]) as ws:  # type: ignore[list-item]
        for message in (
            {"type": "TransformControlsDragStartMessage", "name": name, "owner": ""},
            {"type": "TransformControlsUpdateMessage", "name": name, "wxyz": [1.0, 0, 0, 0],
             "position": list(xyz), "owner": ""},
            {"type": "TransformControlsDragEndMessage", "name": name, "owner": ""},
        ):  # fmt: skip
            ws.send(msgspec.msgpack.encode(message))
        time.sleep(0.5)  # the server handles messages of a connection while it is open
