"""The FastAPI application: routers per resource, problem documents for errors, a
body-size limit, the token check, and the built editor at ``/``.

The server adapts HTTP to the language, the debugger and the worlds; it holds no
program logic of its own.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
from collections.abc import AsyncIterator
from typing import Any

from fastapi import FastAPI, WebSocket
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from . import api_library, api_meta, api_programs, api_sessions, errors
from .errors import problem_response
from .sessions import SessionManager
from .settings import Settings
from .store import ProgramStore

NO_EDITOR = """<!doctype html><meta charset="utf-8"><title>RoboFlow</title>
<body style="font-family: sans-serif; margin: 3em">
<h1>RoboFlow server</h1>
<p>The editor is not built. Run <code>make demo</code>, which builds it and starts
this server.</p>
<p>The API is described at <a href="/docs">/docs</a> and
<a href="/openapi.json">/openapi.json</a>.</p>
"""


class Guard:
    """ASGI middleware: the token on every HTTP and WebSocket request (when set), and
    the size limit on request bodies (413)."""

    def __init__(self, app: ASGIApp, settings: Settings) -> None:
        self.app = app
        self.token = settings.token
        self.max_body = settings.max_body

    def _authorized(self, scope: Scope) -> bool:
        if not self.token:
            return True
        headers = dict(scope.get("headers") or [])
        auth = headers.get(b"authorization", b"").decode("latin-1")
        given = auth[7:] if auth.lower().startswith("bearer ") else ""
        if not given:
            from urllib.parse import parse_qs

            given = parse_qs(scope.get("query_string", b"").decode()).get("token", [""])[0]
        return hmac.compare_digest(given, self.token)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        if not self._authorized(scope):
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 4401,
                            "reason": "a valid token is required"})
                return
            response = problem_response(
                401, "this server needs its token: send 'Authorization: Bearer TOKEN' "
                     "(the value of ROBOFLOW_TOKEN)", headers={"WWW-Authenticate": "Bearer"})
            await response(scope, receive, send)
            return
        if scope["type"] == "http":
            headers = dict(scope.get("headers") or [])
            length = headers.get(b"content-length")
            if length is not None and length.isdigit() and int(length) > self.max_body:
                await self._too_large(scope, receive, send)
                return
            receive = self._counting(receive)
            try:
                await self.app(scope, receive, send)
            except _TooLarge:
                await self._too_large(scope, receive, send)
            return
        await self.app(scope, receive, send)

    def _counting(self, receive: Receive) -> Receive:
        seen = 0

        async def wrapped() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_body:
                    raise _TooLarge
            return message

        return wrapped

    async def _too_large(self, scope: Scope, receive: Receive, send: Send) -> None:
        response = problem_response(413, f"the request body is larger than "
                                         f"{self.max_body} bytes, the most this server takes")
        await response(scope, receive, send)


class _TooLarge(Exception):
    pass


def create_app(settings: Settings) -> FastAPI:
    """The RoboFlow API (and editor) over the given settings."""
    manager = SessionManager(max_sessions=settings.max_sessions,
                             idle_timeout=settings.idle_timeout, wait=settings.wait)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        async def reap() -> None:
            while True:
                await asyncio.sleep(30)
                await asyncio.to_thread(manager.expire)

        task = asyncio.create_task(reap())
        try:
            yield
        finally:
            task.cancel()
            await asyncio.to_thread(manager.close_all)

    app = FastAPI(
        title="RoboFlow", version="0.1.0", lifespan=lifespan,
        description="Programs, the procedure library, validation, and step-by-step "
                    "debugging sessions in the dry world or on the simulated PR2.",
    )
    app.state.settings = settings
    app.state.store = ProgramStore(settings.programs)
    app.state.sessions = manager
    errors.install(app)
    for r in (api_programs.router, api_library.router, api_meta.router, api_sessions.router):
        app.include_router(r)

    @app.websocket("/api/sessions/{sid}/events")
    async def session_events(websocket: WebSocket, sid: str) -> None:
        await api_sessions.events(websocket, sid)

    editor = settings.editor
    if editor is not None and (editor / "index.html").is_file():
        app.mount("/", StaticFiles(directory=editor, html=True), name="editor")
    else:
        @app.get("/", response_class=HTMLResponse, include_in_schema=False)
        def no_editor() -> Any:
            return NO_EDITOR

    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=list(settings.cors_origins),
                           allow_methods=["*"], allow_headers=["*"], expose_headers=["ETag"])
    app.add_middleware(Guard, settings=settings)
    return app
