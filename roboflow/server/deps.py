"""The shared state of the server as FastAPI dependencies: the program store, the
session manager, the procedure library and the settings.

Routes take them as parameters (``store: StoreDep``), so the state has one
home, the app, and a route says in its signature what it uses.
"""

from __future__ import annotations

from typing import Annotated, cast

from fastapi import Depends, Request

from roboflow.procedures.library import Library, LibraryError

from .errors import ApiError
from .sessions import SessionManager
from .settings import Settings
from .store import ProgramStore


def settings_of(request: Request) -> Settings:
    return cast(Settings, request.app.state.settings)


def store_of(request: Request) -> ProgramStore:
    return cast(ProgramStore, request.app.state.store)


def sessions_of(request: Request) -> SessionManager:
    return cast(SessionManager, request.app.state.sessions)


def library_of(request: Request) -> Library:
    """The library as it is on disk now (teaching may have added to it)."""
    try:
        return Library.load(settings_of(request).library_dir)
    except LibraryError as exc:
        raise ApiError(500, f"the library cannot be read: {exc}; fix or remove that "
                            f"file") from None


SettingsDep = Annotated[Settings, Depends(settings_of)]
StoreDep = Annotated[ProgramStore, Depends(store_of)]
SessionsDep = Annotated[SessionManager, Depends(sessions_of)]
LibraryDep = Annotated[Library, Depends(library_of)]
