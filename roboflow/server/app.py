"""The FastAPI application: routers per resource, problem documents for errors, a
body-size limit, the token check, and the built editor at ``/``.

The server adapts HTTP to the language, the debugger and the worlds; it holds no
program logic of its own.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from typing import Any

from fastapi import FastAPI, WebSocket
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from . import (
    api_library,
    api_meta,
    api_outcomes,
    api_programs,
    api_sessions,
    api_teach,
    api_verify,
    api_view,
    errors,
)
from .errors import ProblemDocument
from .middleware import BodyLimit, CatchAll, HostCheck, TokenAuth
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


def create_app(settings: Settings) -> FastAPI:
    """The RoboFlow API (and editor) over the given settings."""
    manager = SessionManager(max_sessions=settings.max_sessions,
                             idle_timeout=settings.idle_timeout, wait=settings.wait,
                             query_timeout=settings.query_timeout)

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
                    "debugging sessions in the dry world or on the simulated PR2. Every "
                    "error is a problem document (application/problem+json); a method "
                    "a path does not take answers 405 with an Allow header "
                    "(components/responses/MethodNotAllowed).",
    )
    app.state.settings = settings
    app.state.store = ProgramStore(settings.programs)
    app.state.sessions = manager
    errors.install(app)
    for r in (api_programs.router, api_programs.history, api_outcomes.router,
              api_library.router, api_meta.router, api_sessions.router, api_teach.router,
              api_verify.router, api_view.router):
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

    # added innermost first: a request meets HostCheck, CORS, TokenAuth, BodyLimit,
    # CatchAll, then the routes
    app.add_middleware(CatchAll)
    app.add_middleware(BodyLimit, max_body=settings.max_body)
    app.add_middleware(TokenAuth, token=settings.token)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=list(settings.cors_origins),
                           allow_methods=["*"], allow_headers=["*"], expose_headers=["ETag"])
    app.add_middleware(HostCheck, allowed_hosts=settings.allowed_hosts,
                       origins=settings.cors_origins)
    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]
    return app


COMMON_ERRORS = {400: "Bad request", 401: "The token is missing or wrong",
                 403: "A foreign web page may not change anything",
                 421: "The Host header does not name this server",
                 422: "The request does not fit"}


def _openapi(app: FastAPI) -> dict[str, Any]:
    """The OpenAPI document as the server behaves: every error answer is a problem
    document (application/problem+json), on every route."""
    if app.openapi_schema is not None:
        return app.openapi_schema
    from fastapi.openapi.utils import get_openapi

    doc = get_openapi(title=app.title, version=app.version, description=app.description,
                      routes=app.routes)
    schemas = doc.setdefault("components", {}).setdefault("schemas", {})
    schemas["ProblemDocument"] = ProblemDocument.model_json_schema(
        ref_template="#/components/schemas/{model}")
    for name in ("HTTPValidationError", "ValidationError"):
        schemas.pop(name, None)
    doc["components"]["responses"] = {"MethodNotAllowed": {
        "description": "A method this path does not take (any path of the API)",
        "headers": {"Allow": {"description": "The methods the path takes",
                              "schema": {"type": "string", "example": "GET, PUT"}}},
        "content": {"application/problem+json": {
            "schema": {"$ref": "#/components/schemas/ProblemDocument"}}}}}
    problem = {"application/problem+json": {
        "schema": {"$ref": "#/components/schemas/ProblemDocument"}}}
    for path in doc.get("paths", {}).values():
        for operation in path.values():
            responses = operation.setdefault("responses", {})
            for status, description in COMMON_ERRORS.items():
                responses.setdefault(str(status), {"description": description})
            if "requestBody" in operation:
                responses.setdefault("413", {"description": "The body is too large"})
            responses.setdefault("500", {"description": "A bug: please report it"})
            for status, response in responses.items():
                if status[0] in "45":
                    response["content"] = problem
                    if status == "422" and response.get("description") == \
                            "Validation Error":
                        response["description"] = COMMON_ERRORS[422]
    _add_links(doc)
    app.openapi_schema = doc
    return doc


def _add_links(doc: dict[str, Any]) -> None:
    """OpenAPI links from the operations that make a resource to those that use it
    (a session's id, a saved program's name), so clients and stateful testers can
    follow them."""
    operations = {(path, method): op for path, item in doc.get("paths", {}).items()
                  for method, op in item.items()}

    def link(source: tuple[str, str], status: str, param: str, value: str,
             prefixes: tuple[str, ...]) -> None:
        response = operations[source]["responses"].get(status)
        if response is None:
            return
        links = response.setdefault("links", {})
        for (path, _method), op in sorted(operations.items()):
            if f"{{{param}}}" in path and path.startswith(prefixes) and op is not \
                    operations[source]:
                links[op["operationId"]] = {"operationId": op["operationId"],
                                            "parameters": {param: value}}

    link(("/api/sessions", "post"), "201", "sid", "$response.body#/id", ("/api/sessions/",))
    for status in ("200", "201"):
        link(("/api/programs/{name}", "put"), status, "name", "$request.path.name",
             ("/api/programs/", "/api/history/"))
    entry = operations[("/api/library/{kind}/{name}", "put")]["responses"]["200"]
    entry["links"] = {"get_entry": {
        "operationId": operations[("/api/library/{kind}/{name}", "get")]["operationId"],
        "parameters": {"kind": "$request.path.kind", "name": "$request.path.name"}}}
