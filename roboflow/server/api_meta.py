"""Routes that hold no state: the operation registry, validation, conversion between
the file format and ``.rf`` text, the scenes, and a health check."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field, StrictBool, model_validator

from roboflow.lang import (
    CALL_OUTCOMES,
    Document,
    ProgramError,
    dump_document,
    load_document,
    parse,
    print_program,
)
from roboflow.lang.problems import Problem
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import Library, check_library

from .api_programs import problems_of
from .deps import LibraryDep, SettingsDep, StoreDep
from .errors import ApiError, ProblemModel, problem_responses

router = APIRouter(prefix="/api", tags=["language"])


class OperationOut(BaseModel):
    name: str
    outcomes: list[str]
    description: str
    params_schema: dict[str, Any]


class RegistryOut(BaseModel):
    operations: list[OperationOut]
    call_outcomes: list[str]
    library: dict[str, list[str]]
    programs: list[str]


class SourceIn(BaseModel):
    """A program as a file document (``program``) or as ``.rf`` text (``rf``)."""

    model_config = ConfigDict(extra="forbid")
    program: dict[str, Any] | None = None
    rf: str | None = Field(None, max_length=1_000_000)
    name: str = Field("", max_length=200)

    @model_validator(mode="after")
    def _one(self) -> SourceIn:
        if (self.program is None) == (self.rf is None):
            raise ValueError("give exactly one of program (a file document) or rf (text)")
        return self


class ValidateIn(SourceIn):
    """What to check a program against, besides the language."""

    library: StrictBool = Field(False, description="also report (E010) the actions, locations "
                          "and head poses the program names that the server's library "
                          "lacks: the check a run on the simulated PR2 makes")
    scene: str | None = Field(None, max_length=200, description="with library: the "
                              "scene's own locations count too, as in a run there")
    library_severity: Literal["error", "warning"] = Field(
        default="error", description="with library: how to report what the library lacks (a "
        "run in the dry world does not need the library: warning)")


class ValidateOut(BaseModel):
    valid: bool
    problems: list[ProblemModel]


class ConvertOut(BaseModel):
    program: dict[str, Any]
    rf: str = Field(description="The .rf text; unconnected outputs show as ? (see complete)")
    complete: bool = Field(description="False when an output is not connected: the text "
                                       "then is for reading, not for parsing back")


class SceneOut(BaseModel):
    name: str
    description: str
    locations: list[str]
    default: bool


def _document(src: SourceIn) -> Document:
    try:
        if src.rf is not None:
            return Document(parse(src.rf), name=src.name)
        return load_document(src.program)
    except ProgramError as exc:
        raise ApiError(422, "the program cannot be read: fix the problems listed", code="E000",
                       problems=[p.to_json() for p in exc.problems]) from None


@router.get("/health", summary="Is the server up")
def health() -> dict[str, str]:
    return {"status": "ok"}


@router.get("/registry", response_model=RegistryOut, summary="Operation types and the palette")
def registry(library: LibraryDep, store: StoreDep) -> RegistryOut:
    return RegistryOut(
        operations=[OperationOut(name=t.name, outcomes=list(t.outcomes),
                                 description=t.description, params_schema=t.params_schema())
                    for t in REGISTRY.values()],
        call_outcomes=list(CALL_OUTCOMES),
        library={"actions": sorted(library.actions), "locations": sorted(library.locations),
                 "head_poses": sorted(library.head_poses)},
        programs=store.names(),
    )


@router.post("/validate", response_model=ValidateOut, summary="Every problem of a program",
             responses=problem_responses(413, 422))
def validate_program(src: ValidateIn, store: StoreDep, library: LibraryDep) -> ValidateOut:
    """Calls to saved programs are linked in; malformed input comes back as E000.
    With ``library``, names the library lacks are E010 problems, so an editor shows
    them before Run instead of the run being refused."""
    if src.rf is not None:
        try:
            data = dump_document(Document(parse(src.rf), name=src.name))
        except ProgramError as exc:
            return ValidateOut(valid=False,
                               problems=[ProblemModel(**p.to_json()) for p in exc.problems])
    else:
        data = src.program or {}
    problems = problems_of(store, data)
    if src.library and not any(p["severity"] == "error" for p in problems):
        problems += [{**p.to_json(), "severity": src.library_severity}
                     for p in _library_problems(data, library, src.scene)]
    return ValidateOut(valid=not any(p["severity"] == "error" for p in problems),
                       problems=[ProblemModel(**p) for p in problems])


def _library_problems(data: dict[str, Any], library: Library,
                      scene: str | None) -> list[Problem]:
    """What a run on the simulated PR2 in ``scene`` would refuse (E010)."""
    where = "of this server"
    if scene:
        from roboflow.worlds.sim.scene import SceneError, load_scene
        from roboflow.worlds.sim.world import add_scene_locations

        try:
            library = add_scene_locations(library, load_scene(scene))
            where = f"of this server (or the scene {scene})"
        except (SceneError, ValueError):
            pass  # an unknown scene is the run's to refuse; the library alone is checked
    return check_library(load_document(data).program, library, where)


@router.post("/convert", response_model=ConvertOut, summary="File document <-> .rf text",
             responses=problem_responses(413, 422))
def convert(src: SourceIn) -> ConvertOut:
    """Either way, both forms come back (layout and metadata exist only in the file)."""
    doc = _document(src)
    try:
        return ConvertOut(program=dump_document(doc), rf=print_program(doc.program),
                          complete=True)
    except ProgramError:
        return ConvertOut(program=dump_document(doc),
                          rf=print_program(doc.program, draft=True), complete=False)


@router.get("/scenes", response_model=list[SceneOut], summary="The simulator's scenes")
def scenes(settings: SettingsDep) -> list[SceneOut]:
    from roboflow.worlds.sim.scene import list_scenes, load_scene

    default = settings.scene
    out = []
    for name in list_scenes():
        s = load_scene(name)
        out.append(SceneOut(name=name, description=s.description, locations=sorted(s.locations),
                            default=name == default))
    return out

