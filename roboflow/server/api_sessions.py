"""Routes for debugging sessions: create, step, continue, pause, rewind, breakpoints,
forced outcomes, the trace, camera frames, and a WebSocket of events."""

from __future__ import annotations

import asyncio
import contextlib
import json
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request, Response, WebSocket, WebSocketDisconnect
from pydantic import BaseModel, Field

from roboflow.debug import RemoteSession, Session
from roboflow.debug.remote import SimSpec
from roboflow.lang import (
    DEFAULT_MAX_DEPTH,
    DEFAULT_MAX_STEPS,
    Program,
    ProgramError,
    has_errors,
    link,
    load_document,
    print_program,
    validate,
)
from roboflow.procedures import REGISTRY
from roboflow.procedures.library import check_library
from roboflow.worlds.dry import DryWorld, OutcomeScriptError, check_outcome_script

from .api_library import load_library
from .api_programs import store_of
from .errors import ApiError
from .sessions import Entry, SessionManager, Watcher
from .store import StoreError

router = APIRouter(prefix="/api/sessions", tags=["sessions"])


class DryWorldIn(BaseModel):
    kind: Literal["dry"]
    outcomes: dict[str, list[str]] = Field(default_factory=dict,
                                           description='"graph.node" -> outcome names')


class SimWorldIn(BaseModel):
    kind: Literal["sim"]
    scene: str | None = Field(None, max_length=200,
                              description="A shipped scene; the server's default if left out")
    seed: int = 0
    grasp_slip: float | None = Field(None, ge=0, le=1)


class NodeRef(BaseModel):
    graph: str
    node: str


class SessionIn(BaseModel):
    program: str | None = Field(None, description="A saved program's name")
    inline: dict[str, Any] | None = Field(
        None, description="Or a program file document; neither (sim world only): a session "
                          "for teaching the robot, with no program")
    world: DryWorldIn | SimWorldIn = Field(discriminator="kind")
    max_steps: int = Field(DEFAULT_MAX_STEPS, ge=0)
    max_depth: int = Field(DEFAULT_MAX_DEPTH, ge=1, le=100_000)
    breakpoints: list[NodeRef] = Field(default_factory=list)


class SessionOut(BaseModel):
    id: str
    world: str
    program: str
    state: dict[str, Any]


class RewindIn(BaseModel):
    step: int = Field(ge=0)


class ForceIn(BaseModel):
    graph: str
    node: str
    outcome: str | None = Field(description="None undoes a forced outcome")


class TracePage(BaseModel):
    total: int
    offset: int
    records: list[dict[str, Any]]


def manager_of(request: Request) -> SessionManager:
    return request.app.state.sessions  # type: ignore[no-any-return]


def _program(request: Request, body: SessionIn) -> tuple[Program, str]:
    store = store_of(request)
    if (body.program is None) == (body.inline is None):
        raise ApiError(422, "give exactly one of program (a saved program's name) or inline "
                            "(a program document)")
    try:
        if body.program is not None:
            doc = store.document(body.program)
            name = body.program
        else:
            doc = load_document(body.inline)
            name = doc.name or "inline"
    except StoreError as exc:
        raise ApiError(exc.status, str(exc)) from None
    except ProgramError as exc:
        raise ApiError(422, "the program cannot be read", code="E000",
                       problems=[p.to_json() for p in exc.problems]) from None

    def find(n: str) -> Any:
        try:
            return store.find(n)
        except (StoreError, ProgramError):
            return None

    program, problems = link(doc, find)
    problems += validate(program, REGISTRY)
    if has_errors(problems):
        raise ApiError(422, f"program '{name}' is not valid, so it cannot run: fix the "
                            f"problems listed", problems=[p.to_json() for p in problems
                                                          if p.is_error])
    return program, name


@router.post("", status_code=201, response_model=SessionOut, summary="Start a session")
async def create_session(body: SessionIn, request: Request) -> SessionOut:
    settings = request.app.state.settings
    if body.max_steps > settings.max_steps:
        raise ApiError(422, f"max_steps may be at most {settings.max_steps} on this server")
    teaching = body.program is None and body.inline is None and body.world.kind == "sim"
    program, name = (None, "teaching") if teaching else _program(request, body)
    manager = manager_of(request)
    world = body.world
    if isinstance(world, DryWorldIn):
        assert program is not None
        try:
            script = check_outcome_script(world.outcomes, program, REGISTRY)
        except OutcomeScriptError as exc:
            raise ApiError(422, f"outcomes: {exc}") from None

        def make() -> Session | RemoteSession:
            return Session(program, REGISTRY, lambda: DryWorld(script),
                           max_steps=body.max_steps, max_depth=body.max_depth)
    else:
        from roboflow.worlds.sim.scene import SceneError, load_scene
        from roboflow.worlds.sim.world import add_scene_locations

        scene_name = world.scene or settings.scene
        if "/" in scene_name or scene_name.endswith(".json"):
            raise ApiError(422, "scene: name one of the shipped scenes (see /api/scenes)")
        try:
            scene = load_scene(scene_name)
        except SceneError as exc:
            raise ApiError(422, str(exc)) from None
        library = add_scene_locations(load_library(request), scene)
        missing = [] if program is None else \
            check_library(program, library, "of this server (or the scene)")
        if missing:
            raise ApiError(422, "the program uses procedures the library lacks",
                           problems=[p.to_json() for p in missing])
        spec = SimSpec(None if program is None else print_program(program), scene_name,
                       world.seed,
                       str(settings.library_dir), body.max_steps, body.max_depth,
                       world.grasp_slip)

        def make() -> Session | RemoteSession:
            return RemoteSession(spec, call_timeout=settings.sim_call_timeout)

    entry = await asyncio.to_thread(manager.create, make, world.kind, name)
    for b in body.breakpoints:
        await manager.run(entry, lambda b=b: entry.session.set_breakpoint(b.graph, b.node))
    state = await manager.query(entry, entry.session.state)
    return SessionOut(id=entry.id, world=entry.world, program=entry.program, state=state)


@router.get("", response_model=list[SessionOut], summary="Open sessions")
async def list_sessions(request: Request) -> list[SessionOut]:
    manager = manager_of(request)
    out = []
    for e in manager.list():
        state = {"error": e.error} if e.error else await manager.query(e, e.session.state)
        out.append(SessionOut(id=e.id, world=e.world, program=e.program, state=state))
    return out


def _entry(request: Request, sid: str) -> Entry:
    return manager_of(request).get(sid)


@router.get("/{sid}", response_model=SessionOut, summary="A session's state")
async def get_session(sid: str, request: Request) -> SessionOut:
    entry = _entry(request, sid)
    manager = manager_of(request)
    if entry.error:
        state: dict[str, Any] = {"error": entry.error}
    else:
        state = await manager.query(entry, entry.session.state)
    return SessionOut(id=entry.id, world=entry.world, program=entry.program, state=state)


@router.delete("/{sid}", status_code=204, summary="Close a session")
def delete_session(sid: str, request: Request) -> Response:
    manager_of(request).delete(sid)
    return Response(status_code=204)


async def _command(request: Request, sid: str, name: str, *args: Any,
                   background: bool = False) -> SessionOut:
    entry = _entry(request, sid)
    manager = manager_of(request)
    fn = getattr(entry.session, name)
    result = await manager.run(entry, lambda: fn(*args), background=background)
    if result is None:
        state = await manager.query(entry, entry.session.state)
        state["running"] = True
    else:
        state = result
    return SessionOut(id=entry.id, world=entry.world, program=entry.program, state=state)


@router.post("/{sid}/step", response_model=SessionOut, summary="One small step")
async def step(sid: str, request: Request) -> SessionOut:
    return await _command(request, sid, "step")


@router.post("/{sid}/step_over", response_model=SessionOut, summary="Run a Call to its return")
async def step_over(sid: str, request: Request) -> SessionOut:
    return await _command(request, sid, "step_over")


@router.post("/{sid}/step_out", response_model=SessionOut,
             summary="Run until the current graph returns")
async def step_out(sid: str, request: Request) -> SessionOut:
    return await _command(request, sid, "step_out")


@router.post("/{sid}/continue", response_model=SessionOut, status_code=202,
             summary="Run to a breakpoint, the end or a limit (in the background)")
async def continue_(sid: str, request: Request) -> SessionOut:
    return await _command(request, sid, "continue_", background=True)


@router.post("/{sid}/pause", response_model=SessionOut, summary="Interrupt a running session")
async def pause(sid: str, request: Request) -> SessionOut:
    entry = _entry(request, sid)
    entry.session.pause()
    if entry.busy is not None:
        with contextlib.suppress(TimeoutError, ApiError):
            await asyncio.wait_for(asyncio.wrap_future(entry.busy), 10.0)
    manager = manager_of(request)
    state = await manager.query(entry, entry.session.state)
    return SessionOut(id=entry.id, world=entry.world, program=entry.program, state=state)


@router.post("/{sid}/restart", response_model=SessionOut, summary="Start the run again")
async def restart(sid: str, request: Request) -> SessionOut:
    return await _command(request, sid, "restart")


@router.post("/{sid}/rewind", response_model=SessionOut,
             summary="Back to an earlier step, world restored")
async def rewind(sid: str, body: RewindIn, request: Request) -> SessionOut:
    return await _command(request, sid, "rewind", body.step)


@router.put("/{sid}/breakpoints/{graph}/{node}", response_model=SessionOut,
            summary="Set a breakpoint")
async def set_breakpoint(sid: str, graph: str, node: str, request: Request) -> SessionOut:
    return await _breakpoint(request, sid, graph, node, True)


@router.delete("/{sid}/breakpoints/{graph}/{node}", response_model=SessionOut,
               summary="Clear a breakpoint")
async def clear_breakpoint(sid: str, graph: str, node: str, request: Request) -> SessionOut:
    return await _breakpoint(request, sid, graph, node, False)


async def _breakpoint(request: Request, sid: str, graph: str, node: str, on: bool) -> SessionOut:
    entry = _entry(request, sid)
    if isinstance(entry.session, Session):  # local: may change while running
        try:
            entry.session.set_breakpoint(graph, node, on)
        except Exception as exc:  # noqa: BLE001 - SessionError, answered as 409
            raise ApiError(409, str(exc)) from None
        state = await manager_of(request).query(entry, entry.session.state)
        return SessionOut(id=entry.id, world=entry.world, program=entry.program, state=state)
    await manager_of(request).run(entry, lambda: entry.session.set_breakpoint(graph, node, on))
    return await get_session(sid, request)


@router.post("/{sid}/force", response_model=SessionOut,
             summary="Force the outcome of an Op the next time it runs")
async def force(sid: str, body: ForceIn, request: Request) -> SessionOut:
    entry = _entry(request, sid)
    await manager_of(request).run(entry,
                                  lambda: entry.session.force(body.graph, body.node, body.outcome))
    return await get_session(sid, request)


def _filtered(entry: Entry, graph: str | None, node: str | None,
              rule: str | None) -> list[dict[str, Any]]:
    return [r for r in list(entry.session.trace)
            if (graph is None or r["graph"] == graph) and (node is None or r["node"] == node)
            and (rule is None or r["rule"] == rule)]


@router.get("/{sid}/trace", response_model=TracePage, summary="The trace, paged and filtered")
def trace(sid: str, request: Request, offset: Annotated[int, Query(ge=0)] = 0,
          limit: Annotated[int, Query(ge=1, le=10_000)] = 500, graph: str | None = None,
          node: str | None = None,
          rule: Annotated[Literal["op", "call", "success", "failure"] | None, Query()] = None,
          ) -> TracePage:
    records = _filtered(_entry(request, sid), graph, node, rule)
    return TracePage(total=len(records), offset=offset, records=records[offset:offset + limit])


@router.get("/{sid}/trace.jsonl", summary="The trace as JSON Lines (spec format plus timing)",
            response_class=Response, responses={200: {"content": {"application/jsonl": {}}}})
async def trace_jsonl(sid: str, request: Request) -> Response:
    entry = _entry(request, sid)
    lines = [json.dumps(r) for r in list(entry.session.trace)]
    state = await manager_of(request).query(entry, entry.session.state)
    if state.get("result"):
        lines.append(json.dumps(state["result"]))
    return Response("\n".join(lines) + ("\n" if lines else ""), media_type="application/jsonl",
                    headers={"Content-Disposition": f'attachment; filename="{sid}.jsonl"'})


@router.get("/{sid}/camera/{view}.png", summary="The head camera or a third-person view",
            response_class=Response, responses={200: {"content": {"image/png": {}}}})
async def camera(sid: str, view: Literal["head", "overview"], request: Request,
                 width: Annotated[int, Query(ge=16, le=1280)] = 320,
                 height: Annotated[int, Query(ge=16, le=960)] = 240) -> Response:
    entry = _entry(request, sid)
    if entry.world != "sim":
        raise ApiError(409, "a dry session has no camera: start a sim session to see the robot")
    session = entry.session
    assert isinstance(session, RemoteSession)
    if session.running:  # the run goes on: its latest frame, if it pushed one yet
        png = session.frames.get(view)
        if png is None:
            raise ApiError(503, "the simulator is busy and has no frame yet: try again",
                           headers={"Retry-After": "1"})
    else:
        png = await manager_of(request).query(
            entry, lambda: session.camera_png(view, width, height))
    return Response(png, media_type="image/png", headers={"Cache-Control": "no-store"})


class TeachIn(BaseModel):
    """The arguments of a teaching command (see the Teacher's methods)."""

    model_config = {"extra": "allow"}


class ProgramNameIn(BaseModel):
    name: str = Field(description="The name to save the default program under")


@router.post("/{sid}/teach/{command}", summary="Teach the robot (sim sessions)")
async def teach(sid: str, command: str, body: TeachIn, request: Request) -> dict[str, Any]:
    """Look at a pixel, drive, jog the gripper, save head poses, locations, poses and
    actions, replay an action, record a run (``set_recording``): see docs/teaching.md."""
    from roboflow.debug.remote import TEACHING

    entry = _entry(request, sid)
    if not isinstance(entry.session, RemoteSession):
        raise ApiError(409, "only a sim session has a robot to teach")
    if command not in TEACHING or command == "default_program":
        raise ApiError(404, f"no teaching command '{command[:40]}': use one of "
                            f"{', '.join(sorted(TEACHING - {'default_program'}))}")
    kwargs = body.model_dump()
    session = entry.session
    out = await manager_of(request).run(entry, lambda: session.teach(command, **kwargs))
    if out is None:
        raise ApiError(503, "the robot is still busy with that: try again")
    return dict(out)


@router.post("/{sid}/teach_program", summary="Save the default program of the recorded run")
async def teach_program(sid: str, body: ProgramNameIn, request: Request) -> dict[str, Any]:
    from roboflow.lang import Document, dump_document, parse

    entry = _entry(request, sid)
    if not isinstance(entry.session, RemoteSession):
        raise ApiError(409, "only a sim session has a robot to teach")
    session = entry.session
    rf = await manager_of(request).run(entry, lambda: session.teach("default_program"))
    doc = dump_document(Document(parse(rf), name=body.name,
                                 metadata={"description": "made from a demonstrated run"}))
    try:
        saved = store_of(request).put(body.name, doc, create_only=True)
    except StoreError as exc:
        raise ApiError(exc.status, str(exc)) from None
    return {"name": saved.name, "etag": saved.etag, "program": saved.data}


async def events(websocket: WebSocket, sid: str) -> None:
    """Each step, state change and progress report of a session, as JSON messages."""
    manager: SessionManager = websocket.app.state.sessions
    try:
        entry = manager.get(sid)
    except ApiError as exc:
        await websocket.close(code=4404, reason=exc.detail[:120])
        return
    await websocket.accept()
    watcher = Watcher(asyncio.get_running_loop(), asyncio.Event())
    entry.watchers.append(watcher)
    gone = asyncio.Event()

    async def listen() -> None:  # notice a client that leaves while nothing happens
        while (await websocket.receive())["type"] != "websocket.disconnect":
            pass
        gone.set()
        watcher.wake.set()

    reader = asyncio.create_task(listen())
    try:
        state = await manager.query(entry, entry.session.state)
        await websocket.send_json({"type": "state", "data": state})
        while True:
            await watcher.wake.wait()
            watcher.wake.clear()
            if gone.is_set():
                return
            batch = list(watcher.events)
            watcher.events.clear()
            steps: list[dict[str, Any]] = []
            for e in [*batch, None]:  # runs of steps go as one message, in order
                if e is not None and e["type"] == "step":
                    steps.append(e["record"])
                    continue
                if steps:
                    msg: dict[str, Any] = {"type": "steps", "records": steps}
                    if watcher.dropped:
                        msg["dropped"], watcher.dropped = watcher.dropped, 0
                    await websocket.send_json(msg)
                    steps = []
                if e is not None:
                    await websocket.send_json(e)
                    if e["type"] == "closed":
                        await websocket.close()
                        return
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        reader.cancel()
        if watcher in entry.watchers:
            entry.watchers.remove(watcher)
