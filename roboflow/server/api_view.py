"""Routes of the editor's 3D view (issue 20): the robot's model and meshes, a
session's place as the view draws it, and previews of the next operation. The
view's frames come on the session's WebSocket (``pose`` messages); the world
makes them (:mod:`roboflow.worlds.sim.live`), and these routes only serve them."""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import Any, Literal

from fastapi import APIRouter, Path, Response
from fastapi.responses import FileResponse
from pydantic import BaseModel, ConfigDict, Field

from roboflow.debug import RemoteSession, SessionError
from roboflow.debug.remote import SessionBusy
from roboflow.worlds.sim.live import meshes_root, robot_urdf

from .api_sessions import SessionId
from .deps import SessionsDep
from .errors import ApiError, problem_responses

router = APIRouter(prefix="/api", tags=["3D view"])
PREVIEW_WAIT = 600.0  # s: a preview answers when done (a long Manipulate takes a while)


class PreviewIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    scope: Literal["op", "call"] = Field(
        "op", description="op: the next operation; call: the next Call, to its return")


class PoseFrame(BaseModel):
    t: float = Field(description="simulated seconds")
    joints: list[float] = Field(description="the robot's joints, in the order of `joints`")
    links: dict[str, list[float]] = Field(
        description='"body:link" -> x, y, z and a quaternion x, y, z, w, for links that move')


class PreviewOut(BaseModel):
    graph: str
    node: str
    scope: Literal["op", "call"]
    step: int = Field(description="the step that will run it; its trace record will say "
                                  "`predicted`")
    outcome: str = Field(description="what it would answer here and now")
    detail: str | None = Field(description="the world's reason, when it gave one")
    sim_seconds: float = Field(description="how long it would take, simulated")
    joints: list[str]
    frames: list[PoseFrame] = Field(description="the robot on its way, 30 a simulated second")
    base_path: list[list[float]] = Field(description="where the base goes: x, y, yaw, a "
                                                     "point each cm or 0.01 rad (one: it stays)")


class Visual(BaseModel):
    body: int
    link: int
    name: str | None
    role: str
    geometry: Literal["box", "sphere", "cylinder", "capsule", "cup"]
    size: list[float] = Field(description="box: extents; sphere: radius; cylinder and "
                                          "capsule: length, radius; cup: the rim's and the "
                                          "bottom's diameters, height (centred)")
    color: list[float]
    local: list[float] = Field(description="the shape in its link's frame: x, y, z, quaternion")


class Scene3DOut(BaseModel):
    joints: list[str]
    floor: list[float]
    visuals: list[Visual]
    poses: dict[str, list[float]] = Field(description='"body:link" -> pose, now')
    moving: list[str] = Field(description='the "body:link" that frames move')
    frame: PoseFrame


class PutIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    object: str = Field(max_length=200, description="an object or container of the place")
    position: list[float] = Field(min_length=2, max_length=3, description=(
        "x, y in metres (it is put 1 cm above where it is, and falls), or x, y, z"))


class PutOut(BaseModel):
    object: str
    position: list[float] = Field(description="where it came to rest, after a second")


def _sim(manager: Any, sid: str) -> tuple[Any, RemoteSession]:
    entry = manager.get(sid)
    if not isinstance(entry.session, RemoteSession):
        raise ApiError(409, "a dry session has no place to show: start a sim session")
    return entry, entry.session


@router.post("/sessions/{sid}/preview", response_model=PreviewOut,
             summary="What the next operation or Call would do, tried and undone",
             responses=problem_responses(404, 409, 422))
async def preview(sid: SessionId, body: PreviewIn, manager: SessionsDep) -> dict[str, Any]:
    entry, session = _sim(manager, sid)
    result = await manager.run(entry, lambda: session.preview(body.scope), wait=PREVIEW_WAIT)
    if result is None:
        raise ApiError(409, f"the preview took longer than {PREVIEW_WAIT:.0f} s; it goes on, "
                            f"and the session is busy until it ends")
    return result


@router.post("/sessions/{sid}/put", response_model=PutOut,
             summary="Move an object by hand, as a person would: the robot sees it when it "
                     "looks again", responses=problem_responses(404, 409, 422))
async def put(sid: SessionId, body: PutIn, manager: SessionsDep) -> dict[str, Any]:
    entry, session = _sim(manager, sid)

    def put_it() -> list[float]:
        # the simulator says what it refuses and what to do (Simulation.put): a
        # request that does not fit this place, so 422; a busy session stays 409
        try:
            return session.put(body.object, body.position)
        except SessionBusy:
            raise
        except SessionError as exc:
            raise ApiError(422, str(exc)) from None

    rest = await manager.run(entry, put_it)
    if rest is None:
        raise ApiError(409, "moving it takes longer than it should; it goes on, and the "
                            "session is busy until it ends")
    return {"object": body.object, "position": rest}


@router.get("/sessions/{sid}/scene3d", response_model=Scene3DOut,
            summary="The session's place for the 3D view", responses=problem_responses(404, 409,
                                                                                          503))
async def scene3d(sid: SessionId, manager: SessionsDep) -> dict[str, Any]:
    entry, session = _sim(manager, sid)
    return await manager.read(entry, session.scene3d)


@router.get("/robot/pr2.urdf", summary="The simulated PR2's URDF, its meshes under meshes/",
            response_class=Response)
def robot_model() -> Response:
    return Response(robot_urdf(), media_type="application/xml",
                    headers={"Cache-Control": "max-age=3600"})


@router.get("/robot/meshes/{path:path}", summary="A mesh of the PR2",
            response_class=FileResponse, responses=problem_responses(404))
def robot_mesh(path: str = Path(max_length=300)) -> FileResponse:
    root = meshes_root().resolve()
    file = (root / path).resolve()
    if file.suffix.lower() not in (".stl", ".dae") or not file.is_relative_to(root) \
            or not file.is_file():
        raise ApiError(404, f"the robot has no mesh {path!r}")
    return FileResponse(FilePath(file), media_type="model/stl" if file.suffix.lower() == ".stl"
                        else "model/vnd.collada+xml",
                        headers={"Cache-Control": "max-age=3600"})
