"""The 3-D view through a real ``gpso serve`` with a token: viser's page and websocket only through
the API's relay, behind the token and the Origin check; the viser server itself unannounced on a
private loopback address. The peer is viser's own server (the one the product runs) and its
message protocol as its browser client speaks it (tests/support/viser_client.py)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect
from websockets.typing import Subprotocol

from gpso.viz.scene import private_loopback
from tests.support.scenarios import small_triangle
from tests.support.server import Server
from tests.support.viser_client import PROTOCOL, click_node, drag_gizmo

TOKEN = "relay-token-1"
AUTH = {"Authorization": f"Bearer {TOKEN}", "X-GPSO-Client": "test"}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    s = Server(
        tmp_path_factory.mktemp("relay"), workers=1, viz=True, env={"GPSO_API_TOKEN": TOKEN}
    ).start()
    try:
        yield s
    finally:
        s.stop()


def _relay(server: Server) -> str:
    return server.url.replace("http://", "ws://") + "/api/viz/scene"


def _refused_status(url: str, headers: dict[str, str]) -> int:
    with (
        pytest.raises(InvalidStatus) as refused,
        connect(url, subprotocols=[Subprotocol(PROTOCOL)], additional_headers=headers),
    ):
        pass
    return refused.value.response.status_code


def test_the_viewer_page_needs_the_token_and_refuses_foreign_frames(server: Server) -> None:
    assert httpx.get(f"{server.url}/api/viz/scene/").status_code == 401
    r = httpx.get(f"{server.url}/api/viz/scene/", headers=AUTH)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert r.headers["x-frame-options"] == "SAMEORIGIN" and "<html" in r.text[:200].lower()
    state = httpx.get(f"{server.url}/api/viz", headers=AUTH).json()
    assert state["url"] == "/api/viz/scene/" and "port" not in str(sorted(state))


def test_websocket_refusals_name_the_reason(server: Server) -> None:
    url = _relay(server)
    assert _refused_status(url, {"Origin": server.url}) == 401  # no token
    assert _refused_status(url, {**AUTH, "Origin": "http://evil.example"}) == 403
    assert _refused_status(url, {**AUTH, "Host": "rebound.example"}) == 400
    # A web page of the server's own origin without the session cookie gets no scene either.
    assert _refused_status(url, {"Origin": server.url, "Cookie": "gpso_session=wrong"}) == 401


def test_the_browser_path_relays_the_scene_and_its_gizmo_drags(server: Server) -> None:
    # The web client's session cookie, as the browser sends it with the iframe's websocket.
    r = httpx.post(f"{server.url}/api/session", json={"token": TOKEN})
    cookie = {"Cookie": f"gpso_session={r.cookies['gpso_session']}", "Origin": server.url}
    shown = httpx.post(
        f"{server.url}/api/viz/show", headers=AUTH, json={"scenario": small_triangle()}
    ).json()
    before = shown["revision"]
    with connect(
        _relay(server), subprotocols=[Subprotocol(PROTOCOL)], additional_headers=cookie
    ) as ws:
        assert ws.subprotocol == PROTOCOL
        first = ws.recv(timeout=10)  # viser sends the scene as soon as a client connects
        assert isinstance(first, bytes) and len(first) > 1000  # (compressed msgpack)

    # A gizmo drag relayed upstream moves the obstacle, as the editor then sees it.
    def viz() -> dict[str, Any]:
        state: dict[str, Any] = httpx.get(f"{server.url}/api/viz", headers=AUTH).json()
        return state

    # its arrows show
    click_node(_relay(server), "/obstacles/c2/cylinder", lambda: viz()["selected"] == "c2", cookie)
    drag_gizmo(
        _relay(server),
        "/obstacles/c2",
        (33.5, 47.25, 40.0),
        lambda: viz()["revision"] != before,
        cookie,
    )
    state = viz()
    moved = {o["name"]: (o["x"], o["y"]) for o in state["obstacles"]}
    assert moved["c2"] == (33.5, 47.25)


def _listening(pid: int) -> set[tuple[str, int]]:
    """(address, port) of every IPv4 TCP socket process ``pid`` listens on (/proc, Linux)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        target = os.readlink(fd) if fd.is_symlink() else ""
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = set()
    for line in Path(f"/proc/{pid}/net/tcp").read_text().splitlines()[1:]:
        fields = line.split()
        if fields[3] == "0A" and fields[9] in inodes:  # state 0A: LISTEN
            hex_ip, hex_port = fields[1].split(":")
            ip = ".".join(str(int(hex_ip[i : i + 2], 16)) for i in (6, 4, 2, 0))
            found.add((ip, int(hex_port, 16)))
    return found


@pytest.mark.skipif(not Path("/proc/self/net/tcp").is_file(), reason="reads Linux's /proc")
def test_viser_listens_only_on_a_private_loopback_address(server: Server) -> None:
    assert server.proc is not None
    sockets = _listening(server.proc.pid)
    assert ("127.0.0.1", server.port) in sockets  # the API
    viewer = sockets - {("127.0.0.1", server.port)}
    assert len(viewer) == 1
    ((address, _port),) = viewer
    assert address.startswith("127.") and address != "127.0.0.1"


def test_private_loopback_addresses_are_bindable_and_vary() -> None:
    seen = {private_loopback() for _ in range(5)}
    assert all(a.startswith("127.") for a in seen) and len(seen) > 1
