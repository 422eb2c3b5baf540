"""Routes for saved programs: list, read, save (drafts too), delete, history."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Header, Path, Response
from pydantic import BaseModel, Field

from roboflow.lang import ProgramError, check_document, load_document
from roboflow.names import NAME_PATTERN
from roboflow.procedures import REGISTRY

from .deps import StoreDep
from .errors import ApiError, ProblemModel, problem_responses
from .store import ProgramStore, Saved, StoreError

router = APIRouter(prefix="/api/programs", tags=["programs"])


class ProgramOut(BaseModel):
    name: str
    etag: str
    version: int
    program: dict[str, Any] = Field(description="The program file (format_version, graphs, "
                                                "layout, metadata)")
    problems: list[ProblemModel]
    valid: bool
    scenes: list[str] = Field(default=[], description=(
        "the simulator's scenes this program is evaluated in (its scenarios file, "
        "scenarios/NAME.json beside the programs), its first scenario's first: the "
        "editor runs it there unless told otherwise; none without such a file"))


class ProgramSummary(BaseModel):
    name: str
    valid: bool | None
    description: str = ""


class VersionOut(BaseModel):
    version: int
    etag: str
    current: bool


ProgramName = Annotated[str, Path(pattern=NAME_PATTERN, description="A program's name")]


def store_call(fn: Any, *args: Any, **kwargs: Any) -> Any:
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
    return [p.to_json() for p in check_document(doc, store.find, REGISTRY).problems]


def scenes_of(store: ProgramStore, name: str) -> list[str]:
    """The shipped scenes a program's scenarios run in, in their order, once each. A
    scenarios file that cannot be read, or a scene that is a file of its own, gives
    none: the scene is only a default for the editor's choice."""
    from roboflow.evaluation.scenarios import ScenarioError, load_scenarios
    from roboflow.worlds.sim.scene import list_scenes

    path = store.dir / "scenarios" / f"{name}.json"
    if not path.is_file():
        return []
    try:
        named = [s.scene for s in load_scenarios(path)]
    except (ScenarioError, OSError):
        return []
    shipped = set(list_scenes())
    return list(dict.fromkeys(s for s in named if s in shipped))


def _out(store: ProgramStore, saved: Saved, response: Response) -> ProgramOut:
    data = saved.data
    problems = problems_of(store, data)
    response.headers["ETag"] = saved.etag
    return ProgramOut(name=saved.name, etag=saved.etag, version=saved.version, program=data,
                      problems=[ProblemModel(**p) for p in problems],
                      valid=not any(p["severity"] == "error" for p in problems),
                      scenes=scenes_of(store, saved.name))


@router.get("", response_model=list[ProgramSummary], summary="List saved programs")
def list_programs(store: StoreDep) -> list[ProgramSummary]:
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
            responses=problem_responses(404))
def get_program(name: ProgramName, store: StoreDep, response: Response) -> ProgramOut:
    return _out(store, store_call(store.get, name), response)


@router.put("/{name}", response_model=ProgramOut, summary="Save a program (drafts too)",
            responses={201: {"model": ProgramOut, "description": "Saved as a new program"},
                       **problem_responses(409, 412, 413, 422)})
def put_program(
    name: ProgramName, body: dict[str, Any], store: StoreDep, response: Response,
    if_match: Annotated[str | None, Header()] = None,
    if_none_match: Annotated[str | None, Header()] = None,
) -> ProgramOut:
    """Saves the program whatever its problems (they come back in the answer), keeping
    the version it replaces. With If-Match, saves only over that version; with
    ``If-None-Match: *``, only if no program has that name yet. A save that changes
    nothing makes no new version."""
    try:
        load_document(body)
    except ProgramError as exc:
        raise ApiError(422, "the body is not a program file: fix the problems listed",
                       code="E000", problems=[p.to_json() for p in exc.problems]) from None
    saved = store_call(store.put, name, body, if_match, create_only=if_none_match == "*")
    response.status_code = 200 if saved.version > 1 else 201
    return _out(store, saved, response)


@router.delete("/{name}", status_code=204, summary="Delete a program (kept in its history)",
               responses=problem_responses(404, 412))
def delete_program(name: ProgramName, store: StoreDep,
                   if_match: Annotated[str | None, Header()] = None) -> Response:
    store_call(store.delete, name, if_match)
    return Response(status_code=204)


@router.get("/{name}/rf", summary="The program in .rf text syntax",
            response_class=Response,
            responses={200: {"content": {"text/plain": {"schema": {"type": "string"}}}},
                       **problem_responses(404, 422)})
def get_rf(name: ProgramName, store: StoreDep) -> Response:
    from roboflow.lang import print_program

    try:
        doc = load_document(store_call(store.get, name).data)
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


history = APIRouter(prefix="/api/history", tags=["history"])
"""A program's history is a resource of its own: deleting a program keeps it, so a
deleted program can still be read and restored."""


@history.get("/{name}", response_model=list[VersionOut], summary="A program's versions",
             responses=problem_responses(404))
def list_versions(name: ProgramName, store: StoreDep) -> list[VersionOut]:
    """Every version, oldest first, the current one last (none once deleted)."""
    return [VersionOut(**v) for v in store_call(store.history, name)]


@history.get("/{name}/{version}", response_model=ProgramOut, summary="Read one version",
             responses=problem_responses(404))
def get_version(name: ProgramName, version: Annotated[int, Path(ge=1)], store: StoreDep,
                response: Response) -> ProgramOut:
    return _out(store, store_call(store.version, name, version), response)


@history.post("/{name}/{version}/restore", response_model=ProgramOut,
              summary="Make a version current again (as a new version; undeletes)",
              responses=problem_responses(404, 412))
def restore_version(name: ProgramName, version: Annotated[int, Path(ge=1)], store: StoreDep,
                    response: Response,
                    if_match: Annotated[str | None, Header()] = None) -> ProgramOut:
    return _out(store, store_call(store.restore, name, version, if_match), response)
