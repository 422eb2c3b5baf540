"""Routes for the procedure library: actions, locations and head poses."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, Request
from pydantic import ValidationError

from roboflow.jsonfile import first_error
from roboflow.procedures.library import KINDS, Library, LibraryError

from .errors import ApiError
from .store import StoreError, check_name

router = APIRouter(prefix="/api/library", tags=["library"])

Kind = Literal["actions", "locations", "head_poses"]


def load_library(request: Request) -> Library:
    try:
        return Library.load(request.app.state.settings.library_dir)
    except LibraryError as exc:
        raise ApiError(500, f"the library cannot be read: {exc}") from None


def _name(name: str) -> str:
    try:
        return check_name(name)
    except StoreError as exc:
        raise ApiError(400, str(exc).replace("program name", "library entry name")) from None


@router.get("", summary="Every library entry, by kind and name")
def get_library(request: Request) -> dict[str, dict[str, Any]]:
    lib = load_library(request)
    return {kind: {n: e.model_dump(mode="json") for n, e in getattr(lib, kind).items()}
            for kind in KINDS}


@router.get("/{kind}", summary="The entries of one kind")
def get_kind(kind: Kind, request: Request) -> dict[str, Any]:
    lib = load_library(request)
    return {n: e.model_dump(mode="json") for n, e in getattr(lib, kind).items()}


@router.get("/{kind}/{name}", summary="One library entry")
def get_entry(kind: Kind, name: str, request: Request) -> dict[str, Any]:
    entry = getattr(load_library(request), kind).get(_name(name))
    if entry is None:
        raise ApiError(404, f"the library has no {kind[:-1].replace('_', ' ')} '{name}'")
    return dict(entry.model_dump(mode="json"))


@router.put("/{kind}/{name}", summary="Save a library entry (the previous one is kept)")
def put_entry(kind: Kind, name: str, body: dict[str, Any], request: Request) -> dict[str, Any]:
    _name(name)
    try:
        entry = KINDS[kind].model_validate({**body, "name": name})
    except ValidationError as exc:
        raise ApiError(422, f"not a valid {kind[:-1].replace('_', ' ')}: "
                            f"{first_error(exc)}") from None
    lib = load_library(request)
    lib.save(request.app.state.settings.library_dir, entry)  # type: ignore[arg-type]
    return dict(entry.model_dump(mode="json"))
