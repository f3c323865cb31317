"""The checks every request passes before a route sees it, in one ASGI middleware:

1. **Host**: the ``Host`` header must name this server (loopback names, the bound host and
   ``Settings.allowed_hosts``), so that a page on another name cannot reach the loopback
   server through DNS rebinding. Binding all interfaces without ``allowed_hosts`` accepts any
   name (the token is then required anyway).
2. **One auth rule**: with a token set, every ``/api`` route except ``health``, ``version`` and
   ``session`` needs it, reads included: ``Authorization: Bearer <token>`` (the scheme in any
   case, as HTTP says) or the ``gpso_session`` cookie that ``POST /api/session`` sets for the web
   client (``SameSite=Strict``, ``HttpOnly``: EventSource and links carry it, other sites
   cannot). Compared in constant time.
3. **No cross-site forms**: a mutating request must be JSON (``Content-Type:
   application/json``) or carry the ``X-GPSO-Client`` header. A page on another origin can send
   neither without a CORS preflight, which this server does not grant unless configured.
4. **Bounded bodies**: the size limit is counted as the body streams (chunked bodies too), not
   read from ``Content-Length`` alone.
5. **Websockets** (the 3-D view's relay, ``gpso.api.viz_relay``) pass the Host check and the
   auth rule too, and a browser's upgrade must come from this server's own origin (its
   ``Origin`` header names the same host as ``Host``, or one of ``Settings.cors_origins``):
   browsers let any page open a websocket anywhere, with the cookies of the target. A refused
   upgrade gets the same JSON error as an HTTP request (403 where the server cannot send one).
"""

from __future__ import annotations

import hmac
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from starlette.datastructures import Headers
from starlette.exceptions import HTTPException
from starlette.requests import cookie_parser
from starlette.websockets import WebSocket

from gpso.api.errors import problems_response
from gpso.api.schemas import ErrorBody
from gpso.core.settings import Settings

__all__ = [
    "CLIENT_HEADER",
    "GUARD_RESPONSES",
    "OPEN_ROUTES",
    "SESSION_COOKIE",
    "BodyTooLarge",
    "Guard",
]

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]

#: Routes open without the token: liveness, the version, and the one that takes the token.
OPEN_ROUTES = frozenset({"/api/health", "/api/version", "/api/session"})
SESSION_COOKIE = "gpso_session"
CLIENT_HEADER = "x-gpso-client"
_MUTATING = frozenset({"POST", "PUT", "PATCH", "DELETE"})
_LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "::1"})
_ANY_INTERFACE = frozenset({"0.0.0.0", "::", ""})


#: What the guard may answer instead of a route, documented on every route of the OpenAPI.
GUARD_RESPONSES: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorBody, "description": "Untrusted Host header."},
    401: {"model": ErrorBody, "description": "The token is missing or wrong."},
    403: {
        "model": ErrorBody,
        "description": "A mutating request neither JSON nor marked "
        "X-GPSO-Client (a cross-site form), or a websocket from another origin.",
    },
    413: {"model": ErrorBody, "description": "The request body exceeds the size limit."},
}


class BodyTooLarge(HTTPException):
    """Raised from the counted body stream; an HTTPException so that FastAPI's body parsing lets
    it through as the 413 it is."""

    def __init__(self, limit_mb: float) -> None:
        super().__init__(413, f"request body exceeds {limit_mb:g} MB")


def token_matches(given: str, token: str) -> bool:
    return hmac.compare_digest(given.encode(), token.encode())


def _host_name(host: str) -> str:
    """The name part of a Host header (``[::1]:8000`` → ``::1``, ``a:80`` → ``a``)."""
    if host.startswith("["):
        return host[1:].partition("]")[0]
    return host.rpartition(":")[0] if host.count(":") == 1 else host


class Guard:
    """The ASGI middleware applying the four checks (module docstring) to HTTP requests."""

    def __init__(
        self, app: Callable[[Scope, Receive, Send], Awaitable[None]], settings: Settings
    ) -> None:
        self.app, self.settings = app, settings
        self.limit = int(settings.max_request_mb * 1024 * 1024)
        names = set(_LOOPBACK_NAMES) | {settings.host} | set(settings.allowed_hosts)
        self.any_host = settings.host in _ANY_INTERFACE and not settings.allowed_hosts
        self.hosts = {n.lower() for n in names}
        self.origins = {o.rstrip("/").lower() for o in settings.cors_origins}

    def foreign_origin(self, headers: Headers) -> bool:
        """A websocket upgrade sent by a page of another origin (no Origin: not a browser)."""
        origin = headers.get("origin", "").rstrip("/").lower()
        if not origin or origin in self.origins:
            return False
        return origin.partition("://")[2] != headers.get("host", "").lower()

    def refusal(self, scope: Scope) -> tuple[int, str, dict[str, str]] | None:
        headers = Headers(scope=scope)
        if not self.any_host and _host_name(headers.get("host", "")).lower() not in self.hosts:
            return (
                400,
                "untrusted Host header: this server answers to "
                + ", ".join(sorted(self.hosts))
                + " (GPSO_ALLOWED_HOSTS adds names)",
                {},
            )
        socket = scope["type"] == "websocket"
        if socket and self.foreign_origin(headers):
            return 403, f"websocket from another origin ({headers['origin']}) refused", {}
        path: str = scope["path"]
        method = "GET" if socket else scope["method"]
        if not path.startswith("/api/") or path in OPEN_ROUTES or method == "OPTIONS":
            return None
        token = self.settings.api_token
        if token:
            scheme, _, given = headers.get("authorization", "").partition(" ")
            cookie = cookie_parser(headers.get("cookie", "")).get(SESSION_COOKIE, "")
            by_header = scheme.lower() == "bearer" and token_matches(given.strip(), token)
            if not by_header and not (cookie and token_matches(cookie, token)):
                return (
                    401,
                    "this server requires 'Authorization: Bearer <token>'",
                    {"WWW-Authenticate": "Bearer"},
                )
        if method in _MUTATING:
            kind = headers.get("content-type", "").split(";")[0].strip().lower()
            if kind != "application/json" and CLIENT_HEADER not in headers:
                return (
                    403,
                    (
                        "a mutating request must be JSON (Content-Type: application/json)"
                        " or carry the X-GPSO-Client header"
                    ),
                    {},
                )
        length = headers.get("content-length", "")
        if length.isdigit() and int(length) > self.limit:
            return (
                413,
                f"request body of {int(length)} bytes exceeds {self.settings.max_request_mb:g} MB",
                {},
            )
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "websocket":
            await self._websocket(scope, receive, send)
            return
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if refused := self.refusal(scope):
            status, message, headers = refused
            await problems_response(status, message, [], headers)(scope, receive, send)
            return
        seen = 0

        async def counted() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise BodyTooLarge(self.settings.max_request_mb)
            return message

        started = False

        async def tracked(message: Message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, counted, tracked)
        except BodyTooLarge as e:  # raised outside a route's body parsing (e.g. multipart)
            if started:
                raise
            await problems_response(413, str(e.detail), [])(scope, receive, send)

    async def _websocket(self, scope: Scope, receive: Receive, send: Send) -> None:
        if not (refused := self.refusal(scope)):
            await self.app(scope, receive, send)
            return
        status, message, headers = refused
        socket = WebSocket(scope, receive, send)
        if "websocket.http.response" in scope.get("extensions", {}):
            await socket.send_denial_response(problems_response(status, message, [], headers))
        else:  # the server turns a close before the handshake into a bare 403
            await socket.close(1008, message[:120])
