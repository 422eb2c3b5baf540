"""The server's ASGI middlewares, one concern each, outermost first:

- :class:`HostCheck`: the Host header must name this server, and a request that
  changes something must not come from a foreign web page (DNS rebinding and
  cross-site requests to a loopback server);
- :class:`TokenAuth`: the token on every HTTP and WebSocket request, when set;
- :class:`BodyLimit`: request bodies are read whole, up to the size limit (413
  past it, chunked or not), and a JSON body must be plain JSON (finite numbers,
  nested at most MAX_NESTING deep: 422 otherwise) before any route sees it;
- :class:`CatchAll`: an unexpected error becomes a 500 problem document instead
  of a dropped connection.
"""

from __future__ import annotations

import hmac
import json
import logging
from collections.abc import Iterable
from typing import Any
from urllib.parse import parse_qs, urlsplit

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from roboflow.lang.values import MAX_NESTING, json_problem

from .errors import problem_response, unexpected_response

log = logging.getLogger("roboflow.server")
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def _headers(scope: Scope) -> dict[bytes, bytes]:
    return dict(scope.get("headers") or [])


async def refuse(scope: Scope, receive: Receive, send: Send, status: int, why: str,
                 headers: dict[str, str] | None = None) -> None:
    """Answer with a problem document, or close a WebSocket handshake with code
    4000 + status (WebSockets have no HTTP status to give)."""
    if scope["type"] == "websocket":
        await send({"type": "websocket.close", "code": 4000 + status, "reason": why[:120]})
    else:
        await problem_response(status, why, headers=headers)(scope, receive, send)


def host_of(value: str) -> str:
    """The host part of a Host header or an origin's netloc, lower case, without the
    port ('[::1]:8000' -> '::1')."""
    value = value.strip().lower()
    if value.startswith("["):
        return value[1:value.find("]")] if "]" in value else value
    return value.rsplit(":", 1)[0] if value.count(":") == 1 else value


class HostCheck:
    """Refuse requests whose Host is not one of ``allowed_hosts`` (None: any), and
    state-changing requests (and WebSocket handshakes) whose Origin is neither
    this server nor one of ``origins``."""

    def __init__(self, app: ASGIApp, allowed_hosts: Iterable[str] | None,
                 origins: Iterable[str] = ()) -> None:
        self.app = app
        self.hosts = None if allowed_hosts is None else {h.lower() for h in allowed_hosts}
        self.origins = {o.rstrip("/").lower() for o in origins}

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = _headers(scope)
        host = headers.get(b"host", b"").decode("latin-1")
        if self.hosts is not None and host and host_of(host) not in self.hosts:
            await refuse(scope, receive, send, 421,
                         f"this server does not answer to the host '{host[:80]}': use one "
                         f"of {', '.join(sorted(self.hosts))} (or start it with --allow-host)")
            return
        origin = headers.get(b"origin", b"").decode("latin-1").rstrip("/").lower()
        changes = scope["type"] == "websocket" or scope["method"] not in SAFE_METHODS
        if origin and changes and not self._own(origin, host):
            await refuse(scope, receive, send, 403,
                         f"requests from the web page at {origin[:80]} may not change "
                         f"anything here: open the editor from this server, or allow that "
                         f"origin with --cors")
            return
        await self.app(scope, receive, send)

    def _own(self, origin: str, host: str) -> bool:
        return origin in self.origins or urlsplit(origin).netloc == host.strip().lower()


class TokenAuth:
    """The token on every HTTP and WebSocket request (``Authorization: Bearer`` or,
    for WebSockets, ``?token=``)."""

    def __init__(self, app: ASGIApp, token: str | None) -> None:
        self.app = app
        self.token = token.encode("utf-8") if token else None

    def _authorized(self, scope: Scope) -> bool:
        if self.token is None:
            return True
        auth = _headers(scope).get(b"authorization", b"")
        given = auth[7:] if auth[:7].lower() == b"bearer " else b""
        if not given:
            query = scope.get("query_string", b"").decode("latin-1")
            given = parse_qs(query).get("token", [""])[0].encode("utf-8", "surrogateescape")
        return hmac.compare_digest(given, self.token)  # bytes: any header is comparable

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket") or self._authorized(scope):
            await self.app(scope, receive, send)
            return
        await refuse(scope, receive, send, 401,
                     "this server needs its token: send 'Authorization: Bearer TOKEN' (on a "
                     "WebSocket, ?token=TOKEN), the value of ROBOFLOW_TOKEN",
                     headers={"WWW-Authenticate": "Bearer"})


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON: give a number")


class BodyLimit:
    """Read each HTTP request body whole, refuse it past ``max_body`` bytes (413),
    check a JSON body is plain JSON (422), then hand it on."""

    def __init__(self, app: ASGIApp, max_body: int) -> None:
        self.app = app
        self.max_body = max_body

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = _headers(scope)
        length = headers.get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_body:
            await self._too_large(scope, receive, send)
            return
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                break  # the client left
            chunks.append(message.get("body", b""))
            size += len(chunks[-1])
            if size > self.max_body:
                await self._too_large(scope, receive, send)
                return
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        if body and b"json" in headers.get(b"content-type", b"").lower():
            unfit = _json_problem(body)
            if unfit is not None:
                await problem_response(422, f"the request body is not plain JSON: {unfit}")(
                    scope, receive, send)
                return
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _too_large(self, scope: Scope, receive: Receive, send: Send) -> None:
        response = problem_response(413, f"the request body is larger than {self.max_body} "
                                         f"bytes, the most this server takes",
                                    headers={"Connection": "close"})
        await response(scope, receive, send)


def _json_problem(body: bytes) -> str | None:
    """Why a JSON body is not plain JSON (None: it is, or it is not JSON at all,
    which the route's own parsing reports)."""
    try:
        value = json.loads(body, parse_constant=_no_constant)
    except RecursionError:
        return f"nested more than {MAX_NESTING} levels deep; flatten it"
    except ValueError as exc:
        if "is not JSON" in str(exc):
            return str(exc)
        return None
    return json_problem(value, "body")


class CatchAll:
    """An unexpected exception becomes a 500 problem document (logged), so the client
    gets an answer and the connection a proper end."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def watch(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, watch)
        except Exception as exc:
            if started:
                raise
            log.exception("unexpected error on %s %s", scope.get("method"), scope.get("path"))
            await unexpected_response(exc)(scope, receive, send)
