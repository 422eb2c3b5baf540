"""Routes for the procedure library: actions, locations and head poses."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Path
from pydantic import ValidationError

from roboflow.jsonfile import first_error
from roboflow.names import NAME_PATTERN
from roboflow.procedures.library import KINDS

from .deps import LibraryDep, SettingsDep
from .errors import ApiError, problem_responses

router = APIRouter(prefix="/api/library", tags=["library"])

Kind = Literal["actions", "locations", "head_poses"]
EntryName = Annotated[str, Path(pattern=NAME_PATTERN, description="A library entry's name")]


@router.get("", summary="Every library entry, by kind and name")
def get_library(lib: LibraryDep) -> dict[str, dict[str, Any]]:
    return {kind: {n: e.model_dump(mode="json") for n, e in getattr(lib, kind).items()}
            for kind in KINDS}


@router.get("/{kind}", summary="The entries of one kind")
def get_kind(kind: Kind, lib: LibraryDep) -> dict[str, Any]:
    return {n: e.model_dump(mode="json") for n, e in getattr(lib, kind).items()}


@router.get("/{kind}/{name}", summary="One library entry", responses=problem_responses(404))
def get_entry(kind: Kind, name: EntryName, lib: LibraryDep) -> dict[str, Any]:
    entry = getattr(lib, kind).get(name)
    if entry is None:
        raise ApiError(404, f"the library has no {kind[:-1].replace('_', ' ')} '{name}'")
    return dict(entry.model_dump(mode="json"))


@router.put("/{kind}/{name}", summary="Save a library entry (the previous one is kept)",
            responses=problem_responses(422))
def put_entry(kind: Kind, name: EntryName, body: dict[str, Any], lib: LibraryDep,
              settings: SettingsDep) -> dict[str, Any]:
    try:
        entry = KINDS[kind].model_validate({**body, "name": name})
    except ValidationError as exc:
        raise ApiError(422, f"not a valid {kind[:-1].replace('_', ' ')}: "
                            f"{first_error(exc)}") from None
    lib.save(settings.library_dir, entry)
    return dict(entry.model_dump(mode="json"))
