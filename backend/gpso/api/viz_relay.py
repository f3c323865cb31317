"""The 3-D view through the API: viser's page and a websocket relay to the internal viser server.

Viser has no authentication and no origin check, so its own server listens only on a private
loopback address (``gpso.viz.scene.private_loopback``) and the browser talks to this relay instead:
``GET /api/viz/scene/`` serves viser's single-file client, whose websocket then opens at
``/api/viz/scene`` on the same origin. Both pass the guard (``gpso.api.guard``: trusted Host, the
token by header or session cookie, and for the websocket an Origin of this server), so the 3-D
view has the same auth rule as every other route. Messages are relayed unchanged in both
directions; viser's own version check (its websocket subprotocol) is passed through.
"""

from __future__ import annotations

import asyncio
import contextlib
from pathlib import Path

import viser
from fastapi import WebSocket, WebSocketDisconnect
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake
from websockets.typing import Subprotocol

__all__ = ["VIEWER_PAGE", "relay"]

#: viser's browser client: one HTML file with every script and asset inlined (works offline).
VIEWER_PAGE = Path(viser.__file__).parent / "client" / "build" / "index.html"
#: Largest message relayed (viser's own limit: scene uploads and renders).
MAX_MESSAGE = 50 * 1024 * 1024
#: The close code the browser gets when the relay cannot reach the viser server.
UNAVAILABLE = 1011


async def relay(browser: WebSocket, upstream_url: str) -> None:
    """Connect to viser at ``upstream_url`` with the subprotocol the browser offered, accept the
    browser with the one viser chose, and pump messages both ways until either side closes."""
    offered = [p for p in browser.scope.get("subprotocols", []) if p.startswith("viser-v")]
    try:
        upstream = await connect(
            upstream_url,
            subprotocols=[Subprotocol(p) for p in offered] or None,
            max_size=MAX_MESSAGE,
            compression=None,
            open_timeout=5,
        )
    except (OSError, InvalidHandshake, TimeoutError):
        await browser.close(UNAVAILABLE, "the 3-D view's server is not reachable")
        return
    async with upstream:
        await browser.accept(subprotocol=upstream.subprotocol)
        down = asyncio.create_task(_to_browser(upstream, browser))
        up = asyncio.create_task(_to_viser(browser, upstream))
        _, pending = await asyncio.wait({down, up}, return_when=asyncio.FIRST_COMPLETED)
        for task in pending:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
    code = upstream.close_code if upstream.close_code not in (None, 1005, 1006) else 1000
    with contextlib.suppress(RuntimeError):  # the browser closed first
        await browser.close(code, upstream.close_reason or "")


#: How a pump ends when its other side has gone: viser closed, or the browser did.
_GONE = (ConnectionClosed, WebSocketDisconnect, RuntimeError)


async def _to_browser(upstream: ClientConnection, browser: WebSocket) -> None:
    with contextlib.suppress(*_GONE):
        async for message in upstream:
            if isinstance(message, bytes):
                await browser.send_bytes(message)
            else:
                await browser.send_text(message)


async def _to_viser(browser: WebSocket, upstream: ClientConnection) -> None:
    with contextlib.suppress(*_GONE):
        while True:
            message = await browser.receive()
            if message["type"] == "websocket.disconnect":
                await upstream.close()
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text", ""))
