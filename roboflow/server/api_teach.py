"""Routes for teaching the simulated robot: one route per teaching command, each
with its own typed body (:data:`roboflow.worlds.sim.teach.COMMANDS`), so the
OpenAPI document, and the editor's generated types, say what each one takes.

(No ``from __future__ import annotations`` here: the routes are made in a loop,
and FastAPI must see each body's model itself, not its name.)
"""

from typing import Annotated, Any

from fastapi import APIRouter, Body, Path
from pydantic import BaseModel, ValidationError

from roboflow.debug import RemoteSession

from .deps import SessionsDep
from .errors import ApiError, problem_responses
from .session_state import TeachReport
from .sessions import SessionManager

router = APIRouter(prefix="/api/sessions", tags=["teaching"])

SessionId = Annotated[str, Path(max_length=100, description="A session's id")]


class TeachOut(BaseModel):
    result: Any = None
    state: TeachReport


async def _teach(manager: SessionManager, sid: str, command: str,
                 body: BaseModel) -> TeachOut:
    entry = manager.get(sid)
    session = entry.session
    if not isinstance(session, RemoteSession):
        raise ApiError(409, "only a sim session has a robot to teach")
    args = body.model_dump(mode="json")
    out = await manager.run(entry, lambda: session.teach(command, args))
    if out is None:
        raise ApiError(503, "the robot is still busy with that: try again",
                       headers={"Retry-After": "1"})
    return TeachOut(**out)


def _bare(model: type[BaseModel]) -> bool:
    """Whether the command can be sent with no body: every field has a default, and
    the defaults together make a command (``which`` needs an action or an object)."""
    if any(field.is_required() for field in model.model_fields.values()):
        return False
    try:
        model()
    except ValidationError:
        return False
    return True


def _route(command: str, model: type[BaseModel]) -> None:
    if not _bare(model):
        async def teach(sid: SessionId, manager: SessionsDep,
                        body: Annotated[model, Body()]) -> TeachOut:  # type: ignore[valid-type]
            return await _teach(manager, sid, command, body)
    else:  # every field has a default: the body may be left out
        async def teach(sid: SessionId, manager: SessionsDep,  # type: ignore[misc]
                        body: Annotated[model | None, Body()] = None  # type: ignore[valid-type]
                        ) -> TeachOut:
            return await _teach(manager, sid, command, body or model())

    router.add_api_route(
        f"/{{sid}}/teach/{command}", teach, methods=["POST"], response_model=TeachOut,
        summary=(model.__doc__ or command).strip().splitlines()[0],
        operation_id=f"teach_{command}", responses=problem_responses(404, 409, 422, 503))


def _routes() -> None:
    from roboflow.worlds.sim.teach_commands import COMMANDS

    for command, model in COMMANDS.items():
        _route(command, model)


_routes()
