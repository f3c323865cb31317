"""The messages viser's browser client sends while the operator drags a transform gizmo, sent
from a test over a real websocket (the same path as a mouse drag): straight to a real viser
server, or through the API's relay (``/api/viz/scene``) as the browser does.

viser handles a connection's messages only while it is open, so each function keeps its socket
open until the caller's ``until`` sees the server act on them (polled, with a deadline): never
a fixed wait.
"""

from __future__ import annotations

from collections.abc import Callable

import msgspec
import viser
from websockets.sync.client import connect
from websockets.typing import Subprotocol

from tests.support.waiting import wait_until

PROTOCOL = f"viser-v{viser.__version__}"
#: How long the server may take to act on the messages.
HANDLED_S = 10.0


def drag_gizmo(
    url: str,
    name: str,
    xyz: tuple[float, float, float],
    until: Callable[[], object],
    headers: dict[str, str] | None = None,
) -> None:
    """Drag the gizmo ``name`` to ``xyz`` over the websocket ``url``: drag start, one pose
    update, drag end; the socket stays open until ``until()`` holds."""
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
        wait_until(until, HANDLED_S, f"the drag of {name} handled")


def click_node(
    url: str, name: str, until: Callable[[], object], headers: dict[str, str] | None = None
) -> None:
    """Click the scene node ``name`` (e.g. an obstacle's cylinder), as the viewer does, until
    ``until()`` holds. viser dispatches a viewer's clicks once it has taken its camera, which
    it does in its own time after the camera message: the click (a selection, the same each
    time) is sent again at each poll until the server has acted on it."""
    click = msgspec.msgpack.encode(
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

        def clicked() -> object:
            if done := until():
                return done
            ws.send(click)
            return None

        wait_until(clicked, HANDLED_S, f"the click on {name} handled", every=0.1)
