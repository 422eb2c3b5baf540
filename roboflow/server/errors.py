"""Errors as ``application/problem+json`` (RFC 9457), with validation codes.

Every error the API answers is a problem document: ``type``, ``title``,
``status``, ``detail`` (what to do), and where they apply the program's
``problems`` (spec section 5 codes). No request ever gets a bare 500 page.
"""

from __future__ import annotations

import logging
import re
from typing import Any, Literal

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

from roboflow.names import NAME_PATTERN, NAME_RULE

PROBLEM = "application/problem+json"
log = logging.getLogger("roboflow.server")

TITLES = {
    400: "Bad request", 401: "Unauthorized", 403: "Forbidden", 404: "Not found",
    405: "Method not allowed", 421: "Misdirected request",
    409: "Conflict", 412: "Precondition failed", 413: "Content too large",
    415: "Unsupported media type", 422: "Unprocessable content", 428: "Precondition required",
    429: "Too many requests", 500: "Internal server error", 503: "Service unavailable",
    504: "Gateway timeout",
}


class ProblemModel(BaseModel):
    """A spec section 5 problem of a program, as error documents carry them."""

    code: str
    severity: Literal["error", "warning"]
    graph: str | None
    node: str | None
    message: str


class ProblemDocument(BaseModel):
    """An error answer (RFC 9457): what went wrong and what to do."""

    type: str = "about:blank"
    title: str
    status: int = Field(ge=400, le=599)
    detail: str = Field(description="What went wrong and what to do about it")
    code: str | None = Field(None, description="A validation code (E000...) when one applies")
    problems: list[dict[str, Any]] | None = Field(
        None, description="The program's problems, when the error is about a program")


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """The OpenAPI ``responses`` of a route's errors, each a problem document (the
    app's OpenAPI document puts them under application/problem+json)."""
    return {status: {"model": ProblemDocument, "description": TITLES.get(status, "Error")}
            for status in statuses}


class ApiError(Exception):
    """An error answered as a problem document."""

    def __init__(self, status: int, detail: str, *, code: str | None = None,
                 problems: list[dict[str, Any]] | None = None,
                 headers: dict[str, str] | None = None) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.code = code
        self.problems = problems
        self.headers = headers


def problem_response(status: int, detail: str, *, code: str | None = None,
                     problems: list[dict[str, Any]] | None = None,
                     headers: dict[str, str] | None = None) -> JSONResponse:
    body: dict[str, Any] = {
        "type": "about:blank", "title": TITLES.get(status, "Error"), "status": status,
        "detail": detail,
    }
    if code is not None:
        body["code"] = code
    if problems is not None:
        body["problems"] = problems
    return JSONResponse(body, status_code=status, media_type=PROBLEM, headers=headers)


def install(app: FastAPI) -> None:
    """Route every error through :func:`problem_response`."""

    @app.exception_handler(ApiError)
    async def _api(request: Request, exc: ApiError) -> JSONResponse:
        return problem_response(exc.status, exc.detail, code=exc.code, problems=exc.problems,
                                headers=exc.headers)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
        if exc.status_code == 404 and detail == "Not Found":
            detail = f"there is nothing at {request.url.path}: see /docs for the API"
        headers = getattr(exc, "headers", None)
        status = exc.status_code
        if status == 404 and request.url.path.startswith("/api/") and allowed_methods(request):
            status = 405  # an API path that exists, asked with another method (the
            # editor's files, mounted at /, would answer 404 for it otherwise)
        if status == 405:
            allowed = allowed_methods(request)
            detail = (f"{request.method} is not allowed on {request.url.path}: use "
                      f"{', '.join(allowed)}")
            headers = {**(headers or {}), "Allow": ", ".join(allowed)}
        return problem_response(status, detail, headers=headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        parts = []
        for err in exc.errors()[:10]:
            loc = ".".join(str(x) for x in err.get("loc", ()) if x != "body")
            msg = err.get("msg")
            if err.get("type") == "string_pattern_mismatch" and \
                    (err.get("ctx") or {}).get("pattern") == NAME_PATTERN:
                msg = f"not a valid name: use {NAME_RULE}"
            elif err.get("type") == "extra_forbidden":
                msg = "unknown field: leave it out (see /docs for the fields this takes)"
            parts.append(f"{loc or 'body'}: {msg}")
        return problem_response(422, "the request does not fit: " + "; ".join(parts))

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error on %s %s", request.method, request.url.path)
        return unexpected_response(exc)


def unexpected_response(exc: BaseException) -> JSONResponse:
    """The answer to a bug: a 500 problem that names the exception, and closes the
    connection (the server may be in a bad state for it)."""
    return problem_response(500, f"the server failed unexpectedly ({type(exc).__name__}): "
                                 f"please report this, with what you did",
                            headers={"Connection": "close"})


def allowed_methods(request: Request) -> list[str]:
    """Every method the API takes on the request's path (the Allow header of a 405;
    several routes may share a path), from the app's OpenAPI document."""
    patterns = getattr(request.app.state, "method_patterns", None)
    if patterns is None:
        patterns = [(re.compile("^" + re.sub(r"\\\{[^}]+\\\}", "[^/]+", re.escape(path)) + "$"),
                     {m.upper() for m in item})
                    for path, item in request.app.openapi().get("paths", {}).items()]
        request.app.state.method_patterns = patterns
    methods: set[str] = set()
    for pattern, verbs in patterns:
        if pattern.match(request.url.path):
            methods |= verbs
    return sorted(methods)
