"""The messages viser's browser client sends while the operator drags a transform gizmo, sent
from a test over a real websocket (the same path as a mouse drag): straight to a real viser
server, or through the API's relay (``/api/viz/scene``) as the browser does."""

from __future__ import annotations

import time

import msgspec
import viser
from websockets.sync.client import connect

PROTOCOL = f"viser-v{viser.__version__}"


def drag_gizmo(url: str, name: str, xyz: tuple[float, float, float],
               headers: dict[str, str] | None = None) -> None:  # fmt: skip
    """Drag the gizmo ``name`` to ``xyz`` over the websocket ``url``: drag start, one pose
    update, drag end."""
    with connect(url, subprotocols=[PROTOCOL], additional_headers=headers) as ws:  # type: ignore[list-item]
        for message in (
            {"type": "TransformControlsDragStartMessage", "name": name, "owner": ""},
            {"type": "TransformControlsUpdateMessage", "name": name, "wxyz": [1.0, 0, 0, 0],
             "position": list(xyz), "owner": ""},
            {"type": "TransformControlsDragEndMessage", "name": name, "owner": ""},
        ):  # fmt: skip
            ws.send(msgspec.msgpack.encode(message))
        time.sleep(0.5)  # the server handles messages of a connection while it is open
