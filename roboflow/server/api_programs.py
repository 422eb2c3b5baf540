"""Routes for saved programs: list, read, save (drafts too), delete, history."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Header, Request, Response
from pydantic import BaseModel, Field

from roboflow.lang import ProgramError, link, load_document, validate
from roboflow.procedures import REGISTRY

from .errors import ApiError
from .store import ProgramStore, Saved, StoreError

router = APIRouter(prefix="/api/programs", tags=["programs"])


class ProblemModel(BaseModel):
    code: str
    severity: str
    graph: str | None
    node: str | None
    message: str


class ProgramOut(BaseModel):
    name: str
    etag: str
    version: int
    program: dict[str, Any] = Field(description="The program file (format_version, graphs, "
                                                "layout, metadata)")
    problems: list[ProblemModel]
    valid: bool


class ProgramSummary(BaseModel):
    name: str
    valid: bool | None
    description: str = ""


class VersionOut(BaseModel):
    version: int
    etag: str
    current: bool


def store_of(request: Request) -> ProgramStore:
    return request.app.state.store  # type: ignore[no-any-return]


def _store_call(fn: Any, *args: Any, **kwargs: Any) -> Any:
    try:
        return fn(*args, **kwargs)
    except StoreError as exc:
        raise ApiError(exc.status, str(exc)) from None


def problems_of(store: ProgramStore, data: dict[str, Any]) -> list[dict[str, Any]]:
    """Every problem of a program document, Calls to saved programs linked in."""
    try:
        doc = load_document(data)
    except ProgramError as exc:
        return [p.to_json() for p in exc.problems]

    def find(name: str) -> Any:
        try:
            return store.find(name)
        except StoreError:
            return None

    program, problems = link(doc, find)
    return [p.to_json() for p in problems + validate(program, REGISTRY)]


def _out(store: ProgramStore, saved: Saved, response: Response) -> ProgramOut:
    data = saved.data
    problems = problems_of(store, data)
    response.headers["ETag"] = saved.etag
    return ProgramOut(name=saved.name, etag=saved.etag, version=saved.version, program=data,
                      problems=problems,  # type: ignore[arg-type]
                      valid=not any(p["severity"] == "error" for p in problems))


@router.get("", response_model=list[ProgramSummary], summary="List saved programs")
def list_programs(request: Request) -> list[ProgramSummary]:
    store = store_of(request)
    out = []
    for name in store.names():
        try:
            data = store.get(name).data
            problems = problems_of(store, data)
            valid: bool | None = not any(p["severity"] == "error" for p in problems)
            description = str(data.get("metadata", {}).get("description", ""))
        except (StoreError, ValueError):
            valid, description = None, "(this file cannot be read)"
        out.append(ProgramSummary(name=name, valid=valid, description=description))
    return out


@router.get("/{name}", response_model=ProgramOut, summary="Read a program",
            responses={404: {"description": "No such program"}})
def get_program(name: str, request: Request, response: Response) -> ProgramOut:
    store = store_of(request)
    return _out(store, _store_call(store.get, name), response)


@router.put("/{name}", response_model=ProgramOut, summary="Save a program (drafts too)",
            responses={412: {"description": "Stale If-Match"},
                       422: {"description": "Malformed program file (E000)"}})
def put_program(
    name: str, body: dict[str, Any], request: Request, response: Response,
    if_match: Annotated[str | None, Header()] = None,
    if_none_match: Annotated[str | None, Header()] = None,
) -> ProgramOut:
    """Saves the program whatever its problems (they come back in the answer), keeping
    the version it replaces. With If-Match, saves only over that version; with
    ``If-None-Match: *``, only if no program has that name yet."""
    store = store_of(request)
    try:
        load_document(body)
    except ProgramError as exc:
        raise ApiError(422, "the body is not a program file: fix the problems listed",
                       code="E000", problems=[p.to_json() for p in exc.problems]) from None
    saved = _store_call(store.put, name, body, if_match, create_only=if_none_match == "*")
    response.status_code = 200 if saved.version > 1 else 201
    return _out(store, saved, response)


@router.delete("/{name}", status_code=204, summary="Delete a program (kept in its history)")
def delete_program(name: str, request: Request,
                   if_match: Annotated[str | None, Header()] = None) -> Response:
    _store_call(store_of(request).delete, name, if_match)
    return Response(status_code=204)


@router.get("/{name}/versions", response_model=list[VersionOut], summary="A program's history")
def list_versions(name: str, request: Request) -> list[VersionOut]:
    return [VersionOut(**v) for v in _store_call(store_of(request).history, name)]


@router.get("/{name}/versions/{version}", response_model=ProgramOut,
            summary="Read an earlier version")
def get_version(name: str, version: int, request: Request, response: Response) -> ProgramOut:
    store = store_of(request)
    return _out(store, _store_call(store.version, name, version), response)


@router.post("/{name}/versions/{version}/restore", response_model=ProgramOut,
             summary="Make an earlier version current (as a new version)")
def restore_version(name: str, version: int, request: Request, response: Response,
                    if_match: Annotated[str | None, Header()] = None) -> ProgramOut:
    store = store_of(request)
    return _out(store, _store_call(store.restore, name, version, if_match), response)


@router.get("/{name}/rf", summary="The program in .rf text syntax",
            response_class=Response, responses={200: {"content": {"text/plain": {}}}})
def get_rf(name: str, request: Request) -> Response:
    from roboflow.lang import print_program

    store = store_of(request)
    try:
        doc = load_document(_store_call(store.get, name).data)
    except ProgramError as exc:
        raise ApiError(422, "the saved file is malformed", code="E000",
                       problems=[p.to_json() for p in exc.problems]) from None
    try:
        text = print_program(doc.program)
    except ProgramError as exc:
        raise ApiError(422, "this draft has outputs that are not connected, which .rf text "
                            "cannot show: connect them first", code="E007",
                       problems=[p.to_json() for p in exc.problems]) from None
    return Response(text, media_type="text/plain; charset=utf-8")
