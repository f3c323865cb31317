"""The messages viser's browser client sends while the operator drags a transform gizmo, sent
from a test over a real websocket (the same path as a mouse drag): straight to a real viser
server, or through the API's relay (``/api/viz/scene``) as the browser does."""

from __future__ import annotations

import time

import msgspec
import viser
from websockets.sync.client import connect
from websockets.typing import Subprotocol

PROTOCOL = f"viser-v{viser.__version__}"


def drag_gizmo(
    url: str, name: str, xyz: tuple[float, float, float], headers: dict[str, str] | None = None
) -> None:
    """Drag the gizmo ``name`` to ``xyz`` over the websocket ``url``: drag start, one pose
    update, drag end."""
    with connect(url, subprotocols=[Subprotocol(PROTOCOL)], additional_headers=headers) as ws:
        for message in (
            {"type": "TransformControlsDragStartMessage", "name": name, "owner": ""},
            {
                "type": "TransformControlsUpdateMessage",
                "name": name,
                "wxyz": [1.0, 0, 0, 0],
                "position": list(xyz),
                "owner": "",
            },
            {"type": "TransformControlsDragEndMessage", "name": name, "owner": ""},
        ):
            ws.send(msgspec.msgpack.encode(message))
        time.sleep(0.5)  # the server handles messages of a connection while it is open


def click_node(url: str, name: str, headers: dict[str, str] | None = None) -> None:
    """Click the scene node ``name`` (e.g. an obstacle's cylinder), as the viewer does: viser
    counts a viewer as connected (and dispatches its clicks) once it has reported its camera."""
    with connect(url, subprotocols=[Subprotocol(PROTOCOL)], additional_headers=headers) as ws:
        ws.send(
            msgspec.msgpack.encode(
                {
                    "type": "ViewerCameraMessage",
                    "wxyz": [1.0, 0.0, 0.0, 0.0],
                    "position": [0.0, 0.0, 100.0],
                    "fov": 1.0,
                    "near": 0.01,
                    "far": 1000.0,
                    "image_height": 600,
                    "image_width": 800,
                    "look_at": [0.0, 0.0, 0.0],
                    "up_direction": [0.0, 0.0, 1.0],
                }
            )
        )
        time.sleep(0.2)
        ws.send(
            msgspec.msgpack.encode(
                {
                    "type": "SceneNodeClickMessage",
                    "name": name,
                    "instance_index": None,
                    "ray_origin": [0.0, 0.0, 100.0],
                    "ray_direction": [0.0, 0.0, -1.0],
                    "screen_pos": [0.5, 0.5],
                    "modifier": None,
                    "owner": "",
                }
            )
        )
        time.sleep(0.5)
